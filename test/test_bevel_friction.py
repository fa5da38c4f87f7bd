"""Coulomb friction on the bevel (issue 14): sliding, the slip reversing, sticking."""
import math

from conftest import case_params
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import bevel, Simulator
from dogclutch_ros.core.channel import combine
from dogclutch_ros.core.params import DEG
from engagements import TICK
import numpy as np
import pytest
from test_chamfer import bevel_start, chamfer_draws
from test_invariants import _same, _work

GL_T, GL_W = np.polynomial.legendre.leggauss(8)


@pytest.fixture
def jumps(monkeypatch):
    """Record every jump and every step's settle, ``(before, tag, after, guard)``."""
    seen = []
    jump, settle = ha.jump, ha.settle

    def recording(s, w, p, u, xp=ha.SCALAR):
        new, guard = jump(s, w, p, u, xp)
        seen.append((s, int(w.tag), new, guard))
        return new, guard

    def settling(s, p, u):
        new = settle(s, p, u)
        seen.append((s, None, new, 0))
        return new
    monkeypatch.setattr(ha, 'jump', recording)
    monkeypatch.setattr(ha, 'settle', settling)
    return seen


def hit(mu, dw0, alpha=45.0):
    """Run a bevel_start hit with mu_flank = mu and mismatch dw0 [rad/s]: (p, before, after)."""
    p = bevel_start(alpha, mu_flank=mu)
    # at dw0 the sleeve meets the line 1.2 ms in: mid-bevel there
    p = p.replace(dw0=dw0, xi0=p.Phi_b + 0.5 * bevel.width(p) - dw0 * 1.2e-3)
    sim = Simulator(p)
    s0 = sim.state
    tr = sim.run(0.002, until_done=False)
    assert [t.guard for t in tr][:2] == [bevel.G12, bevel.G13]     # met, and left
    return p, s0, tr[1].state


@pytest.mark.parametrize('mu', [0.05, 0.3, 0.6])
@pytest.mark.parametrize('dw0,sense', [(-10.0, 1), (30.0, -1)])
def test_a_sliding_hit_turns_the_sleeve_by_the_friction_angle(jumps, mu, dw0, sense):
    # the impulse is along n + mu sx t: J_red dw / r against m dv as tan(alpha - sx atan mu)
    # on bevel +1, for a hit that slips one way throughout (sx = +1: the sleeve slides
    # towards the gap, -1: the gear carries it towards the face)
    p, s0, out = hit(mu, dw0)
    assert not [t for _, t, _, _ in jumps if t == bevel.BEV_STICK]      # no reversal
    assert {a.sx for _, t, a, _ in jumps if a.loc == bevel.L5} == {sense}
    ratio = (p.J_red * (out.dw - s0.dw) / p.r) / (p.m * (out.v - s0.v))
    assert ratio == pytest.approx(math.tan(45.0 * DEG - sense * math.atan(mu)), rel=1e-9)


def test_a_hit_whose_slip_reverses_slides_back():
    # at dw0 = 0 the push-back reverses the slip: it slides back (sx -1) and the turn is
    # between the two friction angles', no longer either
    p, s0, out = hit(0.1, 0.0)
    ratio = (p.J_red * (out.dw - s0.dw) / p.r) / (p.m * (out.v - s0.v))
    lo, hi = math.tan(45.0 * DEG - math.atan(0.1)), math.tan(45.0 * DEG + math.atan(0.1))
    assert lo * (1.0 + 1e-6) < ratio < hi


