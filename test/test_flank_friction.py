"""Flank friction (issue 9): Coulomb mu_flank |T_c| / r on the sliding sleeve, with sticking."""
import math

from conftest import case_params
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import L3, L4, Simulator
import pytest

FRICTION_TAGS = (ha.AX_STICK, ha.AX_SLIP, ha.REVERSE, ha.L4_STOP, ha.PULL_OUT)


@pytest.fixture
def jumps(monkeypatch):
    """Record every jump the Simulator takes, ``(t, tag, state after)``, guard or not."""
    seen = []
    jump = ha.jump

    def recording(s, w, p, u, xp=ha.SCALAR):
        new, guard = jump(s, w, p, u, xp)
        seen.append((s.t, int(w.tag), new))
        return new, guard
    monkeypatch.setattr(ha, 'jump', recording)
    return seen


def engaged(name='case2', **over):
    """Return the params and a Simulator of the case run to its engagement (g10)."""
    p = case_params(name, **over)
    sim = Simulator(p)
    sim.run(p.t_end)
    assert sim.state.loc == L4
    return p, sim


def limit(p, T_s):
    """Pull [N] flank friction holds engaged under the motor torque T_s alone (gear free)."""
    a_rel = -T_s / p.J_s                          # automaton.inputs with T_g = 0
    return p.mu_flank * abs(p.J_red * a_rel) / p.r


# (guard, t [s]) of the paper's cases before flank friction was modelled (issue 9's code at
# 9f61bed); mu_flank = 0 must leave them as they were
BEFORE = {
    'case1': [(1, 0.028284271247), (8, 0.028472618537), (1, 0.03482148449),
              (8, 0.035035316664), (1, 0.035502170339), (6, 0.136661390181),
              (2, 0.155218059095), (7, 0.155754127202), (3, 0.197255022242),
              (7, 0.19779109035), (2, 0.290605393235), (10, 0.291041461343)],
    'case2': [(2, 0.029783333333), (7, 0.030319401441), (3, 0.034046803095),
              (7, 0.034582871203), (2, 0.042918985057), (7, 0.043455053165),
              (3, 0.062098279905), (7, 0.062634348013), (2, 0.104328824524),
              (7, 0.104864892632), (3, 0.198112129057), (10, 0.198548197165)],
    'case3': [(2, 0.029783333333), (7, 0.030300398088), (3, 0.031968655853),
              (7, 0.032485720608), (2, 0.034155570989), (7, 0.034672635744),
              (3, 0.036344080262), (7, 0.036861145017), (2, 0.038534185193),
              (7, 0.039051249948), (3, 0.040725887307), (9, 0.041165827475),
              (1, 0.097436314129), (8, 0.097576952933)],
}


@pytest.mark.parametrize('name', sorted(BEFORE))
def test_zero_flank_friction_is_the_model_before_it(name, jumps):
    p = case_params(name, mu_flank=0.0)
    tr = Simulator(p).run(p.t_end)
    got = [(t.guard, round(t.t, 12)) for t in tr][:len(BEFORE[name])]
    assert got == BEFORE[name]
    assert not [j for j in jumps if j[1] in FRICTION_TAGS]


def test_mu_flank_zero_holds_a_push_and_no_pull(jumps):
    # the paper's cases push once engaged (hold_force > 0): Inv(l4), x_s = x0 + h_t
    p, sim = engaged(mu_flank=0.0)
    del jumps[:]
    assert not sim.advance(0.1, 20.0, T_s=100.0)
    assert sim.state.loc == L4 and sim.state.x == p.x_f and sim.state.v == 0.0
    assert not [j for j in jumps if j[1] in FRICTION_TAGS]
    # frictionless flanks hold no pull, whatever the torque: m x'' = F over h_t, out at x0
    F, t_eng = -50.0, sim.state.t
    tr = []
    while not tr and sim.state.t < t_eng + 1.0:
        tr = sim.advance(1e-3, F, T_s=100.0)
    assert [(t.src, t.dst, t.guard) for t in tr] == [(L4, ha.L1, ha.G11)]
    assert tr[0].t - t_eng == pytest.approx(math.sqrt(2.0 * p.h_t * p.m / -F), rel=1e-9)
    assert tr[0].state.x == pytest.approx(p.x0) and tr[0].state.dw == 0.0


