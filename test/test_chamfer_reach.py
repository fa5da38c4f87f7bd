"""
Chamfered tips: the bevel contact l5 arms no end stop, so its region must end before them.

l5 holds where the bevel is pressed (or kept) and nearer than the face and the flank: a
triangle on the bevel up to x0 + bevel.reach (docs/model.md, decision 11).  Parameters whose
reach gets to the front stop x0 + h_t are refused at load; the back stop x_s_i < x0 is below
the triangle's lowest corner, x0.
"""
import dataclasses
import math

from conftest import case_params
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import bevel, bevel_friction, ParameterError, Simulator
from dogclutch_ros.core.params import DEG
from dogclutch_ros.core.simulator import ZenoError
from engagements import Draw, TICK
import numpy as np
import pytest
from test_chamfer import refusal
from test_invariants import _work, violations

TOL = 1e-9       # relative, of the reach: what the event search may leave a line behind


def aimed(rng, fill, checked=True, base=None):
    """
    Draw a soft-contact engagement aimed at the apex of the l5 region of bevel +1.

    Angle 5 to 80 deg, ``k_t`` within the 1 % of k r^2 params allows (its edges among them),
    a depth whose reach is ``fill`` [-] of h_t.  The actuator force and the gear torque push
    along the bevel's normal and the sleeve starts moving along ``M^-1 n``, so it goes on one
    straight line through the apex, where face, bevel and flank are equally near, with a
    stiffness that takes it ``0.8`` to ``1.5`` times that deep; a random share of the draws
    are pushed and started off that line (by up to 50 %), some undamped.  ``checked``: False
    skips the parameters' validation (to show what a refused set would do); ``base`` gives
    the teeth (case2.yaml's by default).
    """
    base = base or case_params('case2')
    a = float(rng.uniform(5.0, 80.0)) * DEG
    e = float(rng.choice([-1.0, 1.0, rng.uniform(-1.0, 1.0)])) * (0.01 - 1e-12)
    m = float(rng.uniform(1.0, 10.0))
    over = {'chamfer': a, 'chamfer_depth': 1e-6, 'mu_flank': 0.0, 'm': m, 'mu': 0.0,
            'k_t': base.k * base.r ** 2 * (1.0 + e), 'dw0': 0.0}
    per = bevel.reach(dataclasses.replace(base, **over)) / 1e-6
    over['chamfer_depth'] = fill * base.h_t / per
    # the inertia that puts the line's foot on the bevel, a random share s of the way from
    # x0 to x0 + c: M^-1 n takes the depth u* of the apex in cos(alpha) / (m mob) of x_s
    K = 1.0 - float(rng.uniform(0.02, 0.98)) / per
    J_red = m * base.r ** 2 * math.sin(a) ** 2 / (math.cos(a) / K - math.cos(a) ** 2)
    over.update(J_s=11.0 * J_red, J_g=1.1 * J_red)
    p = dataclasses.replace(base, **over)
    u_apex = bevel.reach(p)
    rho = math.sqrt(1.0 + e)
    mob = bevel_friction.mobility(p)
    D = (math.cos(a) / p.m, math.sin(a) * p.r / p.J_red)       # M^-1 n in (x_s, xi)
    lam = u_apex / mob
    x_p0, xi_p0 = p.x0 + u_apex - lam * D[0], p.Phi_b + u_apex / (rho * p.r) - lam * D[1]
    gap = float(rng.uniform(1e-4, 2e-3))                       # free flight before x0
    lam_s = (x_p0 - p.x0 + gap) / D[0]
    V = float(rng.uniform(0.0, 1.0)) / D[0] * 0.3              # up to 0.3 m/s axially
    off = float(rng.choice([0.0, math.exp(rng.uniform(math.log(1e-12), math.log(0.5)))]))
    beta = float(rng.uniform(50.0, 500.0)) / math.cos(a)       # the push along n [N]
    F = beta * math.cos(a)
    a_rel = beta * math.sin(a) * p.r / p.J_red * (1.0 + off * rng.uniform(-1.0, 1.0))
    # depth rate on arrival at P0 (free flight along the line), then the stiffness that
    # stops the undamped sleeve 0.8 to 1.5 times the apex deep
    g_d = math.sqrt((V * mob) ** 2 + 2.0 * mob * beta * lam_s * mob)
    g_max = float(rng.uniform(0.8, 1.5)) * u_apex
    k = 2.0 * (g_d ** 2 / (2.0 * mob) + beta * g_max) / g_max ** 2
    d = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.0, 0.5)) * 2.0 * math.sqrt(k / mob)
    turn = 1.0 + off * rng.uniform(-1.0, 1.0)
    over = {'k': k, 'd': d, 'k_t': k * p.r ** 2 * (1.0 + e), 'd_t': d * p.r ** 2,
            'x_s_i': p.x0 - gap, 'v_s0': V * D[0], 'dw0': V * D[1] * turn,
            'xi0': xi_p0 - lam_s * D[1] * turn, 'T_s': 0.0, 'T_g': a_rel * p.J_g, 'F_act': F}
    q = p.replace(**over) if checked else dataclasses.replace(p, **over)
    w = math.sqrt(mob * k)
    t_arr = math.sqrt(2.0 * gap * q.m / F) if V == 0.0 else gap / (V * D[0])
    ticks = min(400, int((t_arr + 4.0 * 2.0 * math.pi / w) / TICK) + 2)
    return Draw(q, 'aimed', ha.inputs(q, F, 0.0, q.T_g), ticks)


