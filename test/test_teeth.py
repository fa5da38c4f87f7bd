"""Back-tapered flanks (issue 14): pull-in, pull-out, the slide along the flank, invariants."""
import math

from conftest import case_params
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import L1, L4, ParameterError, Simulator, teeth
from dogclutch_ros.core.params import DEG
from engagements import draws, TICK
import numpy as np
import pytest
from test_invariants import _same, _work, run_ticked, stepped_three_ways, violations


def engaged_start(beta_deg=3.0, mu_flank=0.0, T_s=100.0, T_g=-20.0, **over):
    """Params of an engaged start (realistic.yaml) with the taper and torques given."""
    return case_params('realistic', start_engaged=True, back_taper_deg=beta_deg,
                       mu_flank=mu_flank, T_s=T_s, T_g=T_g, **over)


def torque(p):
    """Torque [N m] the engaged teeth pass under the parameters' T_s, T_g (decision 8)."""
    return abs(p.J_red * ha.inputs(p, 0.0, p.T_s, p.T_g).a_rel)


def ticks(p, F, n, sim=None):
    """Step ``n`` 1 ms ticks with the pull F [N]; return the Simulator and its transitions."""
    sim = sim or Simulator(p)
    out = []
    for _ in range(n):
        out += sim.advance(TICK, F, T_s=p.T_s, T_g=p.T_g)
    return sim, out


@pytest.mark.parametrize('beta', [1.0, 3.0, 6.0, 15.0])
@pytest.mark.parametrize('mu', [0.0, 0.1, 0.3])
@pytest.mark.parametrize('T_s,T_g', [(100.0, -20.0), (-300.0, 40.0)])
def test_pull_out_takes_T_over_r_tan_beta_plus_atan_mu(beta, mu, T_s, T_g):
    p = engaged_start(beta, mu, T_s, T_g)
    F_out = teeth.pull_out(p, torque(p))
    assert F_out == pytest.approx(torque(p) / p.r * math.tan(beta * DEG + math.atan(mu)))
    held, _ = ticks(p, -0.999 * F_out, 30)
    assert held.state.loc == L4 and held.state.x == p.x_f and held.state.v == 0.0
    sim, out = ticks(p, -1.05 * F_out, 400)
    assert [t.guard for t in out] == [11] and sim.state.loc == L1
    # the slide's acceleration is the net of pull and pull-out force over the slide's
    # effective mass: it starts from rest at the threshold
    lk = teeth.lock(p, ha.inputs(p, 0.0, T_s, T_g).a_rel, -F_out, -1.0)
    assert abs(lk.acc_x) <= 1e-9 * F_out / p.m


@pytest.mark.parametrize('beta,mu,back_in', [(3.0, 0.0, True), (10.0, 0.1, True),
                                             (3.0, 0.1, False), (5.0, 0.1, False)])
def test_torque_pulls_a_half_out_sleeve_back_unless_friction_holds_it(beta, mu, back_in):
    # the back-taper's point: the gear cannot jump out; past atan(mu) it even pulls back in
    p = engaged_start(beta, mu)
    sim, _ = ticks(p, -2.0 * teeth.pull_out(p, torque(p)), 10)
    x_half = sim.state.x
    assert p.x0 < x_half < p.x_f and sim.state.v < 0.0
    sim, out = ticks(p, 0.0, 200, sim)
    assert out == [] and sim.state.loc == L4 and sim.state.v == 0.0 and sim.state.dw == 0.0
    assert (sim.state.x == p.x_f) == back_in
    assert (beta * DEG > math.atan(mu)) == back_in
    if not back_in:
        assert sim.state.x < x_half                 # it came to rest on the way out


def test_every_engaged_jump_leaves_xi_riding_on_x(monkeypatch):
    # a jump (stick, relock on the front stop) keeps xi' = sg tan(beta) x_s' / r: stopping
    # the sleeve stops the relative rotation with it
    seen = []
    jump = ha.jump

    def recording(s, w, p, u, xp=ha.SCALAR):
        new, guard = jump(s, w, p, u, xp)
        seen.append((int(w.tag), new, u))
        return new, guard
    monkeypatch.setattr(ha, 'jump', recording)
    p = engaged_start(10.0, 0.1)
    sim, _ = ticks(p, -2.0 * teeth.pull_out(p, torque(p)), 10)
    ticks(p, 0.0, 100, sim)
    tags = [t for t, _, _ in seen]
    assert ha.L4_STOP in tags
    for _, s, u in seen:
        slope = math.copysign(1.0, u.a_rel) * math.tan(p.back_taper) / p.r
        assert s.dw == pytest.approx(slope * s.v, abs=1e-15)


