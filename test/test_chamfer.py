"""Chamfered tips (issue 14): the bevel contact l5, its guards, invariants and step size."""
import json
import math
import os
import subprocess
import sys

from conftest import case_params, CONFIG
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import batch, bevel, bevel_friction, ParameterError, Simulator
from dogclutch_ros.core.params import DEG
from engagements import draws, TICK
import numpy as np
import pytest
from test_invariants import (_same, cut_on_events, run_ticked, stepped_three_ways,
                             undamped_energy_errors)


def chamfer_draws(seed, n, friction=True):
    """
    Random engagements (test/engagements.py) with beveled tips, knife-edges among them.

    Angles 10 to 70 deg, depths up to the tooth's face (bevel.width), below h_t and with the
    bevel contact's reach (bevel.reach) below the front stop (at most 0.999 of h_t); the
    corner draws arrive at x0 exactly on a face-bevel corner (the bevel's face end) instead,
    and some x0-on-tick draws without mismatch on a flank's edge, which they follow to the
    bevel's other corner, or over a bevel, whose line they meet exactly on a tick.  With
    ``friction`` a stream of its own draws ``mu_flank`` (flank and bevel friction, decision
    11), so the other values are those drawn without: a third 0, some on the knife-edge
    ``mu_flank = tan(alpha)`` (the friction angle is the bevel's: a slide turns nothing),
    the rest up to 0.5, all below the wedge (bevel_friction.wedged).
    """
    rng = np.random.default_rng(seed + 9_000)
    rng_mu = np.random.default_rng(seed + 19_000)
    out = []
    for d in draws(seed, n):
        p = d.p
        a = float(rng.uniform(10.0, 70.0)) * DEG
        # the reach is proportional to the depth: per metre of it, from a tiny bevel
        per = bevel.reach(p.replace(chamfer=a, chamfer_depth=1e-6, mu_flank=0.0,
                                    k_t=p.k * p.r ** 2)) / 1e-6
        c_most = min(0.9 * p.h_t, 0.45 * (p.phi - p.Phi_b) * p.r * math.tan(a),
                     0.999 * p.h_t / per)
        over = {'chamfer': a, 'chamfer_depth': float(rng.uniform(0.02, 1.0)) * c_most,
                'mu_flank': 0.0, 'k_t': p.k * p.r ** 2}
        if d.kind == 'corner' and rng.random() < 0.7:
            gap = p.x0 - p.x_s_i
            t_arr = math.sqrt(2.0 * gap * p.m / d.u.F)
            dl = over['chamfer_depth'] / (p.r * math.tan(a))
            corner = p.Phi_b + dl if rng.random() < 0.5 else p.phi - dl
            over['xi0'] = (corner - p.dw0 * t_arr) % p.phi
        pick = rng.random()
        if d.kind == 'x0_on_tick' and pick < 0.3:
            # no mismatch, on a flank's edge: along it to the bevel's flank-end corner
            over['dw0'], over['xi0'] = 0.0, (p.Phi_b if rng.random() < 0.5 else 0.0)
        elif d.kind == 'x0_on_tick' and pick < 0.6:
            # no mismatch, over a bevel: its line met exactly on the tick x0 would have been
            f = float(rng.uniform(0.1, 0.9))
            dl = over['chamfer_depth'] / (p.r * math.tan(a))
            rise = over['chamfer_depth'] * (1.0 - f)           # the line's x above x0
            if p.x_s_i + rise < p.x0:
                over['dw0'], over['x_s_i'] = 0.0, p.x_s_i + rise
                over['xi0'] = p.Phi_b + f * dl if rng.random() < 0.5 else p.phi - f * dl
        pick_mu = rng_mu.random()
        if friction and pick_mu > 1.0 / 3.0:
            mu = math.tan(a) if pick_mu < 0.45 else float(rng_mu.uniform(0.02, 0.5))
            q = p.replace(**over)                   # n.M^-1 (n -+ mu t) > 0: no wedge
            wedge = bevel_friction.mobility(q) / max(abs(bevel_friction.coupling(q)), 1e-300)
            over['mu_flank'] = min(mu if mu < wedge else 0.5 * wedge, 1.0)
        q = p.replace(**over)
        out.append(d._replace(p=q, u=ha.inputs(q, d.u.F, d.u.T_s, d.u.T_g)))
    return out