def deepest(d):
    """
    Step a draw in 1 ms ticks: ``(problems, deepest, shallowest)``.

    The problems are test_invariants' at every event and tick end, and for an undamped draw
    (frictionless: every switch keeps the spring's energy) ``E != E0 + W`` until a stop
    presses, the lock, or past the front stop; deepest and shallowest the extremes [m] of
    ``x_s - x0`` over the l5 states among them.  A face pressed h_t deep ends the run (its
    step refused, simulator.pressed_through).
    """
    p, u = d.p, d.u
    sim = Simulator(p)
    E0, W, prev, out, hi, lo = ha.energy(sim.state, p), 0.0, sim.state, [], -math.inf, math.inf
    balance = p.d == 0.0
    for _ in range(d.ticks):
        try:
            trs = sim.advance(TICK, u.F, T_s=u.T_s, T_g=u.T_g)
        except ZenoError as e:
            # l2 arms no stop either: a soft face the apex hands the sleeve to and presses
            # h_t deep ends the run there (simulator.pressed_through, decision 5)
            assert 'too soft' in str(e)
            break
        for s in [t.state for t in trs] + [sim.state]:
            W += _work(prev, s, p, u)
            prev = s
            out += [f't={s.t:.9f} l{s.loc}: {v}' for v in violations(s, p, E0, W, u)]
            balance &= (s.loc != ha.L4 and s.x < p.x_f
                        and not (s.ax_on and s.loc in (ha.L1, ha.L3)))
            err = ha.energy(s, p) - E0 - W
            if balance and abs(err) > 1e-9 * (E0 + abs(W)) + 1e-12:
                out.append(f't={s.t:.9f} l{s.loc}: {err:.3g} J from the balance')
            if s.loc == bevel.L5:
                hi, lo = max(hi, s.x - p.x0), min(lo, s.x - p.x0)
        if out:
            break
    return out, hi, lo


@pytest.mark.parametrize('seed', range(4))
def test_the_bevel_contact_stays_inside_its_region_below_the_front_stop(seed):
    # 2,000 soft-contact sleeves driven at the apex of the l5 region (its reach up to 1 -
    # 1e-9 of h_t): no l5 state deeper than the reach or above x0, and the invariants of
    # test_invariants (stops hold, no interpenetration, no energy from nowhere) at every
    # event and tick; the undamped ones close the energy balance through every switch at
    # the apex and past it
    rng = np.random.default_rng(seed + 7_000)
    bad, near = [], 0
    for i in range(500):
        fill = 1.0 - 1e-9 if i % 5 == 0 else float(rng.uniform(0.3, 0.999))
        d = aimed(rng, fill)
        problems, hi, lo = deepest(d)
        u = bevel.reach(d.p)
        if hi > u * (1.0 + TOL) or lo < -TOL * u:
            bad.append(f'l5 from x0 + {lo:.12g} to x0 + {hi:.12g} m, reach {u:.12g} m')
        near += hi > 0.99 * u
        bad += problems[:1]
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert near > 25                                # the apex itself is reached


