"""
Chamfered tips on narrow teeth: a corner's switches see only that corner (decision 11).

Face, bevel and flank of one corner switch among themselves (bevel.lines): a contact is
right only short of the tooth's middle, past which the other corner's features are nearer.
The widest a corner holds below the front stop is its flank pressed to x0 + h_t, h_t / rho
across (bevel.span; the l5 apex, u* / rho, inside it); teeth narrower than twice that are
refused at load.  Here the depths of all five features of the tooth are computed from the
state alone.
"""
import dataclasses
import math
import os
import re
import subprocess
import sys
from typing import NamedTuple

from conftest import case_params, CONFIG
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import bevel, ParameterError, Simulator
from dogclutch_ros.core.channel import ZenoError
from dogclutch_ros.core.params import DEG, RPM
from engagements import Draw, TICK
import numpy as np
import pytest
from test_chamfer_reach import aimed

TOL = 1e-9       # of h_t: what the event search may leave a switching line behind


def held_while_nearer(s, p):
    """
    Say what is wrong if s holds a contact while a feature it does not hold is nearer.

    Below the front stop: the face (l2) against the four others of its tooth, the bevel
    (l5) and the flank (l3, front stop not pressing) of one corner against the other
    corner's bevel and flank; depths ``x_s - x0``, ``n . q - n . q_C`` and ``rho r (xi -
    edge)`` weighted as the switches weigh them (sqrt(k), sqrt(k_t) / r).  None if right.
    """
    if s.x >= p.x_f or s.loc not in (ha.L2, ha.L3, bevel.L5) or (s.loc == ha.L3 and s.ax_on):
        return None
    wide = p.phi - p.Phi_b
    if s.loc == ha.L2:
        a_edge = s.xi - ha.wrap(s.xi, p.phi) + p.Phi_b
        a_edge -= p.phi if ha.wrap(s.xi, p.phi) <= 0.5 * p.Phi_b else 0.0
    else:
        a_edge = s.xi_c0 if s.side > 0 else s.xi_c0 - wide
    b_edge = a_edge + wide
    ca, sa, rho = math.cos(p.chamfer), math.sin(p.chamfer), math.sqrt(p.k_t / p.k) / p.r
    u = s.x - p.x0
    D = {'face': u,
         'bevel A': ca * (u - p.chamfer_depth) + sa * p.r * (s.xi - a_edge),
         'bevel B': ca * (u - p.chamfer_depth) + sa * p.r * (b_edge - s.xi),
         'flank A': rho * p.r * (s.xi - a_edge), 'flank B': rho * p.r * (b_edge - s.xi)}
    if s.loc == ha.L2:
        held = 'face'
    else:
        held = ('bevel ' if s.loc == bevel.L5 else 'flank ') + ('A' if s.side > 0 else 'B')
    others = [f for f in D if f != held and (s.loc == ha.L2 or f[-1] != held[-1])]
    near = min(others, key=D.get)
    if D[near] < D[held] - TOL * p.h_t:
        return f'l{s.loc} on the {held} {D[held]:.6e} m deep, the {near} {D[near]:.6e} m'
    return None


def teeth(rng, fill, checked=True):
    """
    Case2's parameters with narrow teeth: h_t is ``fill`` of the bound rho W / 2.

    Pitch 10 to 60 teeth, a backlash 10 to 80 % of the pitch; ``rho`` at its lowest (k_t =
    0.99 k r^2), so a draw that moves k_t within its 1 % keeps ``h_t`` on its side of the
    bound; ``x_fed`` below h_t.  ``checked``: False skips validation.
    """
    base = case_params('case2', mu=0.0, k_t=0.99 * 3e9 * 0.0473 ** 2)
    z = int(rng.choice([10, 20, 40, 60]))
    phi = 2.0 * math.pi / z
    Phi_b = float(rng.uniform(0.1, 0.8)) * phi
    W = (phi - Phi_b) * base.r
    h_t = fill * math.sqrt(0.99) * 0.5 * W
    over = {'z': z, 'Phi_b': Phi_b, 'h_t': h_t, 'x_fed': min(base.x_fed, 0.5 * h_t),
            'xi0': 0.0}
    return base.replace(**over) if checked else dataclasses.replace(base, **over)