def test_the_printed_law_keeps_the_papers_lock_whatever_the_pull():
    p, sim = engaged(mu_flank=0.0, contact='printed')
    assert not sim.advance(0.1, -5000.0, T_s=100.0)
    assert sim.state.loc == L4 and sim.state.x == p.x_f


def test_a_side_impact_stops_the_sleeve_and_it_slips_as_the_flank_lets_go(jumps):
    # case 2's first side impact: the flank force reaches ~1e6 N, so mu_flank N stops the
    # sleeve within 0.1 ms; it slips once mu_flank N falls to F_act, before the release
    p = case_params('case2', mu_flank=0.1)
    sim = Simulator(p)
    u = ha.inputs(p, p.F_act)
    sim.advance(0.0304, p.F_act)
    tags = [(t, tag, s) for t, tag, s in jumps if t > 0.0297]
    names = [tag for _, tag, _ in tags]
    i_st, i_sl = names.index(ha.AX_STICK), names.index(ha.AX_SLIP)
    assert i_st < i_sl < names.index(ha.REL_RELEASE)
    stuck, slip = tags[i_st][2], tags[i_sl][2]
    assert stuck.loc == L3 and stuck.v == 0.0 and stuck.t - 0.029783 < 1e-4
    assert slip.x == stuck.x                                 # held while stuck
    assert p.mu_flank * ha.flank_normal(slip, p, u) == pytest.approx(p.F_act, rel=1e-6)
    free = Simulator(case_params('case2'))
    free.advance(0.0304, p.F_act)
    assert 0.0 < sim.state.v < 0.01 < free.state.v           # it leaves the flank slowly


def _power(s, p, u):
    """Power [W] the dampers, the face friction and the flank friction take."""
    pw = 0.0
    if s.ax_on and s.loc != L4:
        pw += p.d * s.v ** 2
        if s.loc == ha.L2 and s.dw != 0.0:
            pw += p.mu * p.r * ha.face_force(s.x, s.v, p) * abs(s.dw)
    if s.loc == L3 and s.rel_on:
        pw += p.d_t * s.dw ** 2
    if ha.flank_friction(s, p):
        pw += p.mu_flank * ha.flank_normal(s, p, u) * abs(s.v)
    return pw


@pytest.mark.parametrize('name,t0,t1,mu_flank', [
    # from just after the side impact at 0.0297833 s (its damper starts N at ~7e5 N):
    # slide, stick, slip, release, free flight
    ('case2', 0.02979, 0.0306, 0.1),
    ('case2', 0.02979, 0.0306, 0.01),  # lighter friction: slides longer
    ('case3', 0.02979, 0.0306, 0.3),   # underdamped
])
def test_energy_balance_closes_with_flank_friction(name, t0, t1, mu_flank):
    p = case_params(name, mu_flank=mu_flank)
    u = ha.inputs(p, p.F_act)
    sim = Simulator(p)
    sim.run(t0, until_done=False)
    s0 = sim.state
    dt = 2e-8
    D, pw_prev, jumps, D_fr, pressed = 0.0, _power(s0, p, u), 0.0, 0.0, False
    for _ in range(int(round((t1 - t0) / dt))):
        before = sim.state
        sim.advance(dt, p.F_act)
        s = sim.state
        if (before.d_y and not s.d_y and not s.ax_on) or (before.y_t and not s.y_t):
            jumps += ha.energy(before, p) - ha.energy(s, p) + p.F_act * (s.x - before.x)
        pw = _power(s, p, u)
        D += 0.5 * (pw + pw_prev) * dt
        if ha.flank_friction(s, p) and ha.flank_friction(before, p):
            D_fr += 0.5 * p.mu_flank * (ha.flank_normal(s, p, u) + ha.flank_normal(
                before, p, u)) * abs(s.x - before.x)
        pw_prev = pw
        pressed |= s.ax_on
    W = p.F_act * (sim.state.x - s0.x)
    balance = W - (ha.energy(sim.state, p) - ha.energy(s0, p)) - D - jumps
    scale = max(ha.energy(s0, p) - 0.5 * (p.J_s + p.J_g) * s0.w_c ** 2, abs(W))
    assert abs(balance) < 2e-4 * scale
    # the axial motion alone (no axial spring presses in these windows): its kinetic
    # energy changes by the actuator's work less the flank friction's, which takes most
    ke0, ke1 = 0.5 * p.m * s0.v ** 2, 0.5 * p.m * sim.state.v ** 2
    assert not pressed
    assert ke1 - ke0 == pytest.approx(W - D_fr, abs=1e-6 * ke0)
    assert D_fr > 0.5 * ke0