@pytest.mark.parametrize('seed', range(6))
def test_invariants_over_random_chamfered_engagements(seed):
    # no interpenetration (bevels included), no energy from nowhere, stops hold: at every
    # event and tick end of 500 random chamfered engagements per seed
    bad, met = [], 0
    for d in chamfer_draws(seed, 500):
        problems, trs = run_ticked(d)
        met += any(t.dst == bevel.L5 for t in trs)
        if problems:
            bad.append(f'{problems[0]}  ({d.p})')
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert met > 100                                # the bevel is exercised


@pytest.mark.parametrize('seed', range(400, 404))
def test_step_size_does_not_change_chamfered_transitions(seed):
    bad = stepped_three_ways(chamfer_draws(seed, 250), seed)
    assert not bad, f'{len(bad)} of 250: ' + '\n'.join(bad[:5])


@pytest.mark.parametrize('seed', range(640, 644))
def test_a_step_ending_exactly_on_an_x0_or_bevel_event_takes_it_as_one_shot_does(seed):
    # a knife-edge: ticks of half the one-shot time of a face impact or its end (g1, g8), a
    # bevel met or left (g12, g13) or x0 crossed free (a return to x0 after a bounce, over a
    # bevel or a gap: a stage change), so a tick ends exactly on it, and one step cut there:
    # the same transitions to 1e-9 s and never inside a tooth.  A tick can end where x
    # rounds to x0 with the event a rounding later; the next step must take it at once
    # (g1 over the face, the band over a bevel: automaton.witnesses, bevel.slots), not fly
    # into the tooth
    bad, cuts = cut_on_events(chamfer_draws(seed, 500), (1, 8, bevel.G12, bevel.G13))
    assert not bad, f'{len(bad)} of {cuts}: ' + '\n'.join(bad[:5])
    assert cuts > 1500


def bevel_start(alpha_deg=45.0, depth=0.001, over_bevel=0.5, **over):
    """
    Params (case2.yaml) of a sleeve that reaches x0 at dw = 0 over bevel +1.

    ``over_bevel`` [-] is where across the bevel's width xi'+ lies at x0 (0: the flank's
    edge Phi_b, 1: the face's); the sleeve starts at x0 - 0.1 mm moving at 0.5 m/s.
    """
    p = case_params('case2', chamfer_deg=alpha_deg, chamfer_depth=depth, dw0_rpm=0.0,
                    v_s0=0.5, x_s_i=0.0099, F_act=0.0, **over)
    return p.replace(xi0=p.Phi_b + over_bevel * bevel.width(p))


@pytest.mark.parametrize('alpha', [15.0, 45.0, 70.0])
def test_an_axial_hit_on_the_bevel_is_turned_partly_into_rotation(alpha):
    # the bevel's normal (cos alpha, sin alpha) in (x_s, r xi): the impulse it passes turns
    # the sleeve tooth towards the gap, J_red dw / r against m dv as tan(alpha)
    p = bevel_start(alpha)
    sim = Simulator(p)
    s0 = sim.state
    tr = sim.run(0.002, until_done=False)
    assert [t.guard for t in tr][:2] == [bevel.G12, bevel.G13]     # met, and left
    out = tr[1].state
    assert out.dw < 0.0 and out.v < s0.v
    ratio = (p.J_red * (out.dw - s0.dw) / p.r) / (p.m * (out.v - s0.v))
    assert ratio == pytest.approx(math.tan(alpha * DEG), rel=1e-9)


def test_an_undamped_bevel_hit_keeps_the_energy_a_damped_one_loses_some():
    for d, kept in ((0.0, True), (3e5, False)):
        p = bevel_start(45.0, d=d, d_t=d * 0.0473 ** 2)
        sim = Simulator(p)
        E0 = ha.energy(sim.state, p)
        tr = sim.run(0.002, until_done=False)
        assert [t.guard for t in tr][:2] == [bevel.G12, bevel.G13]
        for t in tr[:2]:
            E = ha.energy(t.state, p)
            assert E <= E0 * (1.0 + 1e-12)
        E1 = ha.energy(tr[1].state, p)
        assert (abs(E1 - E0) <= 1e-9 * E0) == kept