def hit(rng, fill, checked=True):
    """
    Draw a random engagement on narrow teeth (:func:`teeth`), soft enough to go deep.

    Bevel 10 to 70 deg, its reach up to 0.999 of h_t (a third at that), k 1e6 to 3e9 N/m
    (k_t = k r^2 within its 1 %), undamped half the time, up to 600 rpm and 600 N.
    """
    base = teeth(rng, fill, checked)
    a = float(rng.uniform(10.0, 70.0)) * DEG
    W = (base.phi - base.Phi_b) * base.r
    # the reach per metre of depth, at the largest k_t (the largest reach)
    per = bevel.reach(dataclasses.replace(base, chamfer=a, chamfer_depth=1e-6,
                                          k_t=1.01 * base.k * base.r ** 2)) / 1e-6
    most = min(0.45 * W * math.tan(a), 0.999 * base.h_t / per, 0.9 * base.h_t)
    c = most * (1.0 if rng.random() < 1.0 / 3.0 else float(rng.uniform(0.2, 1.0)))
    k = math.exp(rng.uniform(math.log(1e6), math.log(3e9)))
    e = float(rng.uniform(1e-9, 0.02 - 1e-9))     # k_t from 0.99 k r^2 to 1.01 k r^2
    d = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.0, 0.5)) * 2.0 * math.sqrt(k * 6.0)
    over = {'chamfer': a, 'chamfer_depth': c, 'k': k, 'k_t': k * base.r ** 2 * (0.99 + e),
            'd': d, 'd_t': d * base.r ** 2, 'dw0': float(rng.uniform(-600.0, 600.0)) * RPM,
            'xi0': float(rng.uniform(0.0, base.phi)), 'v_s0': float(rng.uniform(0.0, 1.0)),
            'x_s_i': base.x0 - float(rng.uniform(1e-5, 2e-3)),
            'F_act': float(rng.uniform(50.0, 600.0))}
    p = base.replace(**over) if checked else dataclasses.replace(base, **over)
    return Draw(p, 'hit', ha.inputs(p, p.F_act), 50)


class Stepped(NamedTuple):
    """What :func:`held_wrong` saw of a draw stepped in 1 ms ticks."""

    why: object          # the first state held wrong, 'zeno', or None
    switches: int        # corner switches (g14) up to it
    refused: bool        # a step refused a contact pressed past what is built (too soft)
    stopped: bool        # a side contact was seen with the front stop pressing


def held_wrong(d, past_stop=False):
    """
    Step a draw in 1 ms ticks: a :class:`Stepped`.

    ``why`` says what the first state held wrong is (after any jump, guarded or not, and at
    the tick ends), or is None.  It stops where a step refuses a contact pressed past what
    the model builds (simulator.pressed_through: a face h_t deep, or on these teeth a flank
    h_t / rho deep under the front stop).  Without ``past_stop`` it also stops where the
    front stop presses a side contact or a state reaches x0 + h_t: the check of the corners'
    switches alone.  With it, it goes on (states at the stop, where no switch is armed, are
    not checked) and checks what comes back from there.  Another ZenoError is ``why`` =
    'zeno'.
    """
    sim, n, jumped, real = Simulator(d.p), 0, [], ha.jump
    stopped = False

    def jump(s, hit, p, u, *xp):
        out = real(s, hit, p, u, *xp)
        jumped.append(out[0])
        return out

    def beyond(s):
        return not past_stop and (s.x >= d.p.x_f or (s.loc == ha.L3 and s.ax_on))

    ha.jump = jump
    try:
        for _ in range(d.ticks):
            del jumped[:]
            try:
                trs = sim.advance(TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
            except ZenoError as e:
                if 'too soft' in str(e):
                    return Stepped(None, n, True, stopped)
                return Stepped('zeno', n, False, stopped)
            for s in jumped + [sim.state]:
                stopped |= s.loc == ha.L3 and s.ax_on
                if beyond(s):
                    return Stepped(None, n, False, stopped)
                why = held_while_nearer(s, d.p)
                if why:
                    return Stepped(f't={s.t:.9f} {why}', n, False, stopped)
            n += sum(t.guard == bevel.G14 for t in trs)
    finally:
        ha.jump = real
    return Stepped(None, n, False, stopped)


def near_bound(rng):
    """Draw fill of the bound for an accepted draw: 1 - 1e-9 a fifth of the time, else 0.8+."""
    return 1.0 - 1e-9 if rng.random() < 0.2 else float(rng.uniform(0.8, 1.0 - 1e-9))


@pytest.mark.parametrize('seed', range(3))
def test_no_contact_is_held_while_the_other_corner_is_nearer(seed):
    # 200 random engagements on teeth just inside the bound (h_t up to 1 - 1e-9 of rho W /
    # 2) and 100 sleeves aimed at the apex of the l5 region (its reach up to 1 - 1e-9 of
    # h_t, so the apex up to the tooth's middle): at every event and tick no face, bevel or
    # flank contact while a feature it does not switch to is nearer
    rng = np.random.default_rng(seed + 8_000)
    bad, switched, zeno = [], 0, 0
    for i in range(300):
        if i < 200:
            d = hit(rng, near_bound(rng))
        else:
            fill = 1.0 - 1e-9 if i % 4 == 0 else float(rng.uniform(0.5, 1.0 - 1e-9))
            d = aimed(rng, fill, base=teeth(rng, near_bound(rng)))
        why, n, _, _ = held_wrong(d)
        if why == 'zeno':
            zeno += 1
        elif why:
            bad.append(f'{why}  ({d.p})')
        switched += n > 0
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:3])
    assert switched > 60                           # the corners' switches are exercised
    # an aimed sleeve of seed 0 (z = 20) passed back and forth between l5 and l3 at the
    # apex, all three depths equal to rounding, until the step's work budget ran out
    # (bevel._nearest now lets the directions decide a tie)
    assert zeno == 0, zeno


