"""Back-tapered flanks in free flight and side impacts (issue 14, docs/model.md decision 10)."""
import copy
import math

from conftest import case_params
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import batch, ParameterError, Simulator, taper, teeth
from dogclutch_ros.core.channel import ZenoError
from dogclutch_ros.core.params import DEG
from engagements import draws, TICK
import numpy as np
import pytest
from test_invariants import (_same, cut_on_events, run_ticked, stepped_three_ways,
                             undamped_energy_errors)

SIDE = (2, 3)           # l1 -> l6 (or l3 past the root): a side impact on a flank


def side_draws(seed, n):
    """
    Random engagements (test/engagements.py) with back-tapered flanks, 0.5 to 30 deg.

    Knife-edges among them: undamped, arrivals at x0 and at the root x0 + h_t on a tick,
    corners, and x0-on-tick draws without mismatch on a flank's edge (the tapered flank
    recedes from a sleeve that follows it).  Half have flank friction (engagements.py), kept
    below the wedge (teeth.wedged); teeth the taper would leave no root of are refused at
    load, and left out.
    """
    rng = np.random.default_rng(seed + 23_000)
    out = []
    for d in draws(seed, n):
        p = d.p
        over = {'back_taper': float(rng.uniform(0.5, 30.0)) * DEG}
        if d.kind == 'x0_on_tick' and rng.random() < 0.5:
            over['dw0'], over['xi0'] = 0.0, (p.Phi_b if rng.random() < 0.5 else 0.0)
        q = p.replace(mu_flank=0.0, **over)
        mob = teeth.mobility(q)
        wedge = mob.w0 / max(abs(mob.w1), 1e-300)
        if p.mu_flank >= wedge:
            over['mu_flank'] = 0.5 * wedge
        try:
            q = p.replace(**over)
        except ParameterError:
            continue
        out.append(d._replace(p=q, u=ha.inputs(q, d.u.F, d.u.T_s, d.u.T_g)))
    return out


@pytest.mark.parametrize('seed', range(4))
def test_invariants_over_random_tapered_side_impacts(seed):
    # no interpenetration of the tapered tooth beyond the active contact (penetration
    # measures the receded flanks), no energy from nowhere, stops hold: at every event and
    # tick end, side impacts on the tapered flank (l6) and past its root (l3) among them
    bad, met, inside, root = [], 0, 0, 0
    for d in side_draws(seed, 400):
        problems, trs = run_ticked(d)
        met += any(t.dst == taper.L6 for t in trs)
        inside += any(t.dst == taper.L6 and t.state.x < d.p.x0 + d.p.x_fed for t in trs)
        root += any(t.guard == taper.G15 for t in trs)
        if problems:
            bad.append(f'{problems[0]}  ({d.p})')
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert met > 100 and inside > 20 and root > 20          # all of it is exercised


@pytest.mark.parametrize('seed', range(800, 803))
def test_step_size_does_not_change_tapered_side_impacts(seed):
    bad = stepped_three_ways(side_draws(seed, 200), seed)
    assert not bad, f'{len(bad)} of 200: ' + '\n'.join(bad[:5])


@pytest.mark.parametrize('seed', range(820, 822))
def test_a_step_ending_exactly_on_a_tapered_flank_event_takes_it_as_one_shot_does(seed):
    # ticks of half the one-shot time of a flank met (g2, g3), left (g7, g9), its root
    # passed (g15), a face impact or x0 crossed free, so a tick ends exactly on it
    bad, cuts = cut_on_events(side_draws(seed, 300), (1, 2, 3, 7, 9, taper.G15))
    assert not bad, f'{len(bad)} of {cuts}: ' + '\n'.join(bad[:5])
    assert cuts > 800


@pytest.mark.parametrize('seed', range(840, 843))
def test_undamped_frictionless_tapered_flanks_close_the_energy_balance(seed):
    # no damping, no friction: the flank lets go at zero compression and its root keeps its
    # spring's energy, so E = E0 + W at every event and tick until the lock (g10, which
    # dissipates by design) or an end stop pressed (left out, as test_chamfer does); on flat
    # tips a contact left still pressed (the gap arriving under the face, g6; the sleeve
    # sliding out below x0, g9) takes its spring's energy (decision 2), and the balance goes
    # on from there
    bad, met = undamped_energy_errors(side_draws(seed, 300), taper.L6, resets=(6, 9))
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert met > 50


