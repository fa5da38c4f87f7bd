"""
A sleeve that turns round just at an end stop: a grazing contact below the rounding of x.

An undamped sleeve flying back onto the back stop against a forward push can reach it with
a speed that turns round within a rounding error of x_s,i.  The parabola's coefficients then
have roots where x, as the state is computed, never reaches the stop: that is no contact
(channel.reached).  Before, the root was nudged to the step's end and the stop's spring
engaged there with the sleeve clear of it: 0.0146 J from nowhere in the case found.
"""
import math
import random

from conftest import case_params
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import batch, Simulator
from dogclutch_ros.core.batch_events import next_events
from dogclutch_ros.core.channel import Channel, Fast
from dogclutch_ros.core.xp import ARRAY
import numpy as np
import pytest
from test_invariants import _work, violations

TICK = 1e-3
FOUND = {'k': 475385668.17121065, 'd': 0.0, 'm': 1.035167130949917, 'mu': 0.0, 'd_t': 0.0,
         'k_t': 1063575.601542768, 'x_s_i': 0.00872188479690515, 'xi0': 0.5418249432738426,
         'dw0': 22.055795525998636}


def ticked(p, s, F, ticks, T_s=0.0):
    """Step state s in 1 ms ticks under F [N] (T_s [N m]); return the problems at tick ends."""
    sim = Simulator(p, state=s)
    u = ha.inputs(p, F, T_s)
    E0, W, bad = ha.energy(s, p), 0.0, []
    for _ in range(ticks):
        prev = sim.state
        sim.advance(TICK, F, T_s=T_s)
        W += _work(prev, sim.state, p, u)
        s = sim.state
        if s.ax_on and p.x_s_i < s.x < p.x0 and s.loc == ha.L1:
            bad.append(f't={s.t:.6f}: the back stop pressed {s.x - p.x_s_i:.3g} m clear of it')
        bad += [f't={s.t:.6f}: {v}' for v in violations(s, p, E0, W, u)]
    return bad


def draws_problems(draw, seed, n, ticks):
    """Step ``n`` draws ``(p, s, F, T_s) = draw(rng)`` in 1 ms ticks; return their problems."""
    rng, bad = random.Random(seed), []
    for _ in range(n):
        p, s, F, T_s = draw(rng)
        bad += [f'{p} {s} {F} {T_s}: {b}' for b in ticked(p, s, F, ticks, T_s)]
    return bad


def test_the_case_found_keeps_its_energy():
    p = case_params('default').replace(**FOUND)
    assert ticked(p, ha.initial_state(p), 333.7704780711523, 40) == []


def grazing(rng):
    """Parameters and a state whose return to the back stop turns round at it (x in [m])."""
    p = case_params('default').replace(d=0.0, d_t=0.0, k=10 ** rng.uniform(7, 10),
                                       m=rng.uniform(0.5, 10.0))
    F = rng.uniform(20.0, 800.0)
    a = F / p.m
    t_v = rng.uniform(0.05, 0.95) * TICK                  # the turn, inside a tick
    h = 0.5 * a * t_v ** 2 * (1.0 + rng.choice((0.0, 1.0, -1.0)) * rng.uniform(0, 4e-16))
    s = ha.initial_state(p)._replace(x=p.x_s_i + h, v=-a * t_v)
    return p, s, F


def test_grazing_returns_to_the_back_stop_create_no_energy():
    rng = random.Random(0)
    bad = []
    for _ in range(2000):
        p, s, F = grazing(rng)
        bad += ticked(p, s, F, 3)
    assert bad == []


@pytest.mark.parametrize('seed, draw', [(1, 223), (2, 618)])
def test_the_grazing_returns_entered_below_the_rounding_are_left_at_once(seed, draw):
    # 2 of 4,000 grazing returns (seeds 0 to 3): the stop's contact is entered 1e-23 (1e-22)
    # m deep, its release witness starts at 0.0 moving out, and its dip, which g as computed
    # shows, rounds away in the parts the search bounds pieces with; it kept the stop
    # pressed to the tick's end, 45 nm (2.5 um) clear of the sleeve (channel.returns_at)
    rng = random.Random(seed)
    for _ in range(draw + 1):
        p, s, F = grazing(rng)
    assert ticked(p, s, F, 3) == []