def test_past_the_bound_a_contact_is_held_while_the_other_corner_is_nearer():
    # what the refusal prevents (validation skipped): on teeth 1.5 to 3 times narrower than
    # the bound a corner's contact stays on while the other corner's bevel or flank is
    # nearer (the tester's finding: bevel -> face with the other bevel nearer)
    rng = np.random.default_rng(8_100)
    wrong = 0
    for _ in range(100):
        d = hit(rng, float(rng.uniform(1.5, 3.0)), checked=False)
        wrong += held_wrong(d)[0] not in (None, 'zeno')
        with pytest.raises(ParameterError, match="switched by one corner's features alone"):
            d.p.replace()
    assert wrong > 10, wrong


NARROW = [(10, 30.0, 1.0), (20, 10.0, 0.9901), (60, 2.0, 1.0099), (40, 4.0, 1.0)]


@pytest.mark.parametrize('z,Phi_b_deg,k_t_rel', NARROW)
def test_narrow_teeth_are_refused_just_past_the_bound_and_kept_just_below(z, Phi_b_deg, k_t_rel):
    p = case_params('case2', z=z, Phi_b_deg=Phi_b_deg, k_t=k_t_rel * 3e9 * 0.0473 ** 2,
                    x_fed=1e-4, h_t=1e-3, chamfer_deg=30.0, chamfer_depth=1e-5)
    rho = math.sqrt(p.k_t / p.k) / p.r
    h_max = rho * 0.5 * (p.phi - p.Phi_b) * p.r
    over = {'z': z, 'Phi_b_deg': Phi_b_deg, 'k_t': p.k_t, 'x_fed': 1e-4, 'chamfer_deg': 30.0,
            'chamfer_depth': 1e-5}
    assert case_params('case2', h_t=h_max * (1.0 - 1e-9), **over)
    with pytest.raises(ParameterError) as e:
        case_params('case2', h_t=h_max * (1.0 + 1e-9), **over)
    msg = str(e.value)
    assert '\n' not in msg and f"'z' = {z}" in msg and f"'Phi_b_deg' = {Phi_b_deg:g} deg" in msg
    assert f'must be h_t < {h_max:.4g} m' in msg
    # flat teeth keep the paper's geometry: the same teeth are accepted without a bevel
    assert case_params('case2', h_t=h_max * 1.5, z=z, Phi_b_deg=Phi_b_deg, x_fed=1e-4)


