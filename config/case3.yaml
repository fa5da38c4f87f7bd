# Table 3 of Aljawabrah & Lovas (2023), with the values the paper leaves out (see docs/model.md).
# Case 3 (Fig. 15): case 2 with d = 3e2 N s/m (underdamped): bounces at the end stop and the faces, not engaged.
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
    d: 3.0e+2
    m: 6.0
    J_g: 0.2
    J_s: 2.0            # not in Table 3: "the sleeve side is much heavier than the gear"
    k_t: 6.711927e+6     # not in Table 3: k r^2, the face contact acting at the mean radius
    d_t: 0.6711927      # d r^2 with the case-3 damping
    mu: 0.1
    mu_flank: 0.0       # flank friction (docs/model.md, decision 8); the paper has none
    F_act: 150.0
    T_s: 0.0           # sleeve-side shaft torque [N m] (drive motor); the paper has none
    T_g: 0.0           # gear-side shaft torque [N m] (drag or load)
    x_s_i: 0.0          # sleeve starts at rest at the back-end stop, x0 = 10 mm away
    v_s0: 0.0
    xi0_deg: 23.65      # xi'+ = 0.5 deg at x0: inside the gap, the overlap is covered in 2.1 deg
    dw0_rpm: 500.0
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
