"""One event finder: the batch runs the rules the Simulator runs, from the same source."""
import inspect
import math
import random
import re
from types import SimpleNamespace

from dogclutch_ros.core import batch_events, channel
from dogclutch_ros.core.automaton import (Axial, G8, Relative, SLOT_CHANNEL, Witness, X0_UP,
                                          XF_PRESS)
from dogclutch_ros.core.channel import EV_ARRAY
import numpy as np

RULES = ('witness_parts', 'on_boundary', 'moving_in', 'now_at', 'dipping', 'returns_at',
         'monotone_event', 'horizon', 'upcross', 'turn_after', 'reached', 'root_bracket',
         'refine', 'nudge', 'risen', 'start_band', 'probe_cap')


def test_the_batch_defines_no_rule_or_tolerance_of_its_own():
    # a copied root formula, refinement or start rule would be a function here, a copied
    # tolerance a number like 1e-12
    for name in RULES:
        assert getattr(batch_events, name) is getattr(channel, name), name
    own = {n for n, f in inspect.getmembers(batch_events, inspect.isfunction)
           if f.__module__ == batch_events.__name__}
    assert own == {'next_events'}
    assert not re.findall(r'\d\.?\d*e-\d+', inspect.getsource(batch_events))


def _parabolas(rng, n):
    """Quadratics with the knife-edges: lines, flat lines, double roots, roots on t0 and T."""
    G0, G1, G2 = (rng.normal(size=n) * 10.0 ** rng.integers(-3, 3, n) for _ in range(3))
    k = rng.integers(0, 6, n)
    G2 = np.where(k == 1, 0.0, G2)                           # lines
    G1 = np.where(k == 2, 0.0, G1)
    G0 = np.where(k == 3, G1 * G1 / (4.0 * np.where(G2 == 0.0, 1.0, G2)), G0)   # touching
    G0 = np.where(k == 4, 0.0, G0)                           # a root at t0 = 0
    G0 = np.where(k == 5, -(G1 + G2), G0)                    # a root near T = 1
    return G0, G1, G2


def test_the_float_build_of_each_rule_is_its_array_build():
    # channel.rule compiles each rule a second time for floats (where -> if, & -> and):
    # both builds must give the same numbers, bit for bit (+ - * / sqrt are exact in both)
    rng = np.random.default_rng(11)
    n = 4000
    G = _parabolas(rng, n)
    armed = rng.random(n) < 0.5
    t0 = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0.0, 0.5, n))
    with np.errstate(all='ignore'):
        up = channel.upcross(G, t0, 1.0, armed, EV_ARRAY)
        q = channel.quad_min_abs(G, 1.0, EV_ARRAY)
    for i in range(n):
        Gi = (float(G[0][i]), float(G[1][i]), float(G[2][i]))
        assert channel.upcross.scalar(Gi, float(t0[i]), 1.0, bool(armed[i]), None) == up[i], Gi
        assert channel.quad_min_abs.scalar(Gi, 1.0, None) == q[i], Gi
    assert np.isfinite(up).sum() > n // 10 and np.isinf(up).sum() > n // 10   # both seen


def test_refine_and_nudge_are_one_rule_on_floats_and_rows():
    rng = np.random.default_rng(12)
    c = rng.uniform(0.1, 0.9, 300)               # g(t) = (t - c) (1 + 3 t^2), a root at c
    T = np.full(c.size, 1.0)

    def g(t):
        return (t - c) * (1.0 + 3.0 * t * t)

    def gd(t):
        return g(t), 1.0 + 3.0 * t * t + 6.0 * t * (t - c)

    br = channel.refine(gd, channel.Bracket.start(0.0 * c, g(0.0 * c), T, g(T)), 200, EV_ARRAY)
    lo, hi = br.lo, br.hi
    past = channel.nudge(g, hi, T, EV_ARRAY)
    for i, ci in enumerate(c):
        def gi(t):
            return (t - ci) * (1.0 + 3.0 * t * t)

        steps = []

        def gdi(t):
            steps.append(t)
            return gi(t), 1.0 + 3.0 * t * t + 6.0 * t * (t - ci)
        one = channel.refine.scalar(gdi, channel.Bracket.start(0.0, gi(0.0), 1.0, gi(1.0)), 200,
                                    None)
        assert len(steps) <= 12      # Newton: from a bracket of 1 s to 1e-14 s (Illinois: 28)
        assert (one.lo, one.hi) == (lo[i], hi[i])      # a closed row samples only its hi
        assert hi[i] - ci < 1e-14 and gi(hi[i]) >= 0.0
        assert 0.0 < hi[i] - lo[i] <= channel.T_TOL and gi(lo[i]) < 0.0    # the bracket kept
        assert channel.nudge.scalar(gi, hi[i], 1.0, None) == past[i]
        assert gi(past[i]) > 0.0 or past[i] == 1.0