def drifting(rng):
    """
    Draw an undamped soft face pressed past the apex of the l5 region, drifting to a flank.

    Angle 10 to 70 deg, reach 0.1 to 0.4 of h_t, the static face compression 0.6 to 1.5
    times the reach, a short approach; no friction and no shaft torque, so the mismatch
    carries the sleeve across the face to the flank of either side in 5 to 50 ms (a Draw).
    """
    base = case_params('case2', mu=0.0)
    a = float(rng.uniform(10.0, 70.0)) * DEG
    over = {'chamfer': a, 'chamfer_depth': 1e-6, 'mu_flank': 0.0, 'd': 0.0, 'd_t': 0.0}
    per = bevel.reach(base.replace(**over)) / 1e-6
    over['chamfer_depth'] = float(rng.uniform(0.1, 0.4)) * base.h_t / per
    F = float(rng.uniform(50.0, 300.0))
    k = F / (float(rng.uniform(0.6, 1.5)) * over['chamfer_depth'] * per)
    gap = float(rng.uniform(1e-5, 5e-4))
    t_arr = math.sqrt(2.0 * gap * base.m / F)
    width = base.phi - base.Phi_b
    xi_arr = base.Phi_b + float(rng.uniform(0.3, 0.7)) * width
    to = base.Phi_b if rng.random() < 0.5 else base.phi
    dw0 = (to - xi_arr) / float(rng.uniform(5e-3, 5e-2))
    over.update(k=k, k_t=k * base.r ** 2, x_s_i=base.x0 - gap, v_s0=0.0, dw0=dw0,
                xi0=xi_arr - dw0 * t_arr, F_act=F)
    p = base.replace(**over)
    return Draw(p, 'drifting', ha.inputs(p, F), int((t_arr + abs((to - xi_arr) / dw0)) / TICK)
                + 20)


def test_a_face_pressed_past_the_apex_hands_the_sleeve_to_the_flank_keeping_the_energy():
    # past the apex of the l5 region face and flank meet with no bevel between them: the
    # face (l2) passes to the flank on their own line, so the undamped spring keeps its
    # energy (before, the switch went on from the bevel's line and let it go)
    rng = np.random.default_rng(7_200)
    bad, handed = [], 0
    for _ in range(300):
        d = drifting(rng)
        bad += deepest(d)[0][:1]
        try:
            trs = Simulator(d.p).advance(d.ticks * TICK, d.u.F)
        except ZenoError:                           # pressed h_t deep before it drifted off
            continue
        handed += any(t.guard == bevel.G14 and (t.src, t.dst) == (ha.L2, ha.L3) for t in trs)
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert handed > 30


def test_past_the_bound_the_bevel_contact_reaches_the_front_stop():
    # what the refusal prevents: with the reach 20 % past h_t (validation skipped) sleeves
    # aimed at the apex are in l5 beyond x0 + h_t, where no stop is armed
    rng = np.random.default_rng(7_100)
    past = 0
    tried = 0
    while tried < 40:
        d = aimed(rng, 1.2, checked=False)
        if d.p.chamfer_depth >= d.p.h_t:            # steep: refused for its depth already
            continue
        tried += 1
        past += deepest(d)[1] > d.p.h_t
        with pytest.raises(ParameterError, match='arms no end stop'):
            d.p.replace()
    assert past > 10, past


@pytest.mark.parametrize('alpha', [5.0, 20.0, 45.0, 80.0])
def test_the_reach_bound_is_refused_just_past_it_and_kept_just_below(alpha):
    p = case_params('case2', chamfer_deg=alpha, chamfer_depth=1e-6)
    c_max = 1e-6 * p.h_t / bevel.reach(p)
    assert case_params('case2', chamfer_deg=alpha, chamfer_depth=c_max * (1.0 - 1e-9))
    with pytest.raises(ParameterError) as e:
        case_params('case2', chamfer_deg=alpha, chamfer_depth=c_max * (1.0 + 1e-9))
    msg = str(e.value)
    assert '\n' not in msg and f"'chamfer_deg' = {alpha:g} deg" in msg and "'h_t'" in msg
    assert f'< {c_max:.4g} m' in msg


def test_the_command_line_refuses_a_bevel_reaching_the_front_stop_in_one_line(tmp_path):
    # config/chamfer.yaml at 10 deg: 1 mm deep reaches 6.2 mm, the front stop is at 5 mm
    line = refusal(tmp_path, 'chamfer_deg: 30.0', 'chamfer_deg: 10.0')
    for what in ("'chamfer_depth' = 0.001 m", "'chamfer_deg' = 10 deg", "'h_t' = 0.005 m",
                 'reach 0.006215 m', 'chamfer_depth < 0.0008045 m'):
        assert what in line, (what, line)
