"""Physics the model must keep: momentum, energy balance, step-size independence."""
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import L2, L3, Simulator, sleeve_gear
import pytest


def momentum(s, p):
    _, w_s, _, w_g = sleeve_gear(s, p)
    return p.J_s * w_s + p.J_g * w_g


def energy(s, p):
    """Kinetic plus spring energy [J] of a state."""
    _, w_s, _, w_g = sleeve_gear(s, p)
    e = 0.5 * (p.m * s.v ** 2 + p.J_s * w_s ** 2 + p.J_g * w_g ** 2)
    if s.ax_on:
        e += 0.5 * p.k * (s.x - ha.stop_level(s, p)) ** 2
    if s.loc == L3 and s.rel_on:
        e += 0.5 * p.k_t * (s.xi - s.xi_c0) ** 2
    return e


def dissipation_power(s, p, F):
    """Power [W] taken by dampers and face friction."""
    pw = 0.0
    if s.ax_on:
        pw += p.d * s.v ** 2
        if s.loc == L2 and s.dw != 0.0:
            N = ha.face_force(s.x, s.v, s.x_c0, p)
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
def test_energy_balance_closes(case, name, t0, t1, law):
    p = case(name, contact=law)
    F = p.F_act
    sim = Simulator(p)
    sim.run(t0, until_done=False)
    s0 = sim.state
    dt = 2e-8
    D, pw_prev = 0.0, dissipation_power(s0, p, F)
    # A unilateral contact lets go at zero force with the spring still compressed by
    # -d v / k; the massless contact relaxes that energy through its damper.
    lost = 0.0
    for _ in range(int(round((t1 - t0) / dt))):
        before = sim.state
        for tr in sim.advance(dt, F):
            pass
        s = sim.state
        if (before.ax_on and not s.ax_on) or (before.rel_on and not s.rel_on):
            lost += energy(before, p) - energy(s, p)
        pw = dissipation_power(s, p, F)
        D += 0.5 * (pw + pw_prev) * dt
        pw_prev = pw
    W = F * (sim.state.x - s0.x)
    balance = W - (energy(sim.state, p) - energy(s0, p)) - D
    scale = max(energy(s0, p), abs(W))
    assert abs(balance - lost) < 2e-4 * scale
    if law == 'printed':
        assert lost == 0.0


def test_angular_momentum_conserved_through_all_locations(case):
    p = case('case1')
    sim = Simulator(p)
    L0 = momentum(sim.state, p)
    for _ in range(400):
        sim.advance(1e-3, p.F_act)
        assert momentum(sim.state, p) == pytest.approx(L0, rel=1e-12, abs=1e-12)
    assert sim.state.loc == 4


@pytest.mark.parametrize('name,t_end,fine', [('case1', 0.35, 1e-5), ('case2', 0.25, 1e-5),
                                             ('case3', 0.12, 1e-5), ('case2', 0.045, 1e-6)])
def test_step_size_does_not_change_the_result(case, name, t_end, fine):
    p = case(name)
    results = []
    for dt in (None, 1e-3, fine):
        sim = Simulator(p)
        if dt is None:
            tr = sim.advance(t_end, p.F_act)
        else:
            tr = []
            for _ in range(int(round(t_end / dt))):
                tr += sim.advance(dt, p.F_act)
        results.append((tr, sim.state))
    ref_tr, ref_s = results[0]
    for tr, s in results[1:]:
        assert [t.guard for t in tr] == [t.guard for t in ref_tr]
        for a, b in zip(tr, ref_tr):
            assert abs(a.t - b.t) < 1e-9
        assert s.loc == ref_s.loc
        assert s.x == pytest.approx(ref_s.x, abs=1e-9)
        assert s.dw == pytest.approx(ref_s.dw, abs=1e-6)


def test_microsecond_contact_inside_one_big_step(case):
    # a side impact lasts ~0.5 ms and the face bounces ~0.1 ms: one 50 ms step sees them all
    p = case('case1')
    sim = Simulator(p)
    tr = sim.advance(0.05, p.F_act)
    assert [t.guard for t in tr][:4] == [1, 8, 1, 8]


def test_bad_step_input_is_refused(case):
    sim = Simulator(case('case1'))
    with pytest.raises(ValueError, match='F_act'):
        sim.advance(1e-3, float('nan'))
    with pytest.raises(ValueError, match='dt'):
        sim.advance(-1e-3, 0.0)


@pytest.mark.parametrize('name,t,law,loc', [
    ('case1', 0.08, 'coulomb', L2),       # resting on the face: friction
    ('case1', 0.08, 'printed', L2),
    ('case2', 0.02985, 'coulomb', L3),    # side impact: flank torque
])
def test_published_sleeve_torque_is_the_torque_acting(case, name, t, law, loc):
    p = case(name, face_friction=law)
    sim = Simulator(p)
    sim.advance(t, p.F_act)
    assert sim.state.loc == loc
    _, _, T_s = sim.outputs(p.F_act)
    _, w0, _, _ = sleeve_gear(sim.state, p)
    h = 1e-9
    sim.advance(h, p.F_act)
    _, w1, _, _ = sleeve_gear(sim.state, p)
    assert p.J_s * (w1 - w0) / h == pytest.approx(T_s, rel=1e-4, abs=1e-6)