def test_the_command_line_refuses_narrow_chamfered_teeth_in_one_line(tmp_path):
    # config/chamfer.yaml with 30 deg of backlash: teeth 4.95 mm wide at r, 5 mm tall
    exe = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
    src = open(os.path.join(CONFIG, 'chamfer.yaml')).read()
    bad = tmp_path / 'narrow.yaml'
    bad.write_text(src.replace('Phi_b_deg: 5.0', 'Phi_b_deg: 30.0'))
    r = subprocess.run([exe, 'simulate', '--params', str(bad)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert 'Traceback' not in r.stderr
    for what in ("'h_t' = 0.005 m", "'z' = 10", "'Phi_b_deg' = 30 deg", '0.004953 m wide',
                 'must be h_t < 0.002477 m'):
        assert what in r.stderr, (what, r.stderr)


def test_a_sleeve_through_the_apex_goes_on_to_the_feature_it_moves_into():
    # found by the draws above (seed 0): a sleeve aimed at the apex of the l5 region, where
    # face, bevel and flank are equally deep to rounding, was handed l5 -> l3 -> l5 ... at
    # one instant (48,759 jumps) until the step's work budget ran out; the directions decide
    # the tie (bevel._nearest): one switch, to the face it moves into
    p = case_params('case2').replace(
        z=20, Phi_b=0.09031695561672372, h_t=0.004318276287099524, k=778949.623582238,
        d=150.49355147996823, m=7.697878777311525, J_g=0.013969451118361356,
        J_s=0.13969451118361356, k_t=1725.3088413126052, d_t=0.3366977177906182, mu=0.0,
        chamfer=0.7545388829769327, chamfer_depth=0.001236263301522834,
        F_act=332.0430723960265, T_g=16.24153925411158, x_s_i=0.008775854282384027,
        v_s0=0.008018844798117264, xi0=0.04499609505222059, dw0=0.2161405716281856)
    sim = Simulator(p)
    trs = [t for _ in range(20) for t in sim.advance(TICK, p.F_act, T_g=p.T_g)]
    want = [(ha.L1, bevel.L5, bevel.G12), (bevel.L5, ha.L2, bevel.G14)]
    assert [(t.src, t.dst, t.guard) for t in trs] == want
    assert trs[1].state.x - p.x0 == pytest.approx(bevel.reach(p), rel=1e-9)


# an outside tester's parameters (finding A, its last route): a soft flank of z = 10 teeth
# (k_t ~ k r^2, undamped) entered at 4.2 mm, pressed into the front stop at 3.4 mm of
# flank depth and on to 8.4 mm (past its face line and the tooth's middle, 6.2 mm) while
# the stop pressed, so l3 held it when the stop let go with the other flank 4.1 mm deep
TESTER = {'z': 10, 'Phi_b': 0.366197, 'h_t': 0.005258, 'k': 8.0577e6, 'd': 0.0, 'd_t': 0.0,
          'k_t': 18111.17, 'chamfer': 0.563801, 'chamfer_depth': 0.0017708, 'F_act': 107.366,
          'x_s_i': 0.0089831, 'v_s0': 0.69308, 'xi0': 0.40290, 'dw0': -58.3173}
UNDER_STOP = 'the side contact is pressed h_t / rho = 0.00524583 m deep while the front stop'


def test_the_testers_flank_pressed_under_the_front_stop_is_refused_and_the_state_kept():
    p = case_params('chamfer').replace(**TESTER)
    sim = Simulator(p)
    for _ in range(8):                                 # to t = 8 ms: on the flank, l3
        sim.advance(TICK, p.F_act)
    before = sim.state
    assert before.loc == ha.L3 and not before.ax_on
    with pytest.raises(ZenoError) as e:
        sim.advance(TICK, p.F_act)
    msg = str(e.value)
    assert msg.startswith(UNDER_STOP) and "'k_t' = 18111.2 N m/rad is too soft" in msg, msg
    assert sim.state == before                         # the step refused, the state as it was
    with pytest.raises(ZenoError, match=UNDER_STOP):  # one shot: the same refusal
        Simulator(p).advance(0.5, p.F_act)


def test_the_command_line_refuses_the_testers_flank_in_one_line(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
    src = open(os.path.join(CONFIG, 'chamfer.yaml')).read()
    file_units = dict(TESTER, Phi_b_deg=TESTER['Phi_b'] / DEG, chamfer_deg=TESTER['chamfer'] / DEG,
                      xi0_deg=TESTER['xi0'] / DEG, dw0_rpm=TESTER['dw0'] / RPM)
    for key in ('Phi_b_deg', 'chamfer_deg', 'xi0_deg', 'dw0_rpm', 'z', 'h_t', 'k', 'd', 'd_t',
                'k_t', 'chamfer_depth', 'F_act', 'x_s_i', 'v_s0'):
        src, n = re.subn(rf'\n    {key}: [^\n]*', f'\n    {key}: {file_units[key]!r}', src, 1)
        assert n == 1, key
    f = tmp_path / 'tester.yaml'
    f.write_text(src)
    r = subprocess.run([exe, 'simulate', '--params', str(f)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert UNDER_STOP in r.stderr and "'k_t' = 18111.2 N m/rad" in r.stderr, r.stderr
    assert 'Traceback' not in r.stderr


def on_the_stop(rng):
    """
    Draw a soft engagement that drives a side contact into the front stop (the tester's).

    :func:`hit` on teeth near the bound, softened: k 1e6 to 5e7 N/m (k_t = k r^2 within its
    1 %, the flank mm deep under its torque), undamped half the time, the sleeve starting at
    0.2 to 1 m/s with up to 600 rpm of mismatch and 50 to 600 N.
    """
    p = hit(rng, near_bound(rng)).p
    k = math.exp(rng.uniform(math.log(1e6), math.log(5e7)))
    e = float(rng.uniform(1e-9, 0.02 - 1e-9))
    d = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.0, 0.5)) * 2.0 * math.sqrt(k * p.m)
    p = p.replace(k=k, k_t=k * p.r ** 2 * (0.99 + e), d=d, d_t=d * p.r ** 2,
                  v_s0=float(rng.uniform(0.2, 1.0)), F_act=float(rng.uniform(50.0, 600.0)),
                  dw0=float(rng.uniform(-600.0, 600.0)) * RPM)
    return Draw(p, 'on the stop', ha.inputs(p, p.F_act), 50)


def refusal(d, step):
    """Step a draw to its end in steps of ``step`` [s]: the refusal's line (no time), or None."""
    sim = Simulator(d.p)
    try:
        for _ in range(round(d.ticks * TICK / step)):
            sim.advance(step, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
    except ZenoError as e:
        return str(e).split(' within one step')[0]
    return None


@pytest.mark.parametrize('seed', range(2))
def test_no_contact_is_held_wrong_after_the_front_stop_pressed_a_side_contact(seed):
    # 200 soft draws on teeth near the bound whose flanks are driven into the front stop
    # (on the code before, 117 of 300 such draws held a flank past its face line or the
    # middle once the stop let go): at every event and tick to the end of the run, through
    # the stop and back, no contact held while a feature it does not switch to is nearer;
    # the steps that would need it are refused, in one shot as in 1 ms ticks
    rng = np.random.default_rng(seed + 8_200)
    bad, passed, refused, zeno = [], 0, 0, 0
    for _ in range(200):
        d = on_the_stop(rng)
        seen = held_wrong(d, past_stop=True)
        if seen.why == 'zeno':
            zeno += 1
        elif seen.why:
            bad.append(f'{seen.why}  ({d.p})')
        passed += seen.stopped and not seen.refused
        one = refusal(d, d.ticks * TICK)
        assert one == refusal(d, TICK), d.p
        refused += one is not None and one.startswith('the side contact')
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:3])
    assert zeno == 0, zeno
    assert passed > 40 and refused > 40, (passed, refused)   # the route, both ways


def test_a_tie_at_the_apex_goes_to_the_feature_the_sleeve_moves_into_not_the_rounding():
    # the trajectory above reached the apex exactly only by the rounding of its times (the
    # refinement's change kept it away and the mutant 'a tie at the apex decided by
    # rounding' survived): here the three depths are set equal to within rounding, the
    # face deeper by 1e-15 m, and the sleeve moves into the face slowest
    p = case_params('case2').replace(
        z=20, Phi_b=0.09031695561672372, h_t=0.004318276287099524, k=778949.623582238,
        d=150.49355147996823, m=7.697878777311525, J_g=0.013969451118361356,
        J_s=0.13969451118361356, k_t=1725.3088413126052, d_t=0.3366977177906182, mu=0.0,
        chamfer=0.7545388829769327, chamfer_depth=0.001236263301522834)
    rho, u = math.sqrt(p.k_t / p.k) / p.r, bevel.reach(p)
    for side, edge in ((1, p.Phi_b), (-1, p.phi)):
        s = ha.State(t=0.0, x=p.x0 + u, v=0.0, xi=edge + side * u / (rho * p.r), dw=0.0,
                     th_c=0.0, w_c=0.0, loc=bevel.L5, ax_on=True, xi_c0=edge, side=side)
        s = s._replace(x=s.x + 1e-15)
        for v, dw in ((0.01, side * 0.05 / (rho * p.r)), (0.05, side * 0.01 / (rho * p.r))):
            t = s._replace(v=v, dw=dw)
            depths = (t.x - p.x0, bevel.depth(t, p, side, edge),
                      rho * side * p.r * (t.xi - edge))
            assert max(depths) - min(depths) < 1e-14, depths
            want = 'face' if v < 0.03 else 'flank'
            assert bevel._nearest(t, p, side, edge, 'flank', 'bevel') == want, (side, v)
