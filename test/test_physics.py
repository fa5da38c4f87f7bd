"""Physics the model must keep: energy balance, momentum, the defects of issue 9 as tests."""
import math

from conftest import case_params
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import L2, L3, Simulator, sleeve_gear
import numpy as np
import pytest


def dissipation_power(s, p, F):
    """Power [W] taken by the pressing dampers and the face friction."""
    pw = 0.0
    if s.ax_on and s.loc != ha.L4:
        pw += p.d * s.v ** 2
        if s.loc == L2 and s.dw != 0.0:
            N = ha.face_force(s.x, s.v, p)
            pw += p.mu * p.r * (N if p.face_friction == 'coulomb' else N - F) * abs(s.dw)
    if s.loc == L3 and s.rel_on:
        pw += p.d_t * s.dw ** 2
    return pw


@pytest.mark.parametrize('name,t0,t1,law', [
    ('case1', 0.0280, 0.0300, 'unilateral'),   # face impact, friction, bounce
    ('case1', 0.0280, 0.0300, 'printed'),
    ('case2', 0.0295, 0.0310, 'unilateral'),   # one side impact
    ('case2', 0.0345, 0.0355, 'unilateral'),   # front-end stop
    ('case3', 0.0340, 0.0360, 'unilateral'),   # underdamped stop bounce
])
def test_energy_balance_closes(name, t0, t1, law):
    """Kinetic + contact potential - actuator work + dissipation = 0 over a window."""
    p = case_params(name, contact=law)
    F = p.F_act
    sim = Simulator(p)
    sim.run(t0, until_done=False)
    s0 = sim.state
    dt = 2e-8
    D, pw_prev, jumps = 0.0, dissipation_power(s0, p, F), 0.0
    for _ in range(int(round((t1 - t0) / dt))):
        before = sim.state
        sim.advance(dt, F)
        s = sim.state
        # where the parts leave a contact zone the surface's stored energy is let go
        if (before.d_y and not s.d_y and not s.ax_on) or (before.y_t and not s.y_t):
            lost = ha.energy(before, p) - ha.energy(s, p) + F * (s.x - before.x)
            assert lost >= -1e-9
            jumps += lost
        pw = dissipation_power(s, p, F)
        D += 0.5 * (pw + pw_prev) * dt
        pw_prev = pw
    W = F * (sim.state.x - s0.x)
    balance = W - (ha.energy(sim.state, p) - ha.energy(s0, p)) - D - jumps
    scale = max(ha.energy(s0, p) - 0.5 * (p.J_s + p.J_g) * s0.w_c ** 2, abs(W))
    assert abs(balance) < 2e-4 * scale


