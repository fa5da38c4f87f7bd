"""
Properties over thousands of random engagements, knife-edges included (test/engagements.py).

At every transition and every tick end: no tooth inside a tooth beyond the active contact's
compression, end stops hold, no energy from nowhere (stored <= initial + input work).
Stepping in one go, in 1 ms ticks and in random steps gives the same transitions, and so
does `dogclutch simulate --dt-out` (report.simulate).
"""
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import bevel
from dogclutch_ros.core import Simulator
from dogclutch_ros.core.simulator import StageChange, ZenoError
from engagements import draws, TICK
import numpy as np
import pytest

N_TICKED = 10_000      # engagements checked at every event and tick
N_STEPPED = 1_000      # engagements also stepped three ways
TOL_X, TOL_A = 1e-9, 1e-9
PULL_TOL = 1e-3     # N: far above the rounding of terms up to k x ~ 1e8 N, far below a real pull


def _work(a, b, p, u):
    """Work [J] of the held inputs between states a and b (Eq. 22-24 with T_s, T_g)."""
    th_s0, _, th_g0, _ = ha.sleeve_gear(a, p)
    th_s1, _, th_g1, _ = ha.sleeve_gear(b, p)
    return u.F * (b.x - a.x) + u.T_s * (th_s1 - th_s0) + u.T_g * (th_g1 - th_g0)


def undamped_energy_errors(ds, loc, resets=()):
    """
    Step draws in ticks without damping and friction: ``(errors, states in loc)``.

    Every contact lets go at zero compression and every switch keeps the spring's energy, so
    E = E0 + W (:func:`_work`) at every event and tick, to 1e-9, until the lock (g10, which
    dissipates by design) or an end stop pressed (left out: an undamped stop grazed at a
    tick's end can stay pressed past its level on flat teeth too).  A guard of ``resets``
    ends a contact still pressed, whose spring's energy is dissipated by design: the balance
    goes on from there.
    """
    bad, met = [], 0
    for d in ds:
        p = d.p.replace(d=0.0, d_t=0.0, mu=0.0, mu_flank=0.0)
        u = ha.inputs(p, d.u.F, d.u.T_s, d.u.T_g)
        sim = Simulator(p)
        E0, W, prev = ha.energy(sim.state, p), 0.0, sim.state
        stop = False
        for _ in range(d.ticks):
            trs = sim.advance(TICK, u.F, T_s=u.T_s, T_g=u.T_g)
            for s in [t.state for t in trs] + [sim.state]:
                met += s.loc == loc
                if s.loc == ha.L4 or (s.ax_on and s.loc in (ha.L1, ha.L3)):
                    stop = True
                    break
                W += _work(prev, s, p, u)
                prev = s
                err = ha.energy(s, p) - E0 - W
                if err < 0.0 and any(t.state is s and t.guard in resets for t in trs):
                    E0, err = E0 + err, 0.0
                if abs(err) > 1e-9 * (E0 + abs(W)) + 1e-12:
                    bad.append(f'{d.kind} t={s.t:.9f} l{s.loc}: {err:.3g} J')
                    break
            if bad or stop:
                break
    return bad, met


def violations(s, p, E0, W, u):
    """List what is wrong with state s (empty if nothing)."""
    bad = []
    ex, ea = ha.penetration(s, p)
    if ex > TOL_X and ea > TOL_A:
        bad.append(f'inside a tooth by {ex:.3g} m, {ea:.3g} rad beyond the contact')
    if s.loc == ha.L4:
        # flank friction or a back-taper lets a pull move the engaged sleeve back, never
        # past the stop
        if s.x != p.x_f and not (ha.sliding(p) and p.x0 <= s.x < p.x_f):
            bad.append(f'engaged at x = {s.x!r}')
    else:
        # an end stop's spring and kept surface (l1, l3); l2's and l5's are the face's, the
        # bevel's: there no stop may be passed at all
        stop = s.loc in (ha.L1, ha.L3)
        comp = (s.d_y if stop else 0.0) + TOL_X
        pressed = s.ax_on and stop
        if s.x > p.x_f + TOL_X and not (pressed or s.x - p.x_f <= comp):
            bad.append(f'through the front stop: x = {s.x:.9g} m')
        if s.x < p.x_s_i - TOL_X and not (pressed or p.x_s_i - s.x <= comp):
            bad.append(f'through the back stop: x = {s.x:.9g} m')
    if p.unilateral:
        # a pressing spring-damper never pulls (the reference check found an undamped stop
        # pressing from the other stop's kept surface, a pull of 234 N held to the end)
        if s.ax_on and s.loc in (ha.L1, ha.L2, ha.L3):
            a, b, c = ha.spring_law(p, ha.stop_level(s, p), ha.stop_sign(s, p))
            if a * s.x + b * s.v - c < -PULL_TOL:
                bad.append(f'the axial contact pulls: {a * s.x + b * s.v - c:.3g} N')
        if s.rel_on and s.loc == ha.L3:
            a, b, c = ha.flank_law(p, s.xi_c0, s.side)
            if a * s.xi + b * s.dw - c < -PULL_TOL * p.r:
                bad.append(f'the flank pulls: {a * s.xi + b * s.dw - c:.3g} N m')
    E = ha.energy(s, p)
    lock = 0.5 * u.F ** 2 / p.k if s.loc == ha.L4 else 0.0   # the lock sets x = x0 + h_t
    if E - E0 - W > 1e-9 * (E0 + abs(W)) + 1e-12 + lock:
        bad.append(f'energy created: {E - E0 - W:.3g} J (stored {E:.6g} J)')
    return bad


