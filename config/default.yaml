# Table 3 of Aljawabrah & Lovas (2023), with the values the paper leaves out (see docs/model.md).
# Initial conditions are those of case 1 (face impact, then side impacts, engaged).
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
    mu_flank: 0.0       # flank friction (docs/model.md, decision 8); the paper has none
    F_act: 150.0
    T_s: 0.0           # sleeve-side shaft torque [N m] (drive motor); the paper has none
    T_g: 0.0           # gear-side shaft torque [N m] (drag or load)
    x_s_i: 0.0          # sleeve starts at rest at the back-end stop, x0 = 10 mm away
    v_s0: 0.0
    xi0_deg: 33.0       # xi'+ = 5.5 deg at the face: a tooth, 30.5 deg before the gap
    dw0_rpm: 50.0
    omega_s0_rpm: 0.0
    omega_tol_rpm: 5.0
    contact: unilateral
    face_friction: coulomb
    t_end: 0.5
/**/controller_node:    # controller_node in any namespace
  ros__parameters:
    mode: constant      # constant, ramp, profile, synchronized, speed_sync, recover or
                        # full_shift (dogclutch demo --mode)
    F: 150.0            # push force [N]
    hold_force: 20.0    # once engaged [N]
    rate_hz: 1000.0