def entered(rng):
    """Draw a back stop contact just entered, below the rounding of x_s,i + F/k [m]."""
    p = case_params('default').replace(d=rng.choice((0.0, 10 ** rng.uniform(0, 4))), d_t=0.0,
                                       k=10 ** rng.uniform(7, 10), m=rng.uniform(0.5, 10.0))
    F = rng.uniform(20.0, 800.0)
    ulp = math.ulp(p.x_s_i + F / p.k)     # the static deflection against its transient
    depth = rng.uniform(0.0, 1.0) * ulp
    v = -math.sqrt(2.0 * F / p.m * rng.uniform(0.0, 4.0) * ulp)    # the dip 0 to 4 ulp deep
    return p, ha.initial_state(p)._replace(x=p.x_s_i - depth, v=v, ax_on=True), F


def starts_dipping(p, s, F):
    """Tell whether the undamped release witness k (x - x_s,i) starts at 0.0 and dips."""
    ax, _ = ha.channels(s, p, ha.inputs(p, F))
    ch = Channel(ax.p0, ax.p1, ax.p2, ax.kappa, Fast(ax.e0, ax.ed0, *ha.oscillators(p)[0]))
    q0, qd0 = ch.at(0.0)
    qdd, _ = ch.derivs()
    return p.d == 0.0 and q0 == p.x_s_i and qd0 < 0.0 < qdd and ch.at(-qd0 / qdd)[0] < p.x_s_i


def test_contacts_entered_below_the_rounding_let_go_on_their_return():
    # the class of the cases above over 4,000 draws, half of them damped: before
    # returns_at took the dips within the rounding of the witness's parts and now_at the
    # surface met again within the rounding of x (a damped stop lets go still moving into
    # it), 25 kept the stop pressed to the tick's end (17 undamped, 8 damped)
    rng = random.Random(7)
    bad, edges = [], 0
    for _ in range(4000):
        p, s, F = entered(rng)
        edges += starts_dipping(p, s, F)
        bad += ticked(p, s, F, 1)
    assert bad == []
    assert edges > 500                    # the knife-edge: at 0.0, and g shows the dip


def batch_stepped(p, s, F, T):
    """Step state s to s.t + T [s] event to event as the batch does: the state at the end."""
    rows = ha.State(*(np.array([f]) for f in s))
    u, osc, t_end = ha.inputs(p, np.array([F])), ha.oscillators(p), s.t + T
    for _ in range(100):
        ax, rel = ha.channels(rows, p, u, ARRAY)
        t, w = next_events(ax, rel, ha.witnesses(rows, p, u, ARRAY), t_end - rows.t, osc)
        dt = np.where(w.tag != 0, t, t_end - rows.t)     # at the back stop: no face friction
        x, v = Channel(ax.p0, ax.p1, ax.p2, ax.kappa, Fast(ax.e0, ax.ed0, *osc[0], ARRAY)).at(dt)
        xi, dw = Channel(rel.p0, rel.p1, rel.p2).at(dt)
        rows = rows._replace(t=rows.t + dt, x=x, v=v, xi=xi, dw=dw)
        if w.tag[0] == 0:
            return rows
        rows, _ = ha.jump(rows, w, p, u, ARRAY)
    raise AssertionError('more than 100 events')


def test_the_batch_lets_go_of_a_contact_entered_below_the_rounding_as_the_simulator():
    rng = random.Random(6)
    for _ in range(500):
        p, s, F = entered(rng)
        sim = Simulator(p, state=s)
        sim.advance(TICK, F)
        rows = batch_stepped(p, s, F, TICK)
        assert (sim.state.ax_on, sim.state.loc) == (rows.ax_on[0], rows.loc[0]), (p, s, F)
        assert not sim.state.ax_on and abs(sim.state.x - rows.x[0]) < 1e-15, (p, s, F)