def test_refine_keeps_the_bracket_and_closes_it_on_hard_witnesses_floats_and_rows():
    """
    Refinement keeps a bracket and closes it to T_TOL where Newton alone would not.

    On a triple root (g' = 0 there), a witness that wiggles across zero many times inside
    its bracket (slopes of both signs), one whose slope is far off at the ends, and one only
    1e-300 in size, within the step budget, on rows as on floats, bit for bit.
    """
    rng = np.random.default_rng(13)
    n = 200
    c = rng.uniform(0.2, 0.8, n)
    w = rng.uniform(20.0, 200.0, n)
    kinds = (
        (lambda t, c, w: (t - c) ** 3, lambda t, c, w: 3.0 * (t - c) ** 2),
        (lambda t, c, w: np.sin(w * (t - c)) + 0.5 * (t - c),
         lambda t, c, w: w * np.cos(w * (t - c)) + 0.5),
        (lambda t, c, w: np.tanh(w * (t - c)), lambda t, c, w: w / np.cosh(w * (t - c)) ** 2),
        (lambda t, c, w: 1e-300 * (t - c), lambda t, c, w: 1e-300 + 0.0 * t),
    )
    for f, fd in kinds:
        steps = [0]

        def gd(t):
            steps[0] += 1
            return f(t, c, w), fd(t, c, w)
        lo0, hi0 = np.zeros(n), np.ones(n)
        br = channel.refine(gd, channel.Bracket.start(lo0, f(lo0, c, w), hi0, f(hi0, c, w)),
                            channel._REFINE_MOST, EV_ARRAY)
        assert steps[0] < channel._REFINE_MOST
        assert np.all(f(br.lo, c, w) < 0.0) and np.all(f(br.hi, c, w) >= 0.0)
        assert np.all((br.lo < br.hi) & (br.hi - br.lo <= channel.T_TOL))
        for i in range(n):
            def gdi(t):
                return float(f(t, c[i], w[i])), float(fd(t, c[i], w[i]))
            one = channel.refine.scalar(
                gdi, channel.Bracket.start(0.0, gdi(0.0)[0], 1.0, gdi(1.0)[0]),
                channel._REFINE_MOST, None)
            assert (one.lo, one.hi) == (br.lo[i], br.hi[i])


def test_a_line_whose_slope_has_decayed_to_nothing_has_no_root_and_no_warning():
    """A slope of 1e-320 puts the root at 1e320 s: past the step, found without overflow."""
    G = (np.array([-1.0, -1.0]), np.array([1e-320, 2.0]), np.array([0.0, 0.0]))
    with np.errstate(over='raise', divide='raise', invalid='raise'):
        up = channel.upcross(G, np.zeros(2), 1.0, np.ones(2, bool), EV_ARRAY)
        one = channel.upcross.scalar((np.float64(-1.0), np.float64(1e-320), np.float64(0.0)),
                                     0.0, 1.0, True, None)
    assert up[0] == np.inf and up[1] == 0.5 and one == np.inf