def test_the_face_between_the_bevels_is_still_a_face():
    p = bevel_start(45.0, over_bevel=1.5)          # past the bevel, on the face
    tr = Simulator(p).run(0.002, until_done=False)
    assert tr[0].guard == 1 and tr[0].dst == ha.L2


def test_flat_tips_take_the_flat_path():
    p = case_params('case2')
    assert not bevel.chamfered(p) and p.chamfer == p.chamfer_depth == 0.0
    assert Simulator(p)._osc_b is None


@pytest.mark.parametrize('over,why', [
    ({'chamfer_deg': 30.0}, 'needs both > 0'), ({'chamfer_depth': 0.001}, 'needs both > 0'),
    ({'chamfer_deg': -1.0, 'chamfer_depth': 0.001}, 'out of range'),
    ({'chamfer_deg': 81.0, 'chamfer_depth': 0.001}, 'out of range'),
    ({'chamfer_deg': 45.0, 'chamfer_depth': -0.001}, 'out of range'),
    ({'chamfer_deg': 45.0, 'chamfer_depth': 0.005}, 'must be < h_t'),
    ({'chamfer_deg': 10.0, 'chamfer_depth': 0.004}, 'must leave a face'),
    ({'chamfer_deg': 45.0, 'chamfer_depth': 0.001, 'contact': 'printed'}, 'unilateral'),
    ({'chamfer_deg': 70.0, 'chamfer_depth': 0.001, 'mu_flank': 1.0}, "wedge the bevel with 'm'"),
    ({'chamfer_deg': 45.0, 'chamfer_depth': 0.001, 'k_t': 1e6}, 'k r\\^2'),
    ({'chamfer_deg': 80.0, 'chamfer_depth': 0.001, 'k': 1e11, 'k_t': 1e11 * 0.0473 ** 2,
      'J_g': 1e-7}, 'natural frequency')])
def test_the_bevel_is_validated_in_one_line(over, why):
    with pytest.raises(ParameterError, match=why) as e:
        case_params('case2', **over)
    assert '\n' not in str(e.value)


def test_the_batch_refuses_chamfered_tips():
    p = case_params('case2', chamfer_deg=45.0, chamfer_depth=0.001)
    with pytest.raises(ParameterError, match='scalar engine'):
        batch.run(p, np.zeros(2), p.dw0, p.F_act)


def _ratchet(dw_rpm, samples=4):
    """config/chamfer.yaml at dw0: (engaged fraction, bevel hits per run) over xi0."""
    p = case_params('chamfer', dw0_rpm=dw_rpm)
    engaged = hits = 0
    for j in range(samples):
        sim = Simulator(p.replace(xi0=(j + 0.5) * p.phi / samples))
        tr = sim.run(p.t_end)
        engaged += sim.outcome() == 'engaged'
        hits += sum(t.guard == bevel.G12 for t in tr)
    return engaged / samples, hits / samples


def test_the_shipped_config_ratchets_above_150_rpm_and_engages_below():
    # config/chamfer.yaml and the README: 30 deg bevels 1 mm deep ratchet above 150 rpm
    # (the sweep's 25 rpm steps: engaged at 150, pushed back out through 0.5 s from 175)
    for dw in (50.0, 100.0, 150.0):
        assert _ratchet(dw)[0] == 1.0, dw
    for dw in (175.0, 300.0, 600.0):
        engaged, hits = _ratchet(dw)
        assert engaged == 0.0 and hits >= 5, dw
    # flat tips: the same shift engages at 300 rpm
    p = case_params('chamfer', dw0_rpm=300.0, chamfer_deg=0.0, chamfer_depth=0.0)
    sim = Simulator(p)
    sim.run(p.t_end)
    assert sim.outcome() == 'engaged'


@pytest.mark.parametrize('seed', range(500, 503))
def test_undamped_frictionless_bevels_close_the_energy_balance(seed):
    # no damping, no friction: every contact lets go at zero compression and a switch over a
    # corner keeps the spring's energy (every pair of face, bevel and flank has its line,
    # the face and the flank theirs past the apex of the bevel's region), so E = E0 + W at
    # every event and tick until the lock (g10, which dissipates by design)
    bad, met = undamped_energy_errors(chamfer_draws(seed, 300), bevel.L5)
    assert not bad, f'{len(bad)}: ' + '\n'.join(bad[:5])
    assert met > 50