def flank_start(beta_deg, **over):
    """Return Params of a sleeve flying into a gap past the overlap, onto its leading flank."""
    p = case_params('case2', back_taper_deg=beta_deg, F_act=0.0, v_s0=0.0, d=0.0, d_t=0.0,
                    **over)
    return p.replace(x_s_i=p.x0 - 1e-3, xi0=p.Phi_b - 1e-3)


@pytest.mark.parametrize('beta', [0.5, 5.0, 30.0])
def test_a_frictionless_side_impact_pulls_the_sleeve_in_by_tan_beta(beta):
    # the tapered flank's normal (-sin beta, cos beta) in (x_s, r xi): the impulse turns the
    # sleeve tooth back and pulls it in, m dv against J_red |dw| / r as tan(beta)
    p = flank_start(beta)
    s0 = ha.State(0.0, p.x0 + 2e-3, 0.0, p.Phi_b - 1e-4, 10.0, 0.0, 0.0)
    sim = Simulator(p, s0)
    tr = sim.advance(0.01, 0.0)
    assert [(t.src, t.dst, t.guard) for t in tr][:2] == [(1, taper.L6, 2), (taper.L6, 1, 7)]
    out = tr[1].state
    assert out.dw < s0.dw and out.v > 0.0          # reversed or not: the light sleeve moves
    ratio = (p.m * out.v) / (p.J_red * (s0.dw - out.dw) / p.r)
    assert ratio == pytest.approx(math.tan(beta * DEG), rel=1e-9)
    assert ha.energy(out, p) == pytest.approx(ha.energy(s0, p), rel=1e-12)