def test_returns_at_takes_only_dips_within_the_rounding_on_floats_and_rows():
    # g = up t + curv t^2 / 2 + j t^3 / 6 at zero, moving out: its parts' size is 1, so a dip
    # (at t_b = 1) within 1e-12 of it returns at 2 t_b; a deeper dip, one that a cubic turns
    # over before it is back, one that rises above zero first, or one longer than the
    # transient's grid step (here 2.5 s) is the search's (inf)
    up = np.array([-2e-13, -2e-11, -2e-13, -2e-13, -2e-13])
    j = np.array([0.0, 0.0, -1e-12, 1e-11, 0.0])
    curv = np.array([2e-13, 2e-11, 2e-13, 2e-13, 1.5e-13])
    fast = SimpleNamespace(h=2.5)

    def g(t):
        return t * (up + t * (0.5 * curv + t * j / 6.0))

    G, gf = (np.zeros(5), np.zeros(5), np.zeros(5)), np.ones(5)
    rows = channel.returns_at(g, up, curv, G, gf, fast, EV_ARRAY)
    assert list(rows) == [2.0, np.inf, np.inf, np.inf, np.inf]
    for i in range(5):
        def gi(t):
            return t * (up[i] + t * (0.5 * curv[i] + t * j[i] / 6.0))
        assert channel.returns_at.scalar(gi, up[i], curv[i], (0.0, 0.0, 0.0), 1.0, fast,
                                         None) == rows[i]


def test_refine_closes_a_slow_crossing_along_which_the_witness_rounds_to_zero():
    """
    A sleeve creeping through a witness's level: g is exactly 0 along a stretch of samples.

    Found by review: Newton's step from a sample exactly 0 is 0, so each step only pushed
    T_TOL/64 along the stretch and the bracket stayed open (200 samples, up to 1e-3 s wide;
    5 of 2,714 brackets of flat draws, 6 of 1,131 chamfered).  The bracket closes to T_TOL
    where g becomes >= 0, from any bracket around it, on floats as on rows.
    """
    rng = np.random.default_rng(31)
    n = 300
    c = rng.uniform(1e-3, 2e-2, n)                     # m, the level
    v = 10.0 ** rng.uniform(-9.0, -5.0, n)             # m/s, creeping
    gap = 10.0 ** rng.uniform(-12.0, -8.0, n)          # m below the level at t = 0
    his = []
    for span in (1.0, 1.7):
        hi0 = span * 2.0 * gap / v
        ch = channel.Channel(c - gap, v, 0.0 * v)
        gd = ch._gd(1.0, 0.0, c)
        steps = [0]

        def counted(t):
            steps[0] += 1
            return gd(t)
        lo0 = np.zeros(n)
        br = channel.refine(counted, channel.Bracket.start(lo0, gd(lo0)[0], hi0, gd(hi0)[0]),
                            channel._REFINE_MOST, EV_ARRAY)
        assert steps[0] < 100, steps[0]
        assert np.all(gd(br.lo)[0] < 0.0) and np.all(gd(br.hi)[0] >= 0.0)
        assert np.all(br.hi - br.lo <= channel.T_TOL), np.max(br.hi - br.lo)
        for i in range(0, n, 10):
            one = channel.Channel(float(c[i] - gap[i]), float(v[i]), 0.0)
            gdi = one._gd(1.0, 0.0, float(c[i]))
            got = channel.refine.scalar(
                gdi, channel.Bracket.start(0.0, gdi(0.0)[0], float(hi0[i]), gdi(hi0[i])[0]),
                channel._REFINE_MOST, None)
            assert (got.lo, got.hi) == (br.lo[i], br.hi[i])
        his.append(br.hi)
    assert np.all(abs(his[0] - his[1]) <= channel.T_TOL)    # where it lands: not the bracket


def _sliding_on_a_stop(p0, p1):
    """Return a monotone channel (on a slow flank transient) rising from x_f + p0 [m]."""
    fast = channel.Fast(0.0, 0.0, 700.0, 0.2)
    return channel.Channel(0.015 + p0, p1, 0.5, 1e-3, fast)


def test_a_witness_a_rounding_below_its_boundary_is_not_dropped_on_the_monotone_path():
    # the sleeve set at rest on the stop's surface (l7 letting go up into the stop), its
    # channel a rounding below the surface or its velocity a rounding below 0: the stop's
    # press witness x - x_f rises through zero and must be found (it was dropped for the
    # segment: the sleeve went into the stop unpressed)
    press = SimpleNamespace(a=1.0, b=0.0, c=0.015)
    for p0, p1 in ((-2e-18, 0.0), (0.0, -1e-16), (-2e-18, -1e-16)):
        hit = _sliding_on_a_stop(p0, p1).first_event([press], 1e-3, monotone=True)
        assert hit.t is not None and hit.t < 1e-6, (p0, p1, hit)