def test_the_batch_takes_the_case_found_as_the_simulator_does():
    p = case_params('default').replace(**FOUND, F_act=333.7704780711523, t_end=0.04)
    sim = Simulator(p)
    sim.run(p.t_end, until_done=False)
    r = batch.run(p, np.array([p.xi0]), np.array([p.dw0]), np.array([p.F_act]))
    assert (r.face_impacts[0], r.side_impacts[0]) == (sim.tally.face_impacts,
                                                      sim.tally.side_impacts)


def crawl(rng, onto='front stop'):
    """
    Draw a sleeve crawling onto the front stop in a gap (l1), or the face, under 1e-9 to 1e-3 N.

    It starts within a few times the start rule's band (1e-12 of ``k x_s``, some 1e-4 N at
    15 mm) of its surface, at up to 1e-9 m/s: the contact's press and its release both
    within the band of their witnesses, at ticks' ends too.  At the front stop its
    mismatch, above omega_tol (a press there is no lock, g10), takes it to neither flank of
    the gap within 30 ms; at x0 it is over the middle of a tooth (case 1, default.yaml,
    realistic.yaml), stuck or slipping.
    """
    p = case_params({'front stop': 'case1', 'tapered front stop': 'back_taper'}.get(onto) or
                    rng.choice(('case1', 'default', 'realistic')))
    p = p.replace(d=rng.choice((0.0, 10 ** rng.uniform(2, 6))), mu_flank=rng.choice((0.0, 0.1)))
    F = 10 ** rng.uniform(-9, -3)
    L = p.x0 if onto == 'face' else p.x_f
    if onto == 'tapered front stop':              # into the root's gap, locking or not
        xi, dw = 0.5 * p.Phi_b, rng.choice((-1.0, 1.0)) * rng.uniform(0.0, 2.4) * p.omega_tol
    elif onto == 'front stop':
        xi, dw = 0.5 * p.Phi_b, rng.choice((-1.0, 1.0)) * rng.uniform(1.05, 2.4) * p.omega_tol
    else:
        xi, dw = 0.5 * (p.Phi_b + p.phi), rng.choice((0.0, rng.uniform(-2.0, 2.0)))
    s = ha.initial_state(p)._replace(loc=ha.L1, x=L - rng.uniform(0.0, 4.0) * 1e-12 * 2.0 * L,
                                     v=rng.choice((0.0, rng.uniform(0.0, 1e-9))),
                                     xi=xi, dw=dw, t=rng.uniform(0.0, 1e-3))
    return p, s, F


def flank_crawl(rng):
    """
    Draw a sleeve in a gap (l1) turned onto a flank by a torque T_s of 1e-9 to 1e-2 N m.

    Its relative angle starts within a few times the start rule's band of the flank's edge,
    at up to 1e-9 rad/s, on the gap's first turn or 1, 10 or 1,000 pitches on (the band
    grows with ``xi``: 1e-10 rad at 1,000), pushed in or not.  Returns ``(p, s, F, T_s)``.
    """
    p = case_params(rng.choice(('case1', 'case2', 'default', 'realistic')))
    p = p.replace(d_t=rng.choice((0.0, 10 ** rng.uniform(-1, 3))),
                  mu_flank=rng.choice((0.0, 0.1)))
    side = rng.choice((1, -1))
    edge = (p.Phi_b if side > 0 else 0.0) + rng.choice((0, 1, 10, 1000)) * p.phi
    band = 1e-12 * 2.0 * abs(edge) + 1e-16
    s = ha.initial_state(p)._replace(x=rng.uniform(p.x0 + 1e-4, p.x_f - 1e-4), v=0.0,
                                     xi=edge - side * rng.uniform(0.0, 4.0) * band,
                                     dw=side * rng.choice((0.0, rng.uniform(0.0, 1e-9))),
                                     t=rng.uniform(0.0, 1e-3))
    return p, s, rng.choice((0.0, 10 ** rng.uniform(-6, 2))), side * 10 ** rng.uniform(-9, -2)