def test_angular_momentum_follows_the_shaft_torques():
    """d/dt (J_s w_s + J_g w_g) = T_s + T_g over whole runs, whatever the contacts do."""
    rng = np.random.default_rng(7)
    for name in ('case1', 'case2', 'case3'):
        p = case_params(name)
        sim = Simulator(p)
        L0 = p.J_s * sleeve_gear(sim.state, p)[1] + p.J_g * sleeve_gear(sim.state, p)[3]
        impulse = 0.0
        for _ in range(300):
            T_s, T_g = rng.uniform(-100.0, 100.0, 2)
            sim.advance(1e-3, p.F_act, T_s=T_s, T_g=T_g)
            impulse += (T_s + T_g) * 1e-3
        _, w_s, _, w_g = sleeve_gear(sim.state, p)
        assert p.J_s * w_s + p.J_g * w_g - L0 == pytest.approx(impulse, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize('name,t,law,loc', [
    ('case1', 0.08, 'coulomb', L2),       # resting on the face: friction
    ('case1', 0.08, 'printed', L2),
    ('case2', 0.02985, 'coulomb', L3),    # side impact: flank torque
])
@pytest.mark.parametrize('T_s,T_g', [(0.0, 0.0), (40.0, -15.0)])
def test_each_body_turns_by_its_shaft_torque_and_the_published_contact_torque(
        name, t, law, loc, T_s, T_g):
    # J_s w_s' = T_s + T_contact and J_g w_g' = T_g - T_contact: a friction or flank law
    # in the dynamics that is not the one published (sim_node's joint efforts) fails here
    p = case_params(name, face_friction=law)
    sim = Simulator(p)
    sim.advance(t, p.F_act)
    assert sim.state.loc == loc
    _, _, T_c = sim.outputs(p.F_act, T_s, T_g)
    _, ws0, _, wg0 = sleeve_gear(sim.state, p)
    h = 1e-9
    sim.advance(h, p.F_act, T_s=T_s, T_g=T_g)
    _, ws1, _, wg1 = sleeve_gear(sim.state, p)
    assert p.J_s * (ws1 - ws0) / h == pytest.approx(T_s + T_c, rel=1e-4, abs=1e-3)
    assert p.J_g * (wg1 - wg0) / h == pytest.approx(T_g - T_c, rel=1e-4, abs=1e-3)


def _ticked(p, dt=1e-3, t_end=None, **u):
    sim = Simulator(p)
    states, trs = [sim.state], []
    for _ in range(int(round((t_end or p.t_end) / dt))):
        trs += sim.advance(dt, p.F_act, **u)
        states += [t.state for t in trs[-3:]] + [sim.state]
    return sim, states, trs


def test_a_flank_met_inside_the_overlap_is_a_flank_contact():
    # issue 9 (1): case 1 at 500 rpm from xi0 = 0: the old model started a face spring at
    # the current x_s and let the gear tooth rotate through the inserted sleeve tooth
    p = case_params('case1', xi0_deg=0.0, dw0_rpm=500.0, t_end=0.1)
    sim, states, trs = _ticked(p)
    for s in states:
        ex, ea = ha.penetration(s, p)
        assert not (ex > 1e-9 and ea > 1e-9), s
    assert all(t.state.x - p.x0 < 1e-9 for t in trs if t.dst == L2)   # faces met at x0
    assert any(p.x0 < t.state.x < p.x0 + p.x_fed for t in trs if t.dst == L3)


def test_printed_law_keeps_the_papers_face_impact_inside_the_overlap():
    p = case_params('case1', xi0_deg=0.0, dw0_rpm=500.0, t_end=0.1, contact='printed')
    sim = Simulator(p)
    tr = sim.run(0.1)
    assert tr[0].guard == 1 and tr[0].dst == L2 and tr[0].state.x > p.x0


def test_an_event_exactly_on_a_tick_is_not_lost():
    # issue 9 (3): x0 + h_t reached at exactly 0.02 s; 1 ms output went through the stop
    p = case_params('case1', F_act=-150.0, v_s0=1.0, t_end=0.1)
    sim, trans, rows = report.simulate(p, dt_out=1e-3)
    one = Simulator(p)
    ref = one.run(p.t_end)
    assert [(t.guard, t.dst) for t in trans] == [(t.guard, t.dst) for t in ref]
    assert all(abs(a.t - b.t) < 1e-9 for a, b in zip(trans, ref))
    assert max(r[1] for r in rows) <= p.x_f + 2.0 * 150.0 / p.k + 1e-9


def test_the_gap_arriving_exactly_on_a_tick_is_taken():
    # issue 9 (3): with mu = 0 the gap arrives at exactly 0.13 s; 1 ms output lost g6
    p = case_params('case1', mu=0.0)
    _, trans, _ = report.simulate(p, dt_out=1e-3)
    g6 = [t for t in trans if t.guard == 6]
    assert g6 and abs(g6[0].t - 0.13) < 1e-9


@pytest.mark.parametrize('over', [{'F_act': -150.0}, {'v_s0': -0.5}, {'v_s0': -0.5,
                                                                      'F_act': 0.0}])
def test_a_run_starting_on_the_back_stop_stays_behind_it(over):
    p = case_params('case1', t_end=0.1, **over)
    sim, states, _ = _ticked(p)
    for s in states:
        assert s.x >= p.x_s_i - 2.0 * max(150.0 / p.k, 0.5 * math.sqrt(p.m / p.k)) - 1e-12
    if p.F_act < 0.0:                          # pressed on the stop at rest
        assert sim.state.x == pytest.approx(p.x_s_i + p.F_act / p.k, abs=1e-9)


def test_a_grazing_release_is_found():
    # issue 9 (4): the exact face force dips to -0.63 N for 8 us after the third impact;
    # sampled at 1/12 of the contact period the old search saw no sign change
    p = case_params('case1', d=3000.0, d_t=6.71187, x_s_i=0.009999991750747235,
                    xi0_deg=20.0, t_end=0.004)
    sim = Simulator(p)
    F_min, released = math.inf, False
    for _ in range(4000):
        sim.advance(1e-6, p.F_act)
        s = sim.state
        if s.loc == L2:
            F_c, _, _ = sim.outputs(p.F_act)
            F_min = min(F_min, F_c if s.ax_on else 0.0)
            released |= not s.ax_on
    assert F_min >= -1e-6 and released


@pytest.mark.parametrize('d,d_t', [(0.0, 671.1927), (3e5, 0.0), (0.0, 0.0)])
@pytest.mark.parametrize('name', ['case1', 'case2'])
def test_zero_damping_is_lossless_and_sound(name, d, d_t):
    # issue 9 (5): with d = d_t = 0 the state stayed in l2 while the sleeve flew back,
    # or 2.4e5 J appeared
    p = case_params(name, d=d, d_t=d_t, mu=0.0, t_end=0.2)
    sim = Simulator(p)
    E0, W = ha.energy(sim.state, p), 0.0
    for _ in range(200):
        x0 = sim.state.x
        for tr in sim.advance(1e-3, p.F_act):
            s = tr.state
            assert not (s.loc == L2 and s.x < p.x0 - 1e-9), tr
        W += p.F_act * (sim.state.x - x0)
        if sim.state.loc == ha.L4:
            break
        E = ha.energy(sim.state, p)
        assert E - E0 - W < 1e-9 * (E0 + abs(W)) + 1e-12


def test_an_undamped_stop_keeps_its_surface_to_itself():
    # an independent reference found it (d = 0): the front stop let go at zero compression,
    # its kept surface 1.3e-16 m outside by rounding and never cleared; the sleeve came back
    # to the back stop (undamped: at rest where it started), which pressed from that surface
    # and held it with a pull growing to 234 N to the end: no event in 0.5 s, 7 face
    # impacts in the reference
    p = case_params('default', d=0.0, d_t=0.0, dw0_rpm=20.0)
    one = Simulator(p)
    trs = one.run(p.t_end)
    assert [t.guard for t in trs] == [1, 8] * 7
    ticked = Simulator(p)
    got = []
    for _ in range(500):
        got += ticked.advance(1e-3, p.F_act)
        s = ticked.state
        if s.ax_on and s.loc == ha.L1:               # an end stop pressing: never pulling
            a, b, c = ha.spring_law(p, ha.stop_level(s, p), ha.stop_sign(s, p))
            assert a * s.x + b * s.v - c >= -1e-3
    assert [t.guard for t in got] == [1, 8] * 7
    for a, b in zip(got, trs):
        assert abs(a.t - b.t) < 1e-9


def test_an_undamped_flank_letting_go_on_the_front_stop_engages():
    # d_t = 0: the flank's release and g7 are one instant; the sleeve sits on the front
    # stop at dw = -3.6 rpm, inside omega_tol: g10 there (it took g7 and engaged only at
    # 0.448 s, or not at all in one shot)
    p = case_params('default', d_t=0.0, T_g=-0.5, xi0_deg=0.5, dw0_rpm=7.0)
    trs = Simulator(p).run(p.t_end)
    assert [(t.guard, t.dst) for t in trs] == [(2, L3), (10, ha.L4)]
    assert trs[-1].t == pytest.approx(0.1416025797, abs=1e-9)


def test_a_decayed_transient_does_not_divide_by_zero():
    # issue 9 (6): a transient that has underflowed must not reach log(gf / 0)
    from dogclutch_ros.core.channel import Channel, Fast
    from dogclutch_ros.core.automaton import Witness
    w, zeta = 22360.0, 1.12
    ch = Channel(0.010, 0.0, 0.0, 1.0, Fast(1e-320, 0.0, w, zeta))
    t = ch.first_event([Witness(1.0, 0.0, 0.011, 1)], 1e-3).t
    assert t is None


def test_microsecond_contact_inside_one_big_step():
    # a side impact lasts ~0.5 ms and the face bounces ~0.1 ms: one 50 ms step sees them all
    p = case_params('case1')
    sim = Simulator(p)
    tr = sim.advance(0.05, p.F_act)
    assert [t.guard for t in tr][:4] == [1, 8, 1, 8]


def test_bad_step_input_is_refused():
    sim = Simulator(case_params('case1'))
    with pytest.raises(ValueError, match='F_act'):
        sim.advance(1e-3, float('nan'))
    with pytest.raises(ValueError, match='T_g'):
        sim.advance(1e-3, 0.0, T_g=float('inf'))
    with pytest.raises(ValueError, match='dt'):
        sim.advance(-1e-3, 0.0)


def test_motor_torque_turns_the_sleeve_in_free_flight():
    # T_s alone: dw' = -T_s / J_s, the common speed grows by T_s / (J_s + J_g)
    p = case_params('case2', dw0_rpm=0.0, F_act=0.0)
    sim = Simulator(p)
    sim.advance(0.01, 0.0, T_s=20.0)
    assert sim.state.dw == pytest.approx(-20.0 / p.J_s * 0.01, rel=1e-12)
    assert sim.state.w_c == pytest.approx(20.0 / (p.J_s + p.J_g) * 0.01, rel=1e-12)


def test_a_torque_above_the_friction_limit_slips_the_face():
    # resting on the face, stuck (blocked); a relative torque above mu r F slides it on
    p = case_params('case1', dw0_rpm=5.0)
    sim = Simulator(p)
    sim.advance(0.5, p.F_act)
    assert sim.blocked
    limit = p.mu * p.r * p.F_act               # friction limit at rest [N m]
    T = 1.5 * limit * p.J_s / p.J_red          # T_s alone: J_red a_rel = -J_red T_s / J_s
    sim.advance(0.005, p.F_act, T_s=0.9 * limit * p.J_s / p.J_red)
    assert sim.state.dw == 0.0
    sim.advance(0.005, p.F_act, T_s=T)
    assert sim.state.dw < 0.0 and not sim.blocked
    assert abs(sim.state.dw) == pytest.approx(
        (T / p.J_s - limit / p.J_red) * 0.005, rel=1e-3)


def test_a_step_that_cannot_finish_is_refused_and_leaves_the_state():
    # a work budget per advance: a step that needs more witness samples than it may take
    # ends with one clear error instead of hanging (issue 11); the state is the one before
    # the step.  The stiffest contact the table allows (1e6 rad/s), undamped, takes 421 in
    # this step's face impacts
    from dogclutch_ros.core.simulator import ZenoError
    p = case_params('case1', v_s0=0.5, x_s_i=0.0099, k=1e11, m=0.1, d=0.0)
    sim = Simulator(p)
    sim.MAX_SAMPLES = 200
    before = sim.state
    with pytest.raises(ZenoError, match='witness samples'):
        sim.advance(1e-3, p.F_act)
    assert sim.state == before


def _soft(d, rng):
    """Draw d with a face spring about as soft as its force needs to press h_t deep."""
    p = d.p
    k = max(abs(d.u.F), 50.0) / p.h_t * float(np.exp(rng.uniform(np.log(0.05), np.log(3.0))))
    return d._replace(p=p.replace(k=k, d=p.d * math.sqrt(k / p.k),
                                  t_end=d.ticks * 1e-3))


def test_a_face_pressed_a_tooth_height_deep_is_refused_never_passed_through():
    # l2 arms no end stop: a face spring too soft for its force (k typed 1e4 for 1e8) would
    # press the sleeve through the gear's whole tooth and past the front stop; the step is
    # refused instead, with one line naming k, and never leaves an l2 state that deep
    from dogclutch_ros.core import batch
    from dogclutch_ros.core.simulator import ZenoError
    from engagements import draws
    rng = np.random.default_rng(7)
    refused = passed = 0
    for d in (_soft(d, rng) for d in draws(70, 400)):
        p, u = d.p, d.u
        sim, err = Simulator(p), None
        try:
            for _ in range(d.ticks):
                for t in sim.advance(1e-3, u.F, T_s=u.T_s, T_g=u.T_g) + [sim]:
                    s = t.state
                    assert not (s.loc == L2 and s.x >= p.x0 + p.h_t), (d.kind, s)
        except ZenoError as e:
            err = str(e)
            assert "'k' = " in err and 'too soft' in err and '\n' not in err
        refused += err is not None
        passed += err is None
        if u.T_s == u.T_g == 0.0 and p.mu_flank == 0.0:   # what the batch steps
            one = Simulator(p)
            try:
                one.run(p.t_end, F_act=u.F, until_done=True)
                raised = False
            except ZenoError:
                raised = True
            try:
                batch.run(p, p.xi0, p.dw0, u.F, t_end=p.t_end)
                assert not raised, d.kind
            except ZenoError as e:
                assert raised and 'too soft' in str(e), d.kind
    assert refused > 40 and passed > 40


def test_the_command_line_refuses_a_face_spring_too_soft_in_one_line(tmp_path):
    import os
    import re
    import subprocess
    import sys
    from conftest import CONFIG
    exe = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
    src = open(os.path.join(CONFIG, 'case1.yaml')).read()
    f = tmp_path / 'soft.yaml'
    for key, soft in (('k', '1.0e4'), ('d', '50.0'), ('dw0_rpm', '0.0'), ('xi0_deg', '20.0')):
        src = re.sub(rf'\n    {key}: [^\n]*', f'\n    {key}: {soft}', src)   # a face impact
    f.write_text(src)
    r = subprocess.run([exe, 'simulate', '--params', str(f)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "'k' = 10000 N/m is too soft" in r.stderr and 'Traceback' not in r.stderr