def test_the_batch_finds_the_monotone_path_s_boundary_events_the_scalar_finds():
    # the channels above, stepped as a batch: the stop's press witness on the axial channel
    # riding on the flank's transient (flank friction, the batch's monotone path) must have
    # the Simulator's event, bit for bit, at and a rounding either side of its boundary
    # (the batch took a start a rounding below it as on it and dropped a dip's return)
    p0s, p1s = zip(*((p0, p1) for p0 in (-1e-7, -2e-18, 0.0, 2e-18)
                     for p1 in (0.0, -1e-16, 1e-16, 1e-3)))
    p0, p1 = np.array(p0s), np.array(p1s)
    n, T = p0.size, 1e-3
    ax = Axial(0.015 + p0, p1, 0.5, 0.0, 0.0, 0.0, 1e-3)
    rel = Relative(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)    # its transient: the flank's, at rest
    none = Witness(0.0, 0.0, 0.0, 0)
    ws = [none] * len(SLOT_CHANNEL)
    ws[SLOT_CHANNEL.index(0, 3)] = Witness(1.0, 0.0, 0.015, XF_PRESS)   # the stop's press
    t_ev, hit = batch_events.next_events(ax, rel, ws, np.full(n, T),
                                         ((1e4, 0.5), (700.0, 0.2)))
    press = SimpleNamespace(a=1.0, b=0.0, c=0.015)
    found = 0
    for i in range(n):
        one = _sliding_on_a_stop(p0s[i], p1s[i]).first_event([press], T, monotone=True)
        want = (np.inf, 0) if one.t is None else (one.t, XF_PRESS)
        assert (t_ev[i], hit.tag[i]) == want, (p0s[i], p1s[i], t_ev[i], one)
        found += one.t is not None and one.t < 1e-6
    assert found >= 10         # the boundary's cases are events, not dropped by both


def test_a_witness_tangent_to_its_boundary_to_third_order_is_decided_in_few_samples():
    # a sleeve riding a flank's undamped transient at a stop (back_taper.yaml, d_t = 0): the
    # press witness x - x_f is p2 t^2 + kappa (e - e'(0) t), parts cancelling to ~ -t^3 at
    # 0, below zero after it.  Their bounds resolve it only on pieces as small as g is:
    # before the slopes' bounds (channel._piece) 10^7 samples, a ZenoError of the work budget
    press = SimpleNamespace(a=1.0, b=0.0, c=0.015)
    rng = random.Random(5)
    for _ in range(2000):
        w, zeta = 10 ** rng.uniform(2, 6), rng.choice((0.0, 10 ** rng.uniform(-4, -1)))
        kappa, ed0 = 10 ** rng.uniform(-2, 1), 10 ** rng.uniform(-4, 0)
        p2 = rng.choice((0.0, -10 ** rng.uniform(-9, 1)))
        fast = channel.Fast(0.0, ed0, w, zeta)        # its slope at 0 cancelled exactly
        ch = channel.Channel(0.015, -kappa * fast.at(0.0)[1], p2, kappa, fast,
                             channel.Budget(100000))
        hit = ch.first_event([press], 10 ** rng.uniform(-4, -2))
        assert hit.t is None, (w, zeta, kappa, ed0, p2, hit)