def test_the_crawl_found_onto_the_front_stop_comes_to_rest_there():
    # ticks ending as the press's nudge did: the stop pressed at a tick's end, its release
    # taken there on its boundary and the press again, without end (a ZenoError)
    p = case_params('case1').replace(T_s=-500.0, mu_flank=0.1)
    s = ha.initial_state(p)._replace(x=0.014999999997206257, v=0.0, xi=0.020781258489771217,
                                     dw=0.0)
    sim = Simulator(p, state=s)
    for _ in range(100):
        sim.advance(TICK, 2.928878441434306e-07, T_s=p.T_s)
    assert abs(sim.state.x - p.x_f) < 1e-13


@pytest.mark.parametrize('onto', ['front stop', 'face', 'tapered front stop'])
def test_crawls_under_a_push_below_the_rounding_keep_the_invariants(onto):
    # 2,000 crawls each, 30 ms in 1 ms ticks: before channel.unrisen 53 onto the front stop
    # and 38 onto the face stopped with a ZenoError, and 74 onto the face passed through it
    # (up to 1e-9 m inside the tooth, the face not pressed).  On back-tapered teeth (back_taper
    # .yaml) the root's boundary, at the stop's level, was taken first, its nudge took the
    # sleeve past the stop's band and the press was lost: 1e-9 m through the stop in 10 ms
    rng, bad = random.Random(11), []
    for _ in range(2000):
        p, s, F = crawl(rng, onto)
        bad += [f'{p.d} {s} {F}: {b}' for b in ticked(p, s, F, 30)]
    assert bad == []


def test_crawls_onto_a_flank_under_a_torque_below_the_rounding_keep_the_invariants():
    # before channel.unrisen 35 of these 1,500 had the flank pull, up to 8e-3 N m, 1,000
    # pitches on (its press taken at a tick's end on its boundary, short of the edge)
    assert draws_problems(flank_crawl, 3, 1500, 20) == []


def test_the_batch_steps_crawls_onto_the_front_stop_as_the_simulator():
    # the batch's event search has the step's end rule too (channel.unrisen): without it
    # this class ran past 100 events at a tick's end as the simulator did.  Each tick starts
    # both from the simulator's state (bouncing undamped, the last bits of their event
    # times, which differ, grow)
    rng = random.Random(12)
    for _ in range(200):
        p, s, F = crawl(rng)
        sim = Simulator(p, state=s)
        for _ in range(30):
            rows = batch_stepped(p, sim.state, F, TICK)
            sim.advance(TICK, F)
            one = sim.state
            assert (one.loc, one.ax_on) == (rows.loc[0], rows.ax_on[0]), (p, s, F)
            assert abs(one.x - rows.x[0]) < 1e-15, (p, s, F)


def test_a_face_slipping_at_its_friction_limit_by_rounding_sticks_again_a_hair_later():
    # found by a knife-edge fuzz: a face bouncing under 0.016 N and a drag of 3e-4 N m, the
    # friction limit mu r N coming to the torque's: the slip's witness (k x_s against k x0,
    # rounding 3e-11 N m) let the face slip while the friction still held by 1.4e-11 N m,
    # dw turned back at once and the face stuck again, without end (a ZenoError).  Sticking
    # takes dw a hair (W_STICK) past 0, as the sleeve's does (V_STICK).  The draws about
    # it, F, T_s and d within 50 %: 22 of these 40 stopped so before
    rng = random.Random(2)
    for k in range(40):
        u = (1.0, 1.0, 1.0) if k == 0 else [1.0 + rng.uniform(-0.5, 0.5) for _ in range(3)]
        p = case_params('case2').replace(d=996.6180191675714 * u[0])
        s = ha.initial_state(p)._replace(t=1.5411829929371956e-05, x=0.009999999999983048,
                                         v=0.0, xi=6.732392252875098, dw=0.0, loc=ha.L1)
        assert ticked(p, s, 0.015903765922691604 * u[1], 5,
                      -0.00029525351956369864 * u[2]) == []