def test_a_vanishing_taper_is_the_flat_flank():
    # beta -> 0: the same side impacts, l6 in place of l3, at the same times
    for d in draws(7, 60):
        flat = Simulator(d.p).advance(d.ticks * TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        p = d.p.replace(back_taper=1e-9)
        thin = [t for t in Simulator(p).advance(d.ticks * TICK, d.u.F, T_s=d.u.T_s,
                                                T_g=d.u.T_g) if t.guard != taper.G15]
        thin = [t.__class__(t.t, ha.L3 if t.src == taper.L6 else t.src,
                            ha.L3 if t.dst == taper.L6 else t.dst, t.guard) for t in thin]
        n = min(len(flat), 20)
        assert _same(flat[:n], thin[:n]), (d.kind, [t.guard for t in flat][:12],
                                           [t.guard for t in thin][:12])


def test_flat_teeth_and_chamfered_tips_keep_flat_flanks_in_side_impacts():
    assert not taper.sides(case_params('case2'))
    assert taper.sides(case_params('case2', back_taper_deg=3.0))
    assert not taper.sides(case_params('chamfer', back_taper_deg=3.0))


@pytest.mark.parametrize('over,why', [
    ({'back_taper_deg': 30.0, 'h_t': 0.05, 'x_fed': 0.001}, 'must leave a tooth'),
    ({'back_taper_deg': 30.0, 'm': 0.01, 'k_t': 6.7e8}, 'tapered flank contact a natural'),
    ({'back_taper_deg': 3.0, 'mu_flank': 1.0, 'm': 0.02}, 'wedge')])
def test_the_taper_is_validated_in_one_line(over, why):
    with pytest.raises(ParameterError, match=why):
        case_params('case2', **over)


def test_the_batch_refuses_tapered_side_impacts():
    p = case_params('case2', back_taper_deg=3.0)
    with pytest.raises(ParameterError, match='back_taper_deg'):
        batch.run(p, np.zeros(2), p.dw0, p.F_act)


def root_hold(pull, beta=5.0, t_end=0.3, **over):
    """
    Step a sleeve 1 mm short of the root, the torque turning the gear onto its leading flank.

    ``pull`` [-] is the pull F_act as a fraction of the pull-in ``T / r tan(beta)`` of the
    torque ``T = J_red a_rel`` the teeth pass at rest.  Returns the Params, the torque and
    the transitions of 1 ms ticks to t_end [s].
    """
    p = case_params('case2', back_taper_deg=beta, T_s=-500.0, T_g=0.0, v_s0=0.0, **over)
    x = p.x_f - 1e-3
    s0 = ha.State(0.0, x, 0.0, p.Phi_b + teeth.flank_offset(p, x) - 1e-4, 0.0, 0.0, 0.0)
    T = p.J_red * abs(ha.inputs(p, 0.0, p.T_s).a_rel)
    F = -pull * teeth.pull_in(p, T)
    sim, trs = Simulator(p, s0), []
    for _ in range(round(t_end / TICK)):
        trs += sim.advance(TICK, F, T_s=p.T_s)
        for s in [t.state for t in trs[-3:]] + [sim.state]:
            assert min(ha.penetration(s, p)) <= 1e-12          # never inside the tooth
    return p, F, sim, trs


@pytest.mark.parametrize('beta', [1.0, 5.0, 20.0])
def test_a_pull_short_of_the_pull_in_holds_the_sleeve_at_the_root(beta):
    # the incline pulls the sleeve in, the stop and the pull push it back: it bounces
    # between the two ever shorter at the kink, and is held there (l7) with x_s' = 0
    p, F, sim, trs = root_hold(0.95, beta)
    assert any(t.dst == taper.L7 for t in trs)
    assert sim.state.loc == taper.L7 and sim.state.x == p.x_f and sim.state.v == 0.0
    held = next(t.t for t in trs if t.dst == taper.L7)
    assert sum(t.t > held for t in trs) <= 2            # no chatter once held


@pytest.mark.parametrize('beta', [1.0, 5.0, 20.0])
def test_a_pull_past_the_pull_in_slides_the_sleeve_down_the_incline_and_out(beta):
    # held at the root, the pull raised to 1.5 T / r tan(beta): down the incline (l6, g15)
    # and out of the gear (g9 below x0 + x_fed), never inside the tooth
    p, _, sim, trs = root_hold(0.95, beta)
    assert sim.state.loc == taper.L7
    T = p.J_red * abs(ha.inputs(p, 0.0, p.T_s).a_rel)
    out = []
    for _ in range(200):
        out += sim.advance(TICK, -1.5 * teeth.pull_in(p, T), T_s=p.T_s)
        assert min(ha.penetration(sim.state, p)) <= 1e-12
    # the step's inputs let the hold go (taper.settle: l3 at rest on the root, a
    # transition at the step's start), and the sleeve takes the root down the incline at once
    first = [(t.src, t.dst, t.guard) for t in out[:2]]
    assert first == [(taper.L7, ha.L3, taper.G15), (ha.L3, taper.L6, taper.G15)]
    assert out[0].t == pytest.approx(0.3, abs=1e-12) and out[1].t - 0.3 < 1e-6
    assert sim.state.x < p.x0 + p.x_fed and sim.state.loc == ha.L1


def test_the_root_holds_a_held_sleeve_as_long_as_the_pull_is_below_the_pull_in():
    # the hold is decided on the incline's push and the pull alone: 0.95 holds to the end,
    # 1.05 of the pull-in never reaches l7 (the incline cannot bring the sleeve in)
    assert root_hold(0.95)[2].state.loc == taper.L7
    p, F, sim, trs = root_hold(1.05)
    assert not any(t.dst == taper.L7 for t in trs) and sim.state.loc != taper.L7


def held_at_root(rng, n, mus=(0.0,), **over):
    """Yield ``(beta, mu_flank, p, sim)`` of those of n random root_hold(0.95) held (l7)."""
    for _ in range(n):
        beta = float(rng.choice([1.0, 5.0, 20.0, rng.uniform(0.5, 30.0)]))
        mu = float(rng.choice(mus))
        p, _, sim, _ = root_hold(0.95, beta, mu_flank=mu, **over)
        if sim.state.loc == taper.L7:
            yield beta, mu, p, sim


def pushed(sim, p, F, ticks):
    """Step sim by ``ticks`` 1 ms ticks at F [N]: the transitions, the sleeve never inside."""
    trs = []
    for _ in range(ticks):
        trs += sim.advance(TICK, F, T_s=p.T_s)
        assert min(ha.penetration(sim.state, p)) <= 1e-12
    return trs


@pytest.mark.parametrize('seed', range(2))
def test_a_pull_at_the_pull_in_holds_or_lets_go_without_chatter(seed):
    # the knife-edge of the hold: a held sleeve pulled by the pull-in itself, to a few
    # roundings (review 2026-12-25: the hold let go by the rounding of its rotation and was
    # held again at once, a ZenoError, in 2 of 18 such runs); held or slid out, it never
    # chatters at the root
    rng = np.random.default_rng(seed + 31_000)
    bad, held = [], 0
    for beta, mu, p, sim in held_at_root(rng, 30, (0.0, 0.05)):
        held += 1
        T = p.J_red * abs(ha.inputs(p, 0.0, p.T_s).a_rel)
        F = -teeth.pull_in(p, T) * (1.0 + float(rng.choice([0.0, 1e-9, -1e-9, 1e-12])))
        try:
            trs = pushed(sim, p, F, 100)
        except ZenoError as e:
            bad.append(f'beta {beta:g} deg, mu_flank {mu:g}, F {F!r}: {e}')
            continue
        if len(trs) > 4:
            bad.append(f'beta {beta:g} deg, mu_flank {mu:g}, F {F!r}: {len(trs)} transitions')
    assert not bad, f'{len(bad)} of {held}: ' + '\n'.join(bad[:5])
    assert held >= 12                           # the knife-edge is reached, not skipped


@pytest.mark.parametrize('seed', range(2))
def test_a_held_sleeve_pushed_in_by_a_crawl_rests_on_the_stop(seed):
    # held at the root, then pushed in by anything from 1e-12 N up (a controller's force
    # decaying to 0 passes them all): it goes up onto the stop and rests there.  Before
    # (review 2026-12-25): 1e-12 N moved it less than x's rounding, the stop's press and
    # release took turns at the step's end (ZenoError); 1e-9 to 1e-6 N bounced it between
    # the stop and the incline at 5 kHz, some 500 transitions in 50 ms
    rng = np.random.default_rng(seed + 32_000)
    bad, held = [], 0
    for beta, _, p, sim0 in held_at_root(rng, 20, t_end=0.2):
        held += 1
        for F in [1e-12, 1e-9, 1e-6, float(10.0 ** rng.uniform(-13.0, 1.0))]:
            sim = copy.deepcopy(sim0)
            try:
                trs = pushed(sim, p, F, 50)
            except ZenoError as e:
                bad.append(f'beta {beta:g} deg, F {F!r} N: {e}')
                continue
            s = sim.state
            if [(t.src, t.dst) for t in trs] != [(taper.L7, ha.L3)] or not s.ax_on \
                    or s.x < p.x_f:
                bad.append(f'beta {beta:g} deg, F {F!r} N: {len(trs)} transitions, '
                           f'l{s.loc}, x_s - x_f = {s.x - p.x_f:.3g} m, pressed {s.ax_on}')
    assert not bad, f'{len(bad)} of {4 * held}: ' + '\n'.join(bad[:5])
    assert held >= 10


@pytest.mark.parametrize('seed', range(2))
def test_a_sleeve_pushed_up_the_incline_by_a_crawl_comes_to_rest_on_the_stop(seed):
    # pushed in by 1e-13 to 1 N from 1 mm short of the root, the torque's incline takes the
    # sleeve up onto the stop: its bounces end and it rests there (or engages), quietly.
    # Before (review 2026-12-25): a push below ~1e-4 N, within the rounding of the stop's
    # witness (k x_s against k (x0 + h_t)), let the resting stop go at a step's end and
    # press it again at once, without end (a ZenoError, 3 of 30); before the bounce rule
    # too, the sleeve chattered between the stop and the incline (154 transitions)
    rng = np.random.default_rng(seed + 33_000)
    bad = []
    for _ in range(30):
        beta = float(rng.choice([1.0, 5.0, 20.0, rng.uniform(0.5, 30.0)]))
        pull = -float(10.0 ** rng.uniform(-13.0, 0.0)) / 8.0      # of the pull-in, ~8 N
        try:
            p, F, sim, trs = root_hold(pull, beta, t_end=0.1)
        except ZenoError as e:
            bad.append(f'beta {beta:g} deg, F {-pull:g} of the pull-in: {e}')
            continue
        s, late = sim.state, [t for t in trs if t.t > 0.06]
        if late or not (s.loc == ha.L4 or (s.loc == ha.L3 and s.ax_on and s.x >= p.x_f)):
            bad.append(f'beta {beta:g} deg, F {F!r} N: {len(late)} transitions after 60 ms, '
                       f'l{s.loc}, pressed {s.ax_on}')
    assert not bad, f'{len(bad)} of 30: ' + '\n'.join(bad[:5])