def test_a_third_order_tangency_inside_a_slow_transient_is_decided_in_few_samples():
    # found by review: g = kappa (e - its Taylor parabola at tc), tangent to zero to third
    # order at tc inside a transient's piece (w 1e2 to 1e4 rad/s), a rounding either side:
    # its slopes cancel too, and the slopes' bounds resolved it only on pieces shrinking
    # as (t - tc)^2 (a ZenoError at 2e6 samples); the second derivatives decide those
    rng = random.Random(46)
    for _ in range(500):
        w, zeta = 10 ** rng.uniform(2, 4), rng.choice((0.0, 10 ** rng.uniform(-4, -1)))
        fast = channel.Fast(1.0, rng.uniform(-1.0, 1.0) * w, w, zeta)
        kappa, T = 10 ** rng.uniform(-6, -2), 10 ** rng.uniform(-4, -2)
        tc = rng.uniform(0.02, 0.98) * T
        e, ed = fast.at(tc)
        edd = fast.accel(e, ed)
        p2 = -0.5 * kappa * edd
        p1 = -2.0 * p2 * tc - kappa * ed
        p0 = -(p1 * tc + p2 * tc * tc + kappa * e) + rng.choice((0.0, 1e-12, -1e-12)) * kappa
        ch = channel.Channel(p0, p1, p2, kappa, fast, channel.Budget(20000))
        hit = ch.first_event([SimpleNamespace(a=1.0, b=0.0, c=0.0)], T)
        # a hit at the span's end below zero is none (channel.unrisen)
        assert hit.t is None or ch.at(hit.t)[0] >= 0.0 or channel.unrisen(hit.t, T, hit.g), \
            (w, zeta, kappa, T, tc, hit)


def test_a_start_whose_rate_in_is_a_rounding_does_not_hide_a_later_event():
    # found by review: q = -kappa + p1 t + p2 t^2 + kappa e, at zero at t = 0 and moving in
    # at a rounding (p1 ~ 1e-15), the spring's transient taking it out at once.  It was an
    # event now, and its nudge ran to where q was above zero again (5.6e-4 s): past its own
    # crossing and past another witness's, which was lost.  The first event must be the
    # earliest crossing of either, as a dense sampling of the closed form shows it.  All
    # dampings: an overdamped or near-critical transient rounds a few ulps above its start
    # first (review: taken now again, in 155 to 213 of 300)
    rng = random.Random(47)
    here = SimpleNamespace(a=1.0, b=0.0, c=0.0)
    for _ in range(1500):
        w = 10 ** rng.uniform(3, 5)
        zeta = rng.choice((0.0, 10 ** rng.uniform(-4, -2), 10 ** rng.uniform(-1, -0.01), 1.0,
                           1.0 + rng.choice((-1, 1)) * 10 ** rng.uniform(-7, -3),
                           1.0 + 10 ** rng.uniform(-3, 0.3)))
        kappa = 10 ** rng.uniform(-5, -2)
        p1 = rng.choice((1e-15, 1e-18, 3e-16)) * kappa * w
        p2 = rng.uniform(0.0, 0.2) * kappa * w * w
        fast = channel.Fast(1.0, 0.0, w, zeta)
        ch = channel.Channel(-kappa, p1, p2, kappa, fast, channel.Budget(100000))
        away = SimpleNamespace(a=-1.0, b=0.0, c=rng.uniform(0.2, 1.8) * kappa)
        T = 20 * 2 * np.pi / w
        ts = np.linspace(0.0, T, 40001)
        e = channel.Fast(1.0, 0.0, w, zeta, channel.ARRAY).at(ts)[0]
        q = -kappa + p1 * ts + p2 * ts * ts + kappa * e
        firsts = []
        for g in (q, -q - away.c):
            low = np.nonzero(g < -1e-9 * kappa)[0]
            up = low[0] + np.nonzero(g[low[0]:] >= 0.0)[0] if low.size else []
            firsts.append(ts[up[0]] if len(up) else np.inf)
        t_ref = min(firsts)
        hit = ch.first_event([here, away], T)
        case = (w, zeta, kappa, p1, p2)
        assert hit.t is not None and 0.0 < hit.t <= t_ref + ts[1], (case, hit, firsts)
        # the batch, its own scan on the same rules: the same event
        ws = [Witness(0.0, 0.0, 0.0, 0)] * len(SLOT_CHANNEL)
        ws[1], ws[2] = Witness(1.0, 0.0, 0.0, X0_UP), Witness(-1.0, 0.0, away.c, G8)
        t_ev, got = batch_events.next_events(
            Axial(-kappa, p1, p2, kappa, 1.0, 0.0, 0.0), Relative(*[0.0] * 7), ws,
            np.full(1, T), ((w, zeta), (1.0, 0.0)))
        assert got.tag[0] == (X0_UP if hit.w is here else G8), (case, hit, got)
        assert abs(t_ev[0] - hit.t) <= 1e-12, (case, hit, t_ev)