def test_a_sleeve_riding_an_undamped_tapered_flank_at_the_front_stop_finishes_its_steps():
    # found by a knife-edge fuzz: at the front stop on back-tapered flanks without damping
    # (d = d_t = 0, mu_flank 0.1), the sleeve meeting the flank rides its undamped transient
    # and the stop's press witness is tangent to its boundary to third order (test_events):
    # the step ran out of its work budget (a ZenoError) in l6
    p = case_params('back_taper').replace(d=0.0, d_t=0.0, mu_flank=0.1)
    s = ha.initial_state(p)._replace(t=0.0009610500513011821, x=p.x_f, v=0.0,
                                     xi=6.370117025248776, dw=2.822671851029348, loc=ha.L1)
    assert ticked(p, s, -2.2223294259713415e-08, 30, 0.0004089178297587864) == []


def test_a_sleeve_sliding_onto_the_stop_by_a_rounding_turned_back_by_friction_presses_nothing():
    # found by the draws below: onto the flank's root at the stop at 5e-11 m/s, flank
    # friction turns the sleeve back within 3e-9 s, x a rounding short of the stop.  The
    # start rule took the stop's press now and its nudge ran to the flank's release, 0.5 ms
    # on: the stop was pressed 0.14 mm clear of it and 0.8 J came from nowhere
    p = case_params('back_taper').replace(d=0.0, d_t=0.0, mu_flank=0.1)
    s = ha.initial_state(p)._replace(t=0.00026319370294194044, x=0.01499999999996899, v=0.0,
                                     xi=0.7148404566519114, dw=4.107128289779844, loc=ha.L1)
    assert ticked(p, s, 1.941864415710194e-07, 10, -1.3029403626449683e-05) == []


def flank_at_the_stop(rng):
    """
    Draw a sleeve at the front stop turning onto a back-tapered flank without flank damping.

    back_taper.yaml with ``d_t = 0``, ``d`` 0 or its own, ``mu_flank`` 0 or 0.1: the sleeve
    within a few times the start rule's band of the stop, 1e-6 to 1e-3 rad before a flank's
    edge (on the first turn or 1 or 10 pitches on), at 0.1 to 5 rad/s towards it, under a
    push or pull of 1e-9 to 1e-3 N and a motor torque of 0 or 1e-9 to 1e-2 N m.
    Returns ``(p, s, F, T_s)``.
    """
    p = case_params('back_taper').replace(d=rng.choice((0.0, 3e5)), d_t=0.0,
                                          mu_flank=rng.choice((0.0, 0.1)))
    side = rng.choice((1, -1))
    edge = (p.Phi_b if side > 0 else 0.0) + rng.choice((0, 1, 10)) * p.phi
    s = ha.initial_state(p)._replace(loc=ha.L1, x=p.x_f - rng.uniform(0, 4) * 2e-12 * p.x_f,
                                     v=0.0, xi=edge - side * rng.uniform(1e-6, 1e-3),
                                     dw=side * rng.uniform(0.1, 5.0), t=rng.uniform(0, 1e-3))
    F = rng.choice((1, -1)) * 10 ** rng.uniform(-9, -3)
    return p, s, F, rng.choice((0.0, rng.choice((1, -1)) * 10 ** rng.uniform(-9, -2)))


def test_sleeves_meeting_an_undamped_tapered_flank_at_the_front_stop_keep_the_invariants():
    # 13 of the first 100 of these ran out of the work budget before (a ZenoError)
    assert draws_problems(flank_at_the_stop, 4, 1000, 10) == []


