# Chamfered tips (docs/model.md, decision 11): default.yaml (Table 3) with both corners of
# every tooth beveled, 1 mm deep at 30 deg to the face.  A sleeve that slides off a face onto
# the bevel starts into the gap from rest; above the ratcheting speed the next tooth's bevel
# arrives before it is 1 mm deep and throws it back out (l5 -> l2 -> l1, g8), again and again.
# At 300 rpm it is still bouncing between the back stop and the bevels after 0.5 s:
#   dogclutch simulate --params config/chamfer.yaml
# The ratcheting speed over the bevel angle: README, "Tooth geometry", the sweep
#   dogclutch sweep --params config/chamfer.yaml --vary dw0_rpm=0:600:25 \
#     --vary chamfer_deg=15:60:4 --samples 8 --no-figures --out out/chamfer
# Units: SI, except where the name says _deg or _rpm.
/**:                    # the plant: sim_node under any name or namespace, and dogclutch
  ros__parameters:
    z: 10
    Phi_b_deg: 5.0
    x0: 0.010
    x_fed: 0.0005
    h_t: 0.005
    r: 0.0473
    k: 3.0e+9
    d: 3.0e+5
    m: 6.0
    J_g: 0.2
    J_s: 2.0            # not in Table 3: "the sleeve side is much heavier than the gear"
    k_t: 6.711927e+6     # not in Table 3: k r^2, the face contact acting at the mean radius
    d_t: 671.1927       # not in Table 3: d r^2
    mu: 0.1
    mu_flank: 0.0       # flank and bevel friction (decision 11): off in this file
    chamfer_deg: 30.0   # tip bevel at 30 deg to the face (docs/model.md, decision 11)
    chamfer_depth: 0.001 # 1 mm deep: 2.1 deg wide at r, a 31 deg tooth keeps 26.8 deg of face
    F_act: 150.0
    T_s: 0.0           # sleeve-side shaft torque [N m] (drive motor); the paper has none
    T_g: 0.0           # gear-side shaft torque [N m] (drag or load)
    x_s_i: 0.0099       # the back-end stop 0.1 mm before the faces: the sleeve starts at
                        # rest against the gear, and a bevel throws it back onto the stop
    v_s0: 0.0
    xi0_deg: 33.0       # xi'+ = 5.5 deg at the face: a tooth, 30.5 deg before the gap
    dw0_rpm: 300.0      # above the ratcheting speed: pushed back out, not engaged
    omega_s0_rpm: 0.0
    omega_tol_rpm: 5.0
    contact: unilateral
    face_friction: coulomb
    t_end: 0.5
/**/controller_node:    # controller_node in any namespace
  ros__parameters:
    mode: constant      # constant, ramp, profile or synchronized (dogclutch demo --mode)
    F: 150.0            # push force [N]
    hold_force: 20.0    # once engaged [N]
    rate_hz: 1000.0