@pytest.mark.parametrize('mu,held', [(0.3, True), (0.2, False)])
def test_a_bevel_flatter_than_the_friction_angle_holds_the_pushed_sleeve(jumps, mu, held):
    # a 15 deg bevel (tan = 0.268) under the 150 N push, no mismatch: with mu_flank above
    # tan(alpha) the friction holds the sleeve on the bevel (self-locking), below it the
    # bevel guides it into the gap
    p = case_params('case2', chamfer_deg=15.0, chamfer_depth=0.001, dw0_rpm=0.0, v_s0=0.0,
                    F_act=150.0, mu_flank=mu)
    p = p.replace(xi0=p.Phi_b + 0.5 * bevel.width(p))
    sim = Simulator(p)
    sim.run(0.2)
    assert (sim.outcome() == 'engaged') != held
    if not held:
        return
    s = sim.state
    assert s.loc == bevel.L5 and s.ax_on and s.sx == 0 and abs(s.v) < 1e-9
    # at rest the bevel takes the push: F_c = F_act, no torque; T / N = tan(alpha) <= mu
    F_c, T_c, _ = sim.outputs(p.F_act)
    assert F_c == pytest.approx(p.F_act, rel=1e-6) and abs(T_c) < 1e-6 * p.F_act * p.r
    # stuck, the sleeve moves along the bevel's normal only: t . q stays where it stuck
    stuck = [a for _, t, a, _ in jumps if t == bevel.BEV_STICK and a.sx == 0]
    assert stuck

    def along_t(st):
        return math.sin(p.chamfer) * st.x - math.cos(p.chamfer) * p.r * st.xi
    assert along_t(s) == pytest.approx(along_t(stuck[-1]), abs=1e-12)


@pytest.mark.parametrize('share,held', [(0.8, True), (1.03, False), (3.0, False)])
@pytest.mark.parametrize('edge', ['low', 'high'])
def test_a_stuck_bevel_holds_a_tangential_load_within_the_friction_cone(share, held, edge):
    # stuck at rest under F_act (test above), the bevel holds a static tangential load f_y =
    # J_red a_rel / r between F tan(alpha - atan mu) and F tan(alpha + atan mu); a new
    # step's torque beyond either slips it its own way, one well within (the step's own
    # transient of N must not reach the cone either) holds.  Far beyond (3x) it slips at
    # once: a new step's inputs re-decide the stick (bevel.settle)
    p = case_params('case2', chamfer_deg=15.0, chamfer_depth=0.001, dw0_rpm=0.0, v_s0=0.0,
                    F_act=150.0, mu_flank=0.3)
    p = p.replace(xi0=p.Phi_b + 0.5 * bevel.width(p))
    sim = Simulator(p)
    sim.run(0.2)
    s0 = sim.state
    assert s0.loc == bevel.L5 and s0.sx == 0
    way = 1 if edge == 'low' else -1                      # the slip's direction, t . q'
    cone = math.tan(p.chamfer - way * math.atan(p.mu_flank))
    f_y = share * p.F_act * cone                          # N along r xi
    T_g = f_y * p.r * p.J_g / p.J_red                     # a_rel = T_g / J_g (gear free)
    sim.advance(1e-6, p.F_act, T_g=T_g)
    if share > 2.0:
        assert sim.state.sx == way
    sim.advance(0.01, p.F_act, T_g=T_g)

    def along_t(st):
        return math.sin(p.chamfer) * st.x - math.cos(p.chamfer) * p.r * st.xi
    moved = along_t(sim.state) - along_t(s0)
    if held:
        assert sim.state.sx == 0 and abs(moved) < 1e-12
    else:
        assert moved * way > 1e-9