def edge_and_boundary(rng):
    """
    Draw a sleeve in a gap meeting its lower flank's edge and an axial boundary at once.

    Both within 3e-13 s (the start rule's band, or a nudge, apart): the edge a whole
    number of pitches on, at 0.1 to 5 rad/s; the overlap's end ``x0 + x_fed`` either way
    or the front stop, at 0.01 to 0.5 m/s.  Returns ``(p, s, F, T_s)``.
    """
    p = case_params(rng.choice(('case1', 'case2', 'default', 'realistic')))
    p = p.replace(d_t=rng.choice((0.0, p.d_t)), mu_flank=rng.choice((0.0, 0.1)))
    edge = rng.choice((1, 10)) * p.phi
    t_e, t_x = rng.uniform(0, 3e-13), rng.uniform(0, 3e-13)
    dw = -rng.uniform(0.1, 5.0)
    L, sg = rng.choice(((p.x0 + p.x_fed, 1), (p.x0 + p.x_fed, -1), (p.x_f, 1)))
    v = sg * rng.uniform(0.01, 0.5)
    s = ha.initial_state(p)._replace(loc=ha.L1, x=L - v * t_x, v=v, xi=edge - dw * t_e, dw=dw,
                                     t=rng.uniform(0.0, 1e-3))
    F = rng.choice((1, -1)) * 10 ** rng.uniform(-9, 2)
    return p, s, F, rng.choice((0.0, rng.choice((1, -1)) * 10 ** rng.uniform(-9, 1)))


def test_a_sleeve_meeting_a_flank_edge_and_a_boundary_at_once_does_not_pass_the_flank():
    # the axial event taken first (a tie goes to it), its nudge took xi a rounding past the
    # lower edge, where wrap put the sleeve at the top of the tooth below with no flank
    # witness armed (automaton.in_gap): 102 of the first 500 flew into the tooth, up to
    # 4.7 mm (found by a knife-edge fuzz)
    assert draws_problems(edge_and_boundary, 1, 1000, 10) == []


def sliding_onto_a_flank(rng):
    """
    Draw a sleeve sliding at 0.01 to 0.5 m/s in a gap, crawling onto a flank under friction.

    Within a few times the start rule's band of the flank's edge (1 or 10 pitches on), at
    up to 1e-9 rad/s towards it, ``mu_flank`` 0.1 or 0.3, a push or pull of 1e-10 to 1e-6 N
    and a torque of 1e-7 to 1e-3 N m either way: the flank's normal force starts at zero
    against a net axial force of the rounding's size.  Returns ``(p, s, F, T_s)``.
    """
    p = case_params(rng.choice(('case1', 'case2', 'default', 'realistic')))
    p = p.replace(d=rng.choice((0.0, p.d)), d_t=rng.choice((0.0, p.d_t)),
                  mu_flank=rng.choice((0.1, 0.3)))
    side = rng.choice((1, -1))
    edge = (p.Phi_b if side > 0 else 0.0) + rng.choice((1, 10)) * p.phi
    band = 1e-12 * 2.0 * abs(edge)
    s = ha.initial_state(p)._replace(loc=ha.L1, x=rng.uniform(p.x0 + 1e-4, p.x_f - 1e-3),
                                     v=rng.choice((1, -1)) * rng.uniform(0.01, 0.5),
                                     xi=edge - side * rng.uniform(0.0, 8.0) * band,
                                     dw=side * rng.uniform(0, 1e-9), t=rng.uniform(0.0, 1e-3))
    F = rng.choice((1, -1)) * 10 ** rng.uniform(-10, -6)
    return p, s, F, rng.choice((1, -1)) * 10 ** rng.uniform(-7, -3)


def test_a_sliding_sleeve_crawling_onto_a_flank_keeps_the_invariants():
    # the net axial force's reversal (REVERSE) taken at its zero, a jump that changes
    # nothing, was armed again as it was (its orientation by a rate the channel rounds
    # otherwise) and fired again at once: 28 of these 1,000 stopped with a ZenoError (one
    # instant, without end) before simulator.turn, and one flew into the tooth
    assert draws_problems(sliding_onto_a_flank, 1, 1000, 10) == []
