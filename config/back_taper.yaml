# A loaded, engaged dog clutch with back-tapered flanks (docs/model.md, decision 10):
# realistic.yaml (flank friction mu_flank 0.1) started engaged, the motor driving a load at
# constant speed (T_s = -T_g = 200 N m: the teeth pass T = 200 N m), and the actuator
# pulling the sleeve out.  A 3 deg back-taper pulls the sleeve in with T / r tan(3 deg) =
# 222 N; pulling it out takes T / r tan(3 deg + atan 0.1) = 648 N (flat teeth: T / r 0.1
# = 423 N).  This pull of 600 N is held; -700 N pulls the sleeve out (g11 at 0.036 s):
#   dogclutch simulate --params config/back_taper.yaml
#   dogclutch simulate --params config/back_taper.yaml   (with F_act: -700.0)
# The pull-in and pull-out forces over the taper angle: README, "Tooth geometry".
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
    mu_flank: 0.1       # flank friction: steel on steel in gear oil (decision 8)
    back_taper_deg: 3.0 # flank angle: the torque pulls the sleeve in (decision 10)
    F_act: -600.0       # pulling out, below the pull-out force 648 N: held
    T_s: 200.0          # the motor drives the load: 200 N m through the teeth
    T_g: -200.0         # the load (constant speed: T_s + T_g = 0)
    x_s_i: 0.0          # back-end stop, where a pulled-out sleeve flies to
    v_s0: 0.0
    xi0_deg: 33.0       # engaged start: xi0 is on a tooth, so the sleeve tooth sits mid-gap
    dw0_rpm: 50.0
    omega_s0_rpm: 1500.0 # both shafts turning at 1500 rpm (held: T_s + T_g = 0)
    omega_tol_rpm: 5.0
    contact: unilateral
    face_friction: coulomb
    t_end: 0.1
    start_engaged: true # in l4 at x0 + h_t, both shafts at omega_s0