@pytest.mark.parametrize('beta', [3.0, 30.0])
def test_a_torque_reversal_sets_the_slide_onto_the_other_flank(beta):
    # plastic: the velocity loses its normal part on the newly loaded flank, no energy gained
    p = engaged_start(beta, 0.1, m=0.3)
    F = -3.0 * teeth.pull_out(p, torque(p))
    sim, _ = ticks(p, F, 3)
    s = sim.state
    assert s.v < 0.0 and s.dw != 0.0
    rev = p.replace(T_s=-p.T_s, T_g=-p.T_g)
    u = ha.inputs(rev, F, rev.T_s, rev.T_g)
    on = ha.settle(s, rev, u)
    slope = math.copysign(1.0, u.a_rel) * math.tan(p.back_taper) / p.r
    assert on.dw == pytest.approx(slope * on.v, rel=1e-12)
    assert ha.energy(on, p) < ha.energy(s, p)
    assert ha.settle(on, rev, u) == on                       # once on it, nothing changes
    prev = sim.state
    sim, _ = ticks(rev, F, 2, sim)
    assert off_flank(prev, sim.state, rev, u) <= 1e-12 * abs(sim.state.xi - prev.xi) + 1e-15


def test_pull_in_force_is_T_over_r_tan_beta():
    p = engaged_start(4.0, 0.0)
    assert teeth.pull_in(p, torque(p)) == pytest.approx(teeth.pull_out(p, torque(p)))
    assert teeth.pull_in(p, torque(p)) == pytest.approx(
        torque(p) / p.r * math.tan(4.0 * DEG), rel=1e-12)


@pytest.mark.parametrize('beta,mu', [(3.0, 0.0), (8.0, 0.2), (20.0, 0.05)])
def test_slide_rides_the_flank_and_the_energy_balance_closes(beta, mu):
    # no interpenetration: xi follows x along the inclined flank exactly; no energy from
    # nowhere: kinetic change = input work - friction (mu |N| along the surface)
    p = engaged_start(beta, mu, T_s=-300.0, T_g=40.0)
    u = ha.inputs(p, 0.0, p.T_s, p.T_g)
    F = -1.5 * teeth.pull_out(p, torque(p))
    lk = teeth.lock(p, u.a_rel, F, -1.0)
    sg = math.copysign(1.0, u.a_rel)
    sim = Simulator(p)
    s0 = sim.state
    E0 = ha.energy(s0, p)
    while sim.state.loc == L4:
        prev = sim.state
        out = sim.advance(TICK, F, T_s=p.T_s, T_g=p.T_g)
        s = out[-1].state if out else sim.state          # at g11, where the slide ends
        dx = s.x - s0.x
        ride = sg * math.tan(beta * DEG) * dx / p.r
        assert s.xi - s0.xi == pytest.approx(ride, rel=1e-9, abs=1e-15)
        th_s0, _, th_g0, _ = ha.sleeve_gear(s0, p)
        th_s, _, th_g, _ = ha.sleeve_gear(s, p)
        W = F * dx + p.T_s * (th_s - th_s0) + p.T_g * (th_g - th_g0)
        D = mu * abs(lk.N) * abs(dx) / math.cos(beta * DEG)
        assert ha.energy(s, p) - E0 == pytest.approx(W - D, rel=1e-9, abs=1e-9 * E0)
        assert prev.t < s.t
    assert [t.guard for t in out] == [11]


def test_flat_teeth_take_the_flat_path():
    p = engaged_start(0.0, 0.1)
    assert not teeth.tapered(p) and ha.sliding(p)
    assert ha.sliding(engaged_start(0.0, 0.0))    # flat and frictionless: no pull held (9)
    assert ha.sliding(engaged_start(2.0, 0.0)) and teeth.tapered(engaged_start(2.0, 0.0))


@pytest.mark.parametrize('over,why', [
    ({'back_taper_deg': -1.0}, 'out of range'), ({'back_taper_deg': 31.0}, 'out of range'),
    ({'back_taper_deg': 3.0, 'contact': 'printed'}, 'unilateral'),
    ({'back_taper_deg': 30.0, 'mu_flank': 1.0, 'm': 0.02}, 'wedge')])