@pytest.mark.parametrize('share', [0.9, 0.999])
def test_a_loaded_engaged_clutch_holds_a_pull_below_the_friction_limit(share):
    p, sim = engaged(mu_flank=0.1)
    T_s = 100.0
    F = -share * limit(p, T_s)
    for _ in range(100):
        assert not sim.advance(1e-3, F, T_s=T_s)
    assert sim.state.loc == L4 and sim.state.x == p.x_f and sim.state.v == 0.0


@pytest.mark.parametrize('share', [1.001, 1.5, 10.0])
def test_a_pull_above_the_friction_limit_pulls_the_sleeve_out(share):
    p, sim = engaged(mu_flank=0.1)
    T_s = 100.0
    lim = limit(p, T_s)
    F = -share * lim
    t_eng = sim.state.t
    tr = []
    while not tr and sim.state.t < t_eng + 2.0:
        tr = sim.advance(1e-3, F, T_s=T_s)
    # m x'' = F + lim (the friction opposes the backward slide) over h_t, then out at x0
    t_out = math.sqrt(2.0 * p.h_t * p.m / (-F - lim))
    assert [(t.src, t.dst, t.guard) for t in tr] == [(L4, ha.L1, ha.G11)]
    assert tr[0].t - t_eng == pytest.approx(t_out, rel=1e-9)
    assert tr[0].state.x < p.x0 and tr[0].state.v < 0.0


def test_an_unloaded_engaged_clutch_is_pulled_out_by_any_pull():
    # no torque through the teeth: no normal force, no friction
    p, sim = engaged(mu_flank=0.1)
    tr = sim.advance(0.1, -10.0)                    # 5 mm in 77 ms at 10 N / 6 kg
    assert [t.guard for t in tr] == [ha.G11]
    assert sim.state.loc != L4


def test_a_push_back_onto_the_stop_relocks(jumps):
    p, sim = engaged(mu_flank=0.1)
    T_s = 100.0
    lim = limit(p, T_s)
    del jumps[:]
    sim.advance(0.01, -3.0 * lim, T_s=T_s)            # sliding back, 2 lim / m
    assert sim.state.loc == L4 and sim.state.x < p.x_f and sim.state.v < 0.0
    sim.advance(0.05, 5.0 * lim, T_s=T_s)             # and pushed forward again
    assert sim.state.loc == L4 and sim.state.x == p.x_f and sim.state.v == 0.0
    assert [tag for _, tag, _ in jumps if tag in FRICTION_TAGS] == [ha.AX_STICK, ha.L4_STOP]


def _friction_events(jumps):
    return [(t, tag) for t, tag, _ in jumps if tag in FRICTION_TAGS]