def test_the_batch_finds_a_crossing_that_lies_between_its_samples():
    # found by review: a spring's swing kappa (1 - cos w t) against a parabola p2 t^2 comes
    # above zero for less than the grid's step (1/12 of a period); sampled on the grid the
    # batch saw it below zero at both ends and missed it (8 of 1000 draws above).  Its pair
    # goes to the Simulator's search, which bounds the parts between the samples
    rng = random.Random(48)
    for _ in range(500):
        w, zeta = 10 ** rng.uniform(3, 5), rng.choice((0.0, 10 ** rng.uniform(-4, -2)))
        kappa = 10 ** rng.uniform(-5, -2)
        p2 = rng.uniform(0.0, 0.3) * kappa * w * w
        T = 2.0 * np.pi / w
        ts = np.linspace(0.0, T, 40001)
        wd = w * np.sqrt(1.0 - zeta * zeta)
        e = np.exp(-zeta * w * ts) * (np.cos(wd * ts) + zeta * w / wd * np.sin(wd * ts))
        swing = kappa * (1.0 - e) - p2 * ts * ts
        c = swing.max() * (1.0 - 10 ** rng.uniform(-4, -1))   # above zero briefly
        t_ref = ts[np.nonzero(swing - c >= 0.0)[0][0]]
        ch = channel.Channel(kappa, 0.0, p2, kappa, channel.Fast(1.0, 0.0, w, zeta))
        hit = ch.first_event([SimpleNamespace(a=-1.0, b=0.0, c=c - 2.0 * kappa)], T)
        assert hit.t is not None and abs(hit.t - t_ref) <= ts[1], (w, zeta, kappa, p2, c, hit)
        ws = [Witness(0.0, 0.0, 0.0, 0)] * len(SLOT_CHANNEL)
        ws[2] = Witness(-1.0, 0.0, c - 2.0 * kappa, G8)
        t_ev, got = batch_events.next_events(
            Axial(kappa, 0.0, p2, kappa, 1.0, 0.0, 0.0), Relative(*[0.0] * 7), ws,
            np.full(1, T), ((w, zeta), (1.0, 0.0)))
        case = (w, zeta, kappa, p2, c)
        assert got.tag[0] == G8 and abs(t_ev[0] - hit.t) <= 1e-12, (case, hit, t_ev)