def run_ticked(d):
    """
    Step a draw in 1 ms ticks, checking every state; return (problems, transitions).

    A step refusing a contact pressed past what the model builds (simulator.pressed_through,
    a spring too soft for its load) ends a chamfered run there: the state is as before it.
    Flat teeth's draws are never refused (a refusal there fails the test).
    """
    p, u = d.p, d.u
    sim = Simulator(p)
    E0, W = ha.energy(sim.state, p), 0.0
    out, trs = [], []
    for _ in range(d.ticks):
        prev = sim.state
        try:
            step = sim.advance(TICK, u.F, T_s=u.T_s, T_g=u.T_g)
        except ZenoError as e:
            if 'too soft' not in str(e) or not bevel.chamfered(p):
                raise
            break
        for tr in step:
            W += _work(prev, tr.state, p, u)
            prev = tr.state
            trs.append(tr)
            out += [f'{d.kind} t={tr.state.t:.9f} l{tr.state.loc}: {v}'
                    for v in violations(tr.state, p, E0, W, u)]
        W += _work(prev, sim.state, p, u)
        out += [f'{d.kind} t={sim.state.t:.9f} l{sim.state.loc}: {v}'
                for v in violations(sim.state, p, E0, W, u)]
        if out:
            break
    return out, trs


@pytest.mark.parametrize('seed', range(10))
def test_no_interpenetration_no_energy_from_nowhere_stops_hold(seed):
    bad = []
    for d in draws(seed, N_TICKED // 10):
        problems, _ = run_ticked(d)
        if problems:
            bad.append(f'{problems[0]}  ({d.p})')
    assert not bad, f'{len(bad)} of {N_TICKED // 10} engagements: ' + '\n'.join(bad[:5])


def _same(a, b):
    """Transition lists a and b agree (guards, locations, times to 1e-9 s)."""
    if [(t.guard, t.src, t.dst) for t in a] != [(t.guard, t.src, t.dst) for t in b]:
        return False
    return all(abs(x.t - y.t) < 1e-9 for x, y in zip(a, b))


@pytest.mark.parametrize('seed', range(100, 104))
def test_step_size_does_not_change_the_transitions(seed):
    bad = stepped_three_ways(draws(seed, N_STEPPED // 4), seed)
    assert not bad, f'{len(bad)} of {N_STEPPED // 4}: ' + '\n'.join(bad[:5])


def three_ways(d, rng):
    """Step draw d in one shot, in 1 ms ticks and in random steps; return how they differ."""
    p, u = d.p, d.u
    t_end = d.ticks * TICK
    _, ticked = run_ticked(d)
    one = Simulator(p).advance(t_end, u.F, T_s=u.T_s, T_g=u.T_g)
    sim, rand = Simulator(p), []
    while sim.state.t < t_end:
        dt = min(t_end - sim.state.t, float(rng.choice([1e-6, 3.7e-5, 1e-4, 2e-3])))
        rand += sim.advance(dt, u.F, T_s=u.T_s, T_g=u.T_g)
    n = min(len(one), 40)            # long light bouncing is chaotic (docs/model.md)
    if _same(one[:n], ticked[:n]) and _same(one[:n], rand[:n]):
        return ''
    return (f'{d.kind}: {[t.guard for t in one][:12]} vs {[t.guard for t in ticked][:12]} '
            f'vs {[t.guard for t in rand][:12]}')


def stepped_three_ways(ds, seed):
    """Return how each of the draws ds differs stepped three ways (:func:`three_ways`)."""
    rng = np.random.default_rng(seed)
    return [m for m in (three_ways(d, rng) for d in ds) if m]


def _stepped(d, dt, t_end):
    """Step draw d in steps of dt [s] to t_end: (transitions, first state inside a tooth)."""
    sim, out, inside = Simulator(d.p), [], None
    while sim.state.t < t_end and inside is None:
        trs = sim.advance(min(dt, t_end - sim.state.t), d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        out += trs
        for s in [t.state for t in trs] + [sim.state]:
            ex, ea = ha.penetration(s, d.p)
            if ex > 1e-9 and ea > 1e-9 and inside is None:
                inside = f't={s.t!r} l{s.loc} inside by {ex:.3g} m, {ea:.3g} rad'
    return out, inside


def cut_on_events(ds, guards):
    """
    Cut draws ``ds`` on their events: ``(problems, cuts)``.

    Each draw's first six events of ``guards`` or x0 crossed free (a stage change to 1 or 2)
    in one shot, and for each, ticks of half its time and of its time, so a tick ends
    exactly on it: the same transitions as one shot (the first 40, to 1e-9 s), never inside
    a tooth.
    """
    bad, cuts = [], 0
    for d in ds:
        t_end = d.ticks * TICK
        sim = Simulator(d.p)
        one = sim.advance(t_end, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        times = [e.t for e in sim.step_events
                 if (e.stage in (1, 2) if isinstance(e, StageChange) else e.guard in guards)]
        n = min(len(one), 40)
        for t_ev in times[:6]:
            cuts += 1
            for dt in (0.5 * t_ev, t_ev):
                trs, inside = _stepped(d, dt, t_end)
                if inside or not _same(one[:n], trs[:n]):
                    bad.append(f'{d.kind} ticks of {dt!r} s: {inside or ""} '
                               f'{[t.guard for t in one][:10]} vs {[t.guard for t in trs][:10]}')
                    break
    return bad, cuts


def test_a_step_ending_exactly_on_x0_takes_the_face_impact_as_one_shot_does():
    # a tick can end where x rounds to x0 with its crossing a rounding later (a return to
    # x0 after a bounce, or the first arrival): the next step starts exactly on x0 and must
    # take g1 at once over a tooth (automaton.witnesses), not fly into it (found on draws
    # 69 and 191 of seed 0: 0.13 and 1.25 mm inside)
    bad, cuts = cut_on_events(draws(660, 500) + draws(0, 500)[69:192:122], (1, 8))
    assert not bad, f'{len(bad)} of {cuts}: ' + '\n'.join(bad[:5])
    assert cuts > 900


@pytest.mark.parametrize('seed', range(200, 202))
def test_simulate_dt_out_is_node_stepping(seed):
    # `dogclutch simulate --dt-out 1e-3` steps as sim_node's 1 kHz ticks do
    for d in draws(seed, 100):
        p = d.p.replace(F_act=d.u.F, T_s=d.u.T_s, T_g=d.u.T_g, t_end=d.ticks * TICK)
        _, ticked = run_ticked(d)
        _, trans, _ = report.simulate(p, dt_out=TICK)
        n = len(trans)
        assert _same(trans, ticked[:n]), d


def test_undamped_round_trips_between_the_stops_are_stepped_alike_and_never_pull():
    # the knife-edge an independent reference found (d = 0): a sleeve leaving the back stop
    # at rest, undamped, comes back to it at rest after the front stop; it was held there
    # by a pull (the other stop's kept surface), one shot and ticks disagreeing
    rng = np.random.default_rng(77)
    bad, back = [], 0
    for d in draws(78, 300):
        p = d.p.replace(d=0.0, d_t=0.0 if rng.random() < 0.5 else d.p.d_t, v_s0=0.0,
                        mu=0.0 if rng.random() < 0.5 else d.p.mu)
        F = float(rng.uniform(20.0, 300.0))
        q = d._replace(p=p, u=ha.inputs(p, F, d.u.T_s, d.u.T_g), ticks=150)
        problems, _ = run_ticked(q)
        sim, front = Simulator(p), False
        for _ in range(q.ticks):                    # a round trip: the front stop, then back
            for tr in sim.advance(TICK, F, T_s=q.u.T_s, T_g=q.u.T_g) + [sim]:
                front = front or tr.state.x >= p.x_f
            if front and sim.state.x < p.x0:
                back += 1
                break
        diff = three_ways(q, rng)
        if problems or diff:
            bad.append(f'{(problems or [diff])[0]}  ({p})')
    assert not bad, f'{len(bad)} of 300: ' + '\n'.join(bad[:3])
    assert back > 30                                # the back stop is pressed again