def test_sticking_exactly_on_a_tick_is_found_whatever_the_step(jumps):
    # pulled at 3 lim for 10 ms (net 2 lim back), then let go (F = 0): friction alone
    # stops the sleeve after exactly 20 ms more, on a tick; it stays there
    p, _ = engaged(mu_flank=0.1)
    T_s = 100.0
    lim = limit(p, T_s)
    runs = []
    for dt in (1e-3, 1e-4, 0.07, None):
        _, sim = engaged(mu_flank=0.1)
        t0 = sim.state.t
        del jumps[:]
        for F, span in ((-3.0 * lim, 0.01), (0.0, 0.05)):
            if dt is None:
                sim.advance(span, F, T_s=T_s)
            else:
                t_stop = sim.state.t + span
                while sim.state.t < t_stop - 1e-15:
                    sim.advance(min(dt, t_stop - sim.state.t), F, T_s=T_s)
        ev = _friction_events(jumps)
        assert [tag for _, tag in ev] == [ha.AX_STICK]
        assert ev[0][0] - t0 == pytest.approx(0.03, abs=1e-9)
        runs.append(sim.state)
    for s in runs[1:]:
        assert s.loc == L4 and s.v == 0.0
        assert s.x == pytest.approx(runs[0].x, abs=1e-12)
    assert runs[0].x == pytest.approx(p.x_f - 0.5 * 2.0 * lim / p.m * 0.01 * 0.03, rel=1e-9)


@pytest.mark.parametrize('name,over', [
    ('case2', {}), ('case3', {}), ('case1', {'xi0_deg': 0.0, 'dw0_rpm': 500.0}),
    # light friction: a slow sleeve slides through a contact (its speed down to 15 um/s at
    # 0.04316 s), the net force changing sign twice; without the REVERSE witness the axial
    # witnesses are not monotone over the span and one shot and ticks disagree
    ('case2', {'mu_flank': 0.001})])
def test_stick_slip_in_side_contacts_does_not_depend_on_the_step(name, over, jumps):
    p = case_params(name, **{'mu_flank': 0.1, 't_end': 0.1, **over})
    seqs, trs = [], []
    for dt in (None, 1e-3, 3.7e-5):
        sim = Simulator(p)
        del jumps[:]
        tr = []
        if dt is None:
            tr = sim.advance(p.t_end, p.F_act)
        else:
            while sim.state.t < p.t_end - 1e-15:
                tr += sim.advance(min(dt, p.t_end - sim.state.t), p.F_act)
        seqs.append(_friction_events(jumps))
        trs.append(tr)
    assert len(seqs[0]) >= 4
    for seq, tr in zip(seqs[1:], trs[1:]):
        assert [tag for _, tag in seq] == [tag for _, tag in seqs[0]]
        assert all(abs(a[0] - b[0]) < 1e-9 for a, b in zip(seq, seqs[0]))
        assert [(t.guard, t.dst) for t in tr] == [(t.guard, t.dst) for t in trs[0]]
        assert all(abs(a.t - b.t) < 1e-9 for a, b in zip(tr, trs[0]))


def test_no_tooth_inside_a_tooth_with_flank_friction():
    p = case_params('case1', xi0_deg=0.0, dw0_rpm=500.0, t_end=0.1, mu_flank=0.3)
    sim = Simulator(p)
    for _ in range(100):
        for tr in sim.advance(1e-3, p.F_act) + []:
            ex, ea = ha.penetration(tr.state, p)
            assert not (ex > 1e-9 and ea > 1e-9), tr
        ex, ea = ha.penetration(sim.state, p)
        assert not (ex > 1e-9 and ea > 1e-9), sim.state


def test_the_realistic_file_has_flank_friction():
    p = case_params('realistic')
    assert p.mu_flank == 0.1
    sim = Simulator(p)
    sim.run(p.t_end)
    assert sim.outcome() == 'engaged'


def test_an_undamped_stop_let_go_at_zero_compression_still_engages():
    # a random engagement of test_invariants (seed 101): the undamped front stop let go with
    # its surface d_y = -1e-15 m outside x0 + h_t (rounding, which the step size changes);
    # the sleeve meeting it again with |dw| <= omega_tol is engaged, in any stepping
    from engagements import draws, TICK
    d = draws(101, 250)[82]
    assert d.p.d == 0.0 and d.p.mu_flank > 0.0
    one = Simulator(d.p).advance(0.04, d.u.F)
    sim, ticked = Simulator(d.p), []
    for _ in range(40):
        ticked += sim.advance(TICK, d.u.F)
    assert [t.guard for t in one] == [t.guard for t in ticked] == [3, 7, 2, 7, 10]
    assert all(abs(a.t - b.t) < 1e-9 for a, b in zip(one, ticked))