def test_a_witness_its_transient_s_tail_holds_below_zero_past_the_horizon_rises():
    # found by review: past the horizon (the transient below 1e-12 of its bound) only the
    # polynomial part was searched.  Where the tail still holds g below zero against it
    # (a near-critical flank's tail of 1e-13 m against 6e-15 m) the crossing comes as the
    # tail decays: missed (2 of 120 fuzzed tangencies).  Three shapes of the polynomial
    # part: a level above zero; a window above zero (a parabola turning down, which steps
    # from the horizon skipped over: 26 of 224); a line rising through zero, its root
    # shifted past its bracket (taken 3.7e-4 s late by the nudge)
    rng = random.Random(49)
    used = dict.fromkeys(('level', 'window', 'line'), 0)
    for _ in range(900):
        w = 10 ** rng.uniform(3, 6)
        zeta = rng.choice((1.0 - 10 ** rng.uniform(-6, -2), 1.0, 1.0 + 10 ** rng.uniform(-3, 0),
                           10 ** rng.uniform(-1, -0.01)))
        e0, ed0 = rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0) * w
        fast = channel.Fast(e0, ed0, w, zeta)
        t_cap = channel._DECADES_12 / fast.decay          # the horizon of a tiny polynomial
        e_cap = fast.at(t_cap)[0]
        if e_cap == 0.0:
            continue
        kappa = -math.copysign(10 ** rng.uniform(-6, -2), e_cap)    # the tail below zero
        tail = abs(kappa * e_cap)
        shape = rng.choice(tuple(used))
        if shape == 'level':
            p0, p1, p2, T = 0.5 * tail, 0.0, 0.0, 3.0 * t_cap
        elif shape == 'window':                          # level - G2 (t - tm)^2
            tm, r = t_cap * rng.uniform(1.0, 3.0), t_cap * 10 ** rng.uniform(-3, -0.5)
            level = tail * 10 ** rng.uniform(-2, 0)
            G2 = level / (r * r)
            p0, p1, p2, T = level - G2 * tm * tm, 2.0 * G2 * tm, -G2, 4.0 * t_cap + tm
        else:                                            # slope (t - t_r)
            t_r = t_cap * rng.uniform(1.0, 2.0)
            slope = tail / t_cap * 10 ** rng.uniform(-3, 0)
            p0, p1, p2, T = -slope * t_r, slope, 0.0, 4.0 * t_cap
        ts = np.linspace(0.0, T, 300001)
        e = channel.Fast(e0, ed0, w, zeta, channel.ARRAY).at(ts)[0]
        q = p0 + ts * (p1 + ts * p2) + kappa * e
        rises = np.nonzero((q[:-1] < 0.0) & (q[1:] >= 0.0))[0]
        if not rises.size or ts[rises[0]] < t_cap:
            continue                                     # its crossings are the scan's
        used[shape] += 1
        t_ref = ts[rises[0] + 1]
        ch = channel.Channel(p0, p1, p2, kappa, fast, channel.Budget(10 ** 6))
        hit = ch.first_event([SimpleNamespace(a=1.0, b=0.0, c=0.0)], T)
        case = (shape, w, zeta, kappa, e0, ed0, p0, p1, p2, T)
        assert hit.t is not None and abs(hit.t - t_ref) <= ts[1] - ts[0], (case, hit, t_ref)
        ws = [Witness(0.0, 0.0, 0.0, 0)] * len(SLOT_CHANNEL)
        ws[1] = Witness(1.0, 0.0, 0.0, X0_UP)
        with np.errstate(all='ignore'):
            t_ev, got = batch_events.next_events(
                Axial(p0, p1, p2, kappa, e0, ed0, 0.0), Relative(*[0.0] * 7), ws,
                np.full(1, T), ((w, zeta), (1.0, 0.0)))
        assert got.tag[0] == X0_UP and abs(t_ev[0] - hit.t) <= 1e-12, (case, hit, t_ev)
    assert min(used.values()) >= 60, used


def test_the_batch_does_not_let_a_crossing_of_the_rounding_bound_the_others():
    # found by review: q' - c1 = kappa w (cos w t - 1) touches zero exactly at every 2 pi k
    # / w; the batch's scan took the touch as a crossing and bounded the member's other
    # witnesses by it before the rounding's rule dropped it, so -q - c2's crossing after
    # it was lost (the batch gave none, the Simulator 9.95e-4 s)
    rng = random.Random(51)
    for _ in range(200):
        w, kappa = 10 ** rng.uniform(3, 5), 10 ** rng.uniform(-4, -2)
        p1 = -kappa * w * rng.uniform(0.5, 2.0)
        T = 2.0 * 2.0 * np.pi / w
        touch = SimpleNamespace(a=0.0, b=1.0, c=p1 + kappa * w)
        c2 = -p1 * rng.uniform(1.1, 1.9) * 2.0 * np.pi / w      # crossing after the touch
        away = SimpleNamespace(a=-1.0, b=0.0, c=c2)
        ch = channel.Channel(0.0, p1, 0.0, kappa, channel.Fast(0.0, w, w, 0.0))
        hit = ch.first_event([touch, away], T)
        assert hit.t is not None and hit.w is away, (w, kappa, p1, c2, hit)
        ws = [Witness(0.0, 0.0, 0.0, 0)] * len(SLOT_CHANNEL)
        ws[1], ws[2] = Witness(0.0, 1.0, touch.c, X0_UP), Witness(-1.0, 0.0, c2, G8)
        t_ev, got = batch_events.next_events(
            Axial(0.0, p1, 0.0, kappa, 0.0, w, 0.0), Relative(*[0.0] * 7), ws,
            np.full(1, T), ((w, 0.0), (1.0, 0.0)))
        assert got.tag[0] == G8 and abs(t_ev[0] - hit.t) <= 1e-12, (w, kappa, p1, c2, hit, t_ev)