def test_geometry_is_validated(over, why):
    with pytest.raises(ParameterError, match=why):
        case_params('realistic', **over)


@pytest.mark.parametrize('beta', [0.5, 10.0, 30.0])
def test_penetration_measures_the_tapered_tooth(beta):
    # the gap widens by tan(beta) (x_s - x0) / r on each side, into the front stop's
    # compression too; a sleeve in the widened gap is clear of the tooth, one past the
    # receded flank is inside by what it is past it (a flat tooth would count the recess in)
    p = case_params('realistic', back_taper_deg=beta)
    flat = p.replace(back_taper=0.0)
    base = 3 * p.phi
    for u in (0.3 * p.h_t, p.h_t, p.h_t + 1e-5):         # the last: the stop pressed
        o = math.tan(beta * DEG) * u / p.r
        assert teeth.flank_offset(p, p.x0 + u) == pytest.approx(o, rel=1e-12)
        for xi, inside in ((base + p.Phi_b + 0.5 * o, -0.5 * o),
                           (base + p.phi - 0.5 * o, -0.5 * o),
                           (base + p.Phi_b + o + 1e-4, 1e-4), (base + p.phi - o - 2e-4, 2e-4)):
            s = ha.State(0.0, p.x0 + u, 0.0, xi, 0.0, 0.0, 0.0)
            want = (u, inside) if inside > 0.0 else (0.0, 0.0)     # clear: nothing inside
            assert ha.penetration(s, p) == pytest.approx(want, rel=1e-9, abs=1e-12)
            assert ha.penetration(s, flat) == pytest.approx((u, inside + o), rel=1e-9,
                                                            abs=1e-12)
    assert teeth.flank_offset(p, p.x0) == teeth.flank_offset(flat, p.x_f) == 0.0


def _taper_draws(seed, n):
    """Random engagements (test/engagements.py) with tapered flanks, half from engaged."""
    rng = np.random.default_rng(seed + 7_000)
    out = []
    for d in draws(seed, n):
        over = {'back_taper': float(rng.uniform(0.2, 15.0)) * DEG}
        if rng.random() < 0.5:
            over['start_engaged'] = True
        try:
            p = d.p.replace(**over)
        except ParameterError:                     # a wedge: refused, nothing to step
            continue
        u = d.u
        if p.start_engaged:
            # pulls around the pull-out force, and torques that load either flank
            T_s, T_g = float(rng.uniform(-300.0, 300.0)), float(rng.uniform(-50.0, 50.0))
            u0 = ha.inputs(p, 0.0, T_s, T_g)
            F = -float(rng.uniform(0.5, 3.0)) * teeth.pull_out(p, abs(p.J_red * u0.a_rel))
            F = F if rng.random() < 0.9 else float(rng.uniform(-300.0, 300.0))
            u = ha.inputs(p, F, T_s, T_g)
        out.append(d._replace(p=p, u=u))
    return out


def off_flank(a, b, p, u):
    """
    How far [rad] state b is off the loaded tapered flank that engaged state a rides on.

    Engaged, the lock keeps the normal gap: ``xi - sg tan(beta) x_s / r`` stays (teeth.py);
    any change is the sleeve tooth going into the gear's flank or leaving it.
    """
    sg = math.copysign(1.0, u.a_rel) if u.a_rel else 0.0
    slope = sg * math.tan(p.back_taper) / p.r
    return abs((b.xi - a.xi) - slope * (b.x - a.x))