def test_a_stuck_bevel_slips_where_the_reaction_reaches_mu_n(jumps):
    # the two stick witnesses: it breaks loose exactly where |T| = mu_flank N
    found = 0
    for d in chamfer_draws(700, 400):
        if d.p.mu_flank == 0.0:
            continue
        jumps.clear()
        sim = Simulator(d.p)
        for _ in range(d.ticks):
            sim.advance(TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        for s, tag, _, _ in jumps:
            if tag in (bevel.BEV_SLIP_UP, bevel.BEV_SLIP_DOWN):
                N = bevel.normal_force(s, d.p)
                _, T, _ = _reaction(s, d.p, d.u)
                assert abs(T) == pytest.approx(d.p.mu_flank * N, rel=1e-6, abs=1e-9)
                assert (T > 0.0) == (tag == bevel.BEV_SLIP_UP)
                found += 1
    assert found >= 3


def _reaction(s, p, u):
    """
    Stuck bevel: ``(N, T, a_t)``, its normal force, tangential reaction [N] and check.

    From ``M q'' = f - N n - T t`` with ``t . q'' = 0`` (t = (side sin, -cos) alpha in
    ``(x_s, r xi)``, M = diag(m, J_red / r^2)): written here from the geometry, not the code.
    """
    c, sn = math.cos(p.chamfer), s.side * math.sin(p.chamfer)
    iy = p.r * p.r / p.J_red
    N = bevel.normal_force(s, p)
    tf = sn * u.F / p.m - c * p.r * u.a_rel                 # t . M^-1 f
    tn = sn * c / p.m - c * sn * iy                          # t . M^-1 n
    tt = sn * sn / p.m + c * c * iy
    return N, (tf - N * tn) / tt, tf


def _power(s, p, ax, rel, t):
    """Friction power [W] at time t of the segment from s: bevel mu N |t.q'|, flank mu N |x'|."""
    mu = p.mu_flank
    if s.loc == bevel.L5 and s.ax_on:
        c, sn = math.cos(p.chamfer), s.side * math.sin(p.chamfer)
        nq, nqd = combine(c, ax, sn * p.r, rel).at(t)
        lv = c * (p.x0 + p.chamfer_depth) + sn * p.r * s.xi_c0
        N = p.k * (nq - lv) + p.d * nqd
        slip = combine(sn, ax, -c * p.r, rel).at(t)[1]
        return mu * N * abs(slip)
    if ha.flank_friction(s, p):
        xi, dw = rel.at(t)
        N = s.side * ha.side_torque(xi, dw, s.xi_c0, p) / p.r
        return mu * N * abs(ax.at(t)[1])
    return 0.0


def _dissipated(sim, s, T):
    """Friction energy [J] over [0, T] from s: Gauss-Legendre on pieces of 1/2 rad."""
    p = sim.p
    if T <= 0.0 or p.mu_flank == 0.0:
        return 0.0
    ax, rel, _ = sim._channels(s, sim.u)
    w = max(o[0] for o in sim._osc_b.values()) if s.loc == bevel.L5 else \
        max(o[0] for o in ha.oscillators(p))
    n = max(1, math.ceil(T * w / 0.5))
    h, D = T / n, 0.0
    for i in range(n):
        for x, wt in zip(GL_T, GL_W):
            D += 0.5 * h * wt * _power(s, p, ax, rel, (i + 0.5 + 0.5 * x) * h)
    return D


@pytest.mark.parametrize('seed', range(510, 513))
def test_undamped_bevel_friction_closes_the_energy_balance(jumps, seed):
    # no damping, no face friction: between any two jumps the stored energy changes by the
    # inputs' work less the friction's on the bevel (mu N |t . q'|) and on the flank (mu N
    # |x_s'|), integrated along the closed form; a jump never gives energy
    bad, met, n_fr = [], 0, 0
    for d in chamfer_draws(seed, 300):
        if d.p.mu_flank == 0.0:
            continue
        n_fr += 1
        p = d.p.replace(d=0.0, d_t=0.0, mu=0.0)
        u = ha.inputs(p, d.u.F, d.u.T_s, d.u.T_g)
        sim = Simulator(p)
        scale = ha.energy(sim.state, p)
        for _ in range(d.ticks):
            jumps.clear()
            sim.advance(TICK, u.F, T_s=u.T_s, T_g=u.T_g)
            ends = [(b, a, g) for b, _, a, g in jumps] + [(sim.state, None, 0)]
            start = jumps[0][2]                                 # as settle left it
            for before, after, guard in ends[1:]:
                if start.loc == ha.L4 or (start.ax_on and start.loc in (ha.L1, ha.L3)):
                    break                         # an end stop or engaged: test_chamfer's
                met += start.loc == bevel.L5 and p.mu_flank > 0.0
                W = _work(start, before, p, u)
                D = _dissipated(sim, start, before.t - start.t)
                err = ha.energy(before, p) - ha.energy(start, p) - W + D
                scale = max(scale, abs(W), ha.energy(before, p))
                if abs(err) > 1e-9 * scale + 1e-12:
                    bad.append(f'{d.kind} t={before.t:.9f} l{start.loc}: {err:.3g} J')
                if after is not None:
                    gain = ha.energy(after, p) - ha.energy(before, p)
                    if gain > 1e-9 * scale + 1e-12:
                        bad.append(f'{d.kind} t={after.t:.9f} jump {guard}: {gain:.3g} J')
                    start = after
            else:
                continue
            break
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert n_fr > 150 and met > 60    # 100 at seed 511 (draws below the reach bound)


FRICTION = (bevel.BEV_STICK, bevel.BEV_SLIP_UP, bevel.BEV_SLIP_DOWN)


@pytest.mark.parametrize('seed', range(520, 523))
def test_bevel_sticking_and_slipping_do_not_depend_on_the_step(jumps, seed):
    # guard 0 jumps, so three_ways (test_chamfer) does not compare them: the slip
    # reversing, sticking and breaking loose at the same times, to 1e-9 s, in one shot, in
    # 1 ms ticks and in random steps (and no step's inputs re-deciding a stuck bevel)
    rng = np.random.default_rng(seed)
    bad, met = [], 0
    for d in chamfer_draws(seed, 500):
        if d.p.mu_flank == 0.0:
            continue
        t_end, runs = d.ticks * TICK, []
        for way in ('one', 'ticks', 'random'):
            jumps.clear()
            sim = Simulator(d.p)
            for _ in range(d.ticks if way == 'ticks' else 10 ** 9):
                if way != 'ticks' and sim.state.t >= t_end:
                    break
                dt = TICK if way == 'ticks' else (
                    t_end if way == 'one' else float(rng.choice([1e-6, 3.7e-5, 1e-4, 2e-3])))
                sim.advance(dt if way == 'ticks' else min(dt, t_end - sim.state.t), d.u.F,
                            T_s=d.u.T_s, T_g=d.u.T_g)
            runs.append(sorted([(str(tag), b.t) for b, tag, a, _ in jumps if tag in FRICTION]
                               + [('settle', b.t) for b, tag, a, _ in jumps
                                  if tag is None and a.sx != b.sx], key=lambda r: r[1]))
        met += bool(runs[0])
        n = min(len(runs[0]), 40)
        for other in runs[1:]:
            if [r[0] for r in other[:n]] != [r[0] for r in runs[0][:n]] or any(
                    abs(a[1] - b[1]) > 1e-9 for a, b in zip(other[:n], runs[0][:n])):
                bad.append(f'{d.kind}: {runs[0][:6]} vs {other[:6]}')
                break
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert met > 20


def test_bevel_friction_events_exactly_on_a_step_end_are_taken_once(jumps):
    # a knife-edge: a step that ends exactly where the slip reverses, sticks or slips (the
    # one-shot run's time) gives the same friction events, each once, and transitions
    bad, met = [], 0
    for d in chamfer_draws(530, 500):
        if d.p.mu_flank == 0.0:
            continue
        t_end = d.ticks * TICK
        jumps.clear()
        one = Simulator(d.p).advance(t_end, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        events = [(tag, b.t) for b, tag, _, _ in jumps if tag in FRICTION]
        if not events:
            continue
        met += 1
        t_cut = events[0][1]
        jumps.clear()
        sim = Simulator(d.p)
        cut = sim.advance(t_cut, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        cut += sim.advance(t_end - sim.state.t, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        again = [(tag, b.t) for b, tag, _, _ in jumps if tag in FRICTION]
        n = min(len(events), 40)
        if [e[0] for e in again[:n]] != [e[0] for e in events[:n]] or any(
                abs(a[1] - b[1]) > 1e-9 for a, b in zip(again[:n], events[:n])) or \
                not _same(one[:40], cut[:40]):
            bad.append(f'{d.kind} cut at {t_cut!r}: {events[:4]} vs {again[:4]}')
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert met > 20