def test_simulate_dt_out_is_node_stepping_with_bevels():
    # `dogclutch simulate --dt-out 1e-3` steps chamfered tips as sim_node's 1 kHz ticks do
    for d in chamfer_draws(600, 60):
        p = d.p.replace(F_act=d.u.F, T_s=d.u.T_s, T_g=d.u.T_g, t_end=d.ticks * TICK)
        _, ticked = run_ticked(d)
        _, trans, _ = report.simulate(p, dt_out=TICK)
        assert _same(trans, ticked[:len(trans)]), d


def simulate(*args):
    """Run ``dogclutch simulate ARGS`` as a user does; return its CompletedProcess."""
    exe = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
    return subprocess.run([exe, 'simulate', *args], capture_output=True, text=True,
                          timeout=120)


def refusal(tmp_path, old, new):
    """Return the one line ``simulate`` refuses config/chamfer.yaml with ``old`` -> ``new``."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text(open(os.path.join(CONFIG, 'chamfer.yaml')).read().replace(old, new))
    r = simulate('--params', str(bad))
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert 'Traceback' not in r.stderr
    return r.stderr


def test_the_command_line_refuses_a_bad_bevel_in_one_line_and_runs_a_good_one(tmp_path):
    assert 'chamfer_depth' in refusal(tmp_path, 'chamfer_depth: 0.001', 'chamfer_depth: 0.0')
    r = simulate('--params', os.path.join(CONFIG, 'chamfer.yaml'), '--json')
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out['outcome'] == 'not_engaged' and out['time_in_location_s']['l5'] > 0.0
    assert {t['guard'] for t in out['transitions']} >= {bevel.G12, bevel.G13, bevel.G14}


def test_bevel_hits_are_counted_and_reported_on_their_own():
    # config/chamfer.yaml at 300 rpm ratchets on the bevels (g12) without ever reaching a
    # flank (l3): the hits are bevel hits, not side impacts, and every impulse is >= 0
    r = subprocess.run([os.path.join(os.path.dirname(sys.executable), 'dogclutch'), 'simulate',
                        '--params', os.path.join(CONFIG, 'chamfer.yaml'), '--json'],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    tr = s['transitions']
    into_l3 = sum(t['to'] == ha.L3 and t['from'] in (ha.L1, ha.L2) for t in tr)
    g12 = sum(t['guard'] == bevel.G12 for t in tr)
    assert s['time_in_location_s']['l3'] == 0.0 and g12 >= 5
    fig = s['figures']
    assert (s['side_impacts'], fig['side_impacts']) == (into_l3, into_l3) == (0, 0)
    assert s['bevel_impacts'] == fig['bevel_impacts'] == len(fig['bevel_impulses_Nms']) == g12
    assert min(fig['bevel_impulses_Nms']) > 0.0
    assert fig['bevel_impulse_sum_Nms'] == pytest.approx(sum(fig['bevel_impulses_Nms']))
    # a recording's summary counts them the same way (the node's location and guard stream)
    stream = report.StreamSummary()
    for t in tr:
        stream.location(t['t'], t['to'])
        stream.guard(t['t'], t['guard'])
    out = stream.result()
    assert (out['face_impacts'], out['side_impacts'], out['bevel_impacts']) == \
        (s['face_impacts'], 0, g12)
    human = report.human(s, 'chamfer.yaml')
    assert f'side impacts 0, bevel hits {g12}' in human and ', bevel 2.' in human, human


def test_a_side_impulse_is_never_negative_on_either_flank():
    # J_red |dw_in - dw_out| (README): leading (g2) and trailing (g3) flanks alike
    for dw in (300.0, -300.0):
        p = case_params('case2', dw0_rpm=dw)
        sim, trans, _ = report.simulate(p)
        fig = sim.figures
        assert {t.guard for t in trans} >= {2, 3} and fig['side_impacts'] >= 2
        assert min(fig['side_impulses_Nms']) > 0.0, fig['side_impulses_Nms']