def test_the_slopes_of_a_near_critical_transient_are_those_of_its_closed_form():
    # within 1e-7 of critical damping the transient is written in the critical form (A +
    # B t) e^{-wt}; its accel (the refinement's slope, the slopes' bounds of _piece) used
    # the oscillator's own zeta, off from that form's by up to 2e-7 w e'
    rng = random.Random(50)
    for _ in range(2000):
        w = 10 ** rng.uniform(1, 6)
        fast = channel.Fast(rng.uniform(-1, 1), rng.uniform(-1, 1) * w, w,
                            1.0 + rng.uniform(-1e-7, 1e-7))
        t = rng.uniform(0.0, 5.0) / w
        x = math.exp(-w * t)
        edd = (w * w * (fast.A + fast.B * t) - 2.0 * w * fast.B) * x     # the form's e''
        size = w * w * (abs(fast.A) + abs(fast.B) * (t + 2.0 / w)) * x
        e, ed = fast.at(t)
        assert abs(fast.accel(e, ed) - edd) <= 1e-12 * size, (w, t)
        sa, sb = fast.slope(0.0, 1.0)                 # (e')' = e'', the slopes' bounds'
        assert abs(sa * e + sb * ed - edd) <= 1e-12 * size, (w, t)


def test_a_witness_that_reaches_zero_exactly_at_the_step_s_end_has_crossed_there():
    # found by review: g exactly 0 at T (as the state computes it) after being below zero,
    # its parts rounding just below zero there: the Simulator took no event, the batch,
    # which samples g itself, took it at T (34 of 2,000 random draws).  Coming down to
    # zero at T from above it is no crossing (the rule's first version took 23 of those,
    # armed by its parts rounding below zero in the last piece)
    rng = random.Random(52)
    seen = came_down = 0
    for _ in range(900):
        w = 10 ** rng.uniform(2, 5)
        zeta = rng.choice((0.0, 10 ** rng.uniform(-3, -0.1), 1.0, 1.0 + 10 ** rng.uniform(-3, 0)))
        e0, ed0 = rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0) * w
        kappa = 10 ** rng.uniform(-6, -2)
        p0, p1, p2 = (rng.uniform(-1.0, 1.0) * 10 ** rng.uniform(-4, -2) for _ in range(3))
        ch = channel.Channel(p0, p1, p2, kappa, channel.Fast(e0, ed0, w, zeta))
        T = 10 ** rng.uniform(-4, -2)
        q, qd = ch.at(T)
        if qd == 0.0:
            continue
        c = q                                    # g = q - c is exactly 0 at T
        hit = ch.first_event([SimpleNamespace(a=1.0, b=0.0, c=c)], T)
        ws = [Witness(0.0, 0.0, 0.0, 0)] * len(SLOT_CHANNEL)
        ws[1] = Witness(1.0, 0.0, c, X0_UP)
        t_ev, got = batch_events.next_events(
            Axial(p0, p1, p2, kappa, e0, ed0, 0.0), Relative(*[0.0] * 7), ws,
            np.full(1, T), ((w, zeta), (1.0, 0.0)))
        case = (w, zeta, e0, ed0, kappa, p0, p1, p2, T)
        if qd < 0.0:
            ts = np.linspace(0.0, T, 2001)
            e = channel.Fast(e0, ed0, w, zeta, channel.ARRAY).at(ts)[0]
            if np.all((p0 + ts * (p1 + ts * p2) + kappa * e - c)[:-1] > 0.0):
                came_down += 1
                assert hit.t is None and got.tag[0] == 0, (case, hit, t_ev)
            continue
        assert hit.t is not None and hit.t <= T, (case, hit)
        assert got.tag[0] == X0_UP and abs(t_ev[0] - hit.t) <= 1e-12, (case, hit, t_ev)
        seen += hit.t == T
    assert seen >= 100 and came_down >= 50, (seen, came_down)