def run_riding(d):
    """Step a draw in ticks (test_invariants.run_ticked) and check the ride on the flank."""
    problems, trs = run_ticked(d)
    sim, prev = Simulator(d.p), None
    for _ in range(d.ticks):
        for s in [t.state for t in sim.advance(TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
                  ] + [sim.state]:
            if prev is not None and prev.loc == L4 and s.t > prev.t:
                gap = off_flank(prev, s, d.p, d.u)
                if gap > 1e-12 + 1e-9 * abs(s.xi - prev.xi):
                    problems.append(f't={s.t:.9f}: off the flank by {gap:.3g} rad')
            prev = s if s.loc == L4 else None
    return problems, trs


@pytest.mark.parametrize('seed', range(4))
def test_invariants_over_random_tapered_engagements(seed):
    # no interpenetration (also along the tapered flank), no energy from nowhere, stops hold
    bad, pulled = [], 0
    for d in _taper_draws(seed, 500):
        problems, trs = run_riding(d)
        pulled += any(t.guard == 11 for t in trs)
        if problems:
            bad.append(f'{problems[0]}  ({d.p})')
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert pulled > 50                              # the slide is exercised


@pytest.mark.parametrize('seed', range(300, 302))
def test_step_size_does_not_change_tapered_transitions(seed):
    bad = stepped_three_ways(_taper_draws(seed, 150), seed)
    assert not bad, f'{len(bad)} of 150: ' + '\n'.join(bad[:5])


def test_simulate_runs_an_engaged_start_to_its_pull_out():
    p = engaged_start(3.0, 0.1)
    F_out = teeth.pull_out(p, torque(p))
    held, _, _ = report.simulate(p.replace(F_act=-0.99 * F_out, t_end=0.1), dt_out=TICK)
    assert held.outcome() == 'engaged' and held.state.t == pytest.approx(0.1)
    out, trans, _ = report.simulate(p.replace(F_act=-1.2 * F_out, t_end=0.1), dt_out=TICK)
    assert out.outcome() == 'not_engaged' and [t.guard for t in trans] == [11]


def test_shipped_config_holds_600_N_and_lets_700_N_pull_out():
    # config/back_taper.yaml and the README: 200 N m through 3 deg flanks, mu_flank 0.1
    p = case_params('back_taper')
    assert torque(p) == pytest.approx(200.0)
    assert teeth.pull_in(p, 200.0) == pytest.approx(221.6, abs=0.1)
    assert teeth.pull_out(p, 200.0) == pytest.approx(647.8, abs=0.1)
    held, trans, _ = report.simulate(p)
    assert held.outcome() == 'engaged' and trans == []
    out, trans, _ = report.simulate(p.replace(F_act=-700.0))
    assert [t.guard for t in trans] == [11] and trans[0].t == pytest.approx(0.0357, abs=1e-4)


def _pull_then_let_go(rng, d):
    """Return an engaged start pulled part way out, then let go: ``(p, [Inputs per tick])``."""
    p = d.p.replace(start_engaged=True)
    T_s, T_g = float(rng.uniform(-300.0, 300.0)), float(rng.uniform(-50.0, 50.0))
    F_out = teeth.pull_out(p, abs(p.J_red * ha.inputs(p, 0.0, T_s, T_g).a_rel))
    n = int(rng.integers(1, 15))
    pull = ha.inputs(p, -float(rng.uniform(1.2, 4.0)) * F_out - 1.0, T_s, T_g)
    flip = -1.0 if rng.random() < 0.3 else 1.0      # the torque reversed: the other flank
    rest = ha.inputs(p, float(rng.uniform(-0.9 * F_out, 300.0)), flip * T_s, flip * T_g)
    return p, [pull] * n + [rest] * (40 - n)


@pytest.mark.parametrize('seed', range(2))
def test_pulled_and_let_go_the_invariants_hold_and_the_step_does_not_matter(seed):
    # a sleeve pulled part way out and let go: stuck half-way, pulled back in and relocked
    # on the front stop, or pulled out after all; each tick also stepped in random pieces
    rng = np.random.default_rng(seed + 9_000)
    back = 0
    for d in _taper_draws(seed + 50, 150):
        p, us = _pull_then_let_go(rng, d)
        a, b = Simulator(p), Simulator(p)
        E0, W, prev = ha.energy(a.state, p), 0.0, a.state
        for u in us:
            ta = a.advance(TICK, u.F, T_s=u.T_s, T_g=u.T_g)
            t_end, tb = b.state.t + TICK, []
            while b.state.t < t_end:
                dt = min(t_end - b.state.t, float(rng.choice([1e-5, 3.7e-5, 2.5e-4])))
                tb += b.advance(dt, u.F, T_s=u.T_s, T_g=u.T_g)
            assert _same(ta, tb), (p, [t.guard for t in ta], [t.guard for t in tb])
            for s in [t.state for t in ta] + [a.state]:
                W += _work(prev, s, p, u)
                if prev.loc == L4 and s.loc == L4 and s.t > prev.t:
                    assert off_flank(prev, s, p, u) <= 1e-12 + 1e-9 * abs(s.xi - prev.xi), p
                prev = s
                assert not violations(s, p, E0, W, u), (violations(s, p, E0, W, u), p)
        back += a.state.loc == L4 and a.state.x == p.x_f
    assert back > 10                                # relocked on the front stop
