"""Shift-quality figures (dogclutch_ros.quality), each on a case known by construction."""
import json
import math
import os
import subprocess
import sys

from conftest import case_params, CONFIG
from dogclutch_ros import quality, report
from dogclutch_ros.core import automaton as ha, taper, teeth
from dogclutch_ros.core.simulator import Simulator
import pytest
import rosutil

EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')


def run(p):
    sim, trans, _ = report.simulate(p)
    return sim, trans, sim.figures


def stays(trans, loc):
    """(entry transition, exit transition or None) of each stay in ``loc``."""
    out = []
    for i, tr in enumerate(trans):
        if tr.dst == loc:
            out.append((tr, trans[i + 1] if i + 1 < len(trans) else None))
    return out


def integral(p, entry, exit_, what):
    """Trapezoid integral of F_c (what 0) or T_c (1) over a stay, from the exact state."""
    sim = Simulator(p, entry.state)
    u = ha.inputs(p, p.F_act, p.T_s, p.T_g)
    n = 20000
    h = (exit_.t - entry.t) / n
    vals = [ha.contact_outputs(sim.state, p, u)[what]]
    for i in range(1, n + 1):
        sim.advance(entry.t + i * h - sim.state.t, p.F_act, T_s=p.T_s, T_g=p.T_g)
        if i < n:
            vals.append(ha.contact_outputs(sim.state, p, u)[what])
        else:                    # the exit jump itself: the force just before it
            vals.append(vals[-1])
    return h * (sum(vals) - 0.5 * (vals[0] + vals[-1]))


def test_face_impulse_is_the_contact_force_integral_less_the_actuators():
    p = case_params('case1')
    sim, trans, fig = run(p)
    faces = stays(trans, ha.L2)
    assert fig['face_impacts'] == len(faces) == 3
    entry, exit_ = faces[0]                          # a bounce: 0.19 ms on the face
    J = fig['face_impulses_Ns'][0]
    assert J == pytest.approx(p.m * (entry.state.v - exit_.state.v), rel=1e-12)
    tau = exit_.t - entry.t
    assert J == pytest.approx(integral(p, entry, exit_, 0) - p.F_act * tau, rel=2e-4)
    assert fig['face_impulse_sum_Ns'] == pytest.approx(sum(fig['face_impulses_Ns']))
    # the last one ends at rest on the face and slides into the gap (g6): m v_in
    entry, exit_ = faces[-1]
    assert exit_.guard == 6 and abs(exit_.state.v) < 1e-6
    assert fig['face_impulses_Ns'][-1] == pytest.approx(p.m * entry.state.v, rel=1e-4)


def test_side_impulse_is_the_flank_torque_integral_less_the_shaft_torques():
    p = case_params('case2', T_g=-40.0, T_s=25.0)     # a_rel != 0: the shaft torques' share
    sim, trans, fig = run(p)
    sides = stays(trans, ha.L3)
    assert fig['side_impacts'] == len(sides) >= 2
    a_rel = ha.inputs(p, p.F_act, p.T_s, p.T_g).a_rel
    for k in (0, 1):
        entry, exit_ = sides[k]
        tau = exit_.t - entry.t
        J = abs(integral(p, entry, exit_, 1) - p.J_red * a_rel * tau)
        assert fig['side_impulses_Nms'][k] == pytest.approx(J, rel=2e-4)
        assert fig['side_impulses_Nms'][k] == pytest.approx(
            p.J_red * abs(entry.state.dw - exit_.state.dw), rel=1e-12)


def test_energy_dissipated_by_construction():
    # lossless contacts (no damping, no friction): nothing is dissipated
    p = case_params('case1', d=0.0, d_t=0.0, mu=0.0, t_end=0.3)
    _, trans, fig = run(p)
    assert fig['face_impacts'] >= 1 and fig['side_impacts'] >= 1
    assert abs(fig['energy_dissipated_J']) < 1e-9
    # one damped bounce without friction, stopped in the flight after it: the sleeve's
    # kinetic energy lost at the face, 1/2 m (v_in^2 - v_out^2) (x_s is x0 at both jumps)
    p = case_params('case1', mu=0.0, t_end=0.03)
    _, trans, fig = run(p)
    (entry, exit_), = stays(trans, ha.L2)
    D = 0.5 * p.m * (entry.state.v ** 2 - exit_.state.v ** 2)
    assert fig['energy_dissipated_J'] == pytest.approx(D, rel=1e-9)
    # the whole engagement: the inputs' work less the energy gained, from the end states
    p = case_params('case2', T_g=-40.0)
    sim, _, fig = run(p)
    s0 = ha.initial_state(p)
    th_s0, _, th_g0, _ = ha.sleeve_gear(s0, p)
    th_s, _, th_g, _ = ha.sleeve_gear(sim.state, p)
    W = p.F_act * (sim.state.x - s0.x) + p.T_g * (th_g - th_g0) + p.T_s * (th_s - th_s0)
    # the figures end with the tick (as a recording), the state here at g10: in l4 nothing
    # is dissipated, so the balance over the shorter run is the same
    assert fig['energy_dissipated_J'] == pytest.approx(
        W - (ha.energy(sim.state, p) - ha.energy(s0, p)), rel=1e-9)


def test_later_peaks_leave_out_the_first_impact():
    p = case_params('case1')
    _, trans, fig = run(p)
    faces = stays(trans, ha.L2)
    # d^2/m > k: a face contact's force is largest at contact, d v_in
    assert p.d ** 2 / p.m > p.k
    assert fig['peak_face_force_later_N'] == pytest.approx(
        max(p.d * e.state.v for e, _ in faces[1:]), rel=1e-9)
    assert fig['peak_face_force_later_N'] < 0.2 * p.d * faces[0][0].state.v
    sides = stays(trans, ha.L3)
    peaks = []
    for entry, exit_ in sides:                       # each stay on its own
        s = Simulator(p, entry.state)
        s.advance(exit_.t - entry.t, p.F_act, stop_when_done=True)
        peaks.append(s.tally.peak_side_torque)
    assert fig['peak_side_torque_later_Nm'] == pytest.approx(max(peaks[1:]), rel=1e-9)
    assert peaks[0] > max(peaks[1:])
    p = case_params('case2', dw0_rpm=0.0, xi0_deg=2.0)       # straight into the gap
    fig = run(p)[2]
    assert (fig['face_impacts'], fig['side_impacts']) == (0, 0)
    assert fig['peak_face_force_later_N'] == fig['peak_side_torque_later_Nm'] == 0.0


def test_phase_times():
    p = case_params('case2')
    sim, trans, fig = run(p)
    t_x0 = math.sqrt(2.0 * (p.x0 - p.x_s_i) * p.m / p.F_act)     # from rest, F / m
    assert fig['t_travel_s'] == pytest.approx(t_x0, rel=1e-12)
    first_side = next(tr.t for tr in trans if tr.dst == ha.L3)
    assert fig['t_overlap_s'] == pytest.approx(first_side - t_x0, rel=1e-9)
    assert fig['t_rattle_s'] == pytest.approx(trans[-1].t - first_side, rel=1e-12)
    assert fig['t_face_s'] == 0.0
    t_last = math.ceil(trans[-1].t / quality.TICK) * quality.TICK       # end of its tick
    assert fig['t_engaged_s'] == pytest.approx(t_last - trans[-1].t, abs=1e-12)
    p = case_params('case1')
    sim, trans, fig = run(p)
    assert fig['t_face_s'] == pytest.approx(sim.tally.time_in[2], rel=1e-12)
    total = sum(fig[f't_{ph}_s'] for ph in quality.PHASES)
    assert total == pytest.approx(math.ceil(sim.state.t / quality.TICK) * quality.TICK)
    # the flights between the face bounces are travel, the flight into the gap overlap
    g6 = next(tr.t for tr in trans if tr.guard == 6)
    g2 = next(tr.t for tr in trans if tr.dst == ha.L3)
    assert fig['t_overlap_s'] == pytest.approx(g2 - g6, rel=1e-9)
    assert fig['t_travel_s'] == pytest.approx(sim.tally.time_in[1] - fig['t_overlap_s']
                                              - (fig['t_rattle_s'] - sim.tally.time_in[3]))


def test_jerk_is_the_second_difference_of_the_gear_speed_at_the_ticks():
    p = case_params('case1', t_end=0.02, T_g=-30.0)       # before the face: omega_g linear
    assert run(p)[2]['jerk_peak_rad_s3'] < 1e-6
    p = case_params('case2')
    sim, trans, fig = run(p)
    rows = report.simulate(p, dt_out=quality.TICK)[2]
    ticks = [r for r in rows if abs(r[0] / quality.TICK - round(r[0] / quality.TICK)) < 1e-9
             and r[0] > 0 and r[12] != ha.L4]
    seen = set()
    w = [r[6] for r in ticks if not (round(r[0] * 1e6) in seen or seen.add(round(r[0] * 1e6)))]
    j = [(w[i + 1] - 2 * w[i] + w[i - 1]) / quality.TICK ** 2 for i in range(1, len(w) - 1)]
    assert fig['jerk_peak_rad_s3'] == pytest.approx(max(abs(x) for x in j), rel=1e-6)
    assert fig['jerk_peak_rad_s3'] > 1e6


def test_simulate_json_and_figures_csv(tmp_path):
    out = tmp_path / 'fig.csv'
    r = subprocess.run([EXE, 'simulate', '--params', os.path.join(CONFIG, 'case1.yaml'),
                        '--json', '--figures-csv', str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    fig = json.loads(r.stdout)['figures']
    assert list(fig) == list(quality.FIELDS + quality.LISTS)
    head, row = out.read_text().splitlines()
    assert head.split(',') == list(quality.FIELDS + quality.LISTS)
    assert float(row.split(',')[quality.FIELDS.index('energy_dissipated_J')]) == \
        pytest.approx(fig['energy_dissipated_J'])


def close(a, b, key):
    if key.startswith('t_'):                 # a recording stores times to the nanosecond
        return abs(a - b) <= 5e-9
    if 'impulse' in key:                     # speeds carried over times to the nanosecond
        return a == pytest.approx(b, rel=1e-6, abs=1e-6)
    return a == pytest.approx(b, rel=1e-6, abs=1e-9)


def test_replay_of_a_sim_node_bag_gives_the_figures_of_simulate(tmp_path):
    rosutil.isolate()
    for case in ('case2', 'case1'):
        bag = tmp_path / case
        proc = rosutil.sim_node(str(tmp_path), params=f'config/{case}.yaml', idle_force=150.0,
                                record=str(bag), exit_on_engaged=True, real_time_factor=0.0)
        assert proc.wait(120) == 0, proc.output()
        proc.stop()
        cfg = os.path.join(CONFIG, f'{case}.yaml')
        sim = json.loads(subprocess.run([EXE, 'simulate', '--params', cfg, '--json'],
                                        capture_output=True, text=True).stdout)['figures']
        png = tmp_path / f'{case}.png'
        r = subprocess.run([EXE, 'replay', str(bag), '--json', '--params', cfg, '--plot',
                            str(png)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        rep = json.loads(r.stdout)['figures']
        assert png.read_bytes()[:4] == b'\x89PNG'
        for key in quality.FIELDS:
            assert close(rep[key], sim[key], key), (case, key, rep[key], sim[key])
        for key in quality.LISTS:
            assert len(rep[key]) == len(sim[key])
            for a, b in zip(rep[key], sim[key]):
                assert close(a, b, key), (case, key, rep[key], sim[key])
        # case 1: the second face contact ends, and the third begins, within one tick (a
        # flight of 0.47 ms, no tick next to them): the flight time gives their speeds
        assert None not in rep['face_impulses_Ns'] + rep['side_impulses_Nms']
        # the recorded force history offline: the same run, tick for tick
        forced = json.loads(subprocess.run([EXE, 'simulate', '--params', cfg, '--force-from',
                                            str(bag), '--json'], capture_output=True,
                                           text=True).stdout)['figures']
        for key in quality.FIELDS:
            if rep[key] is not None:
                assert close(rep[key], forced[key], key), (case, key, rep[key], forced[key])
        bare = json.loads(subprocess.run([EXE, 'replay', str(bag), '--json'],
                                         capture_output=True, text=True).stdout)['figures']
        assert bare['energy_dissipated_J'] is None and set(bare['side_impulses_Nms']) <= {None}
        assert bare['jerk_peak_rad_s3'] == rep['jerk_peak_rad_s3']
        assert bare['t_face_s'] == rep['t_face_s']


def test_a_tapered_flank_is_a_side_contact_across_its_root():
    # back-tapered flanks (decision 10): a flank met short of the root is l6, and its stay
    # goes on across the root (g15, l6 <-> l3 <-> l7), so the rattle starts at the first
    # l6 and one side impulse covers the whole stay
    p = case_params('case2', back_taper_deg=3.0)
    sim, trans, fig = run(p)
    t_x0 = math.sqrt(2.0 * (p.x0 - p.x_s_i) * p.m / p.F_act)
    first_side = next(tr.t for tr in trans if tr.dst == taper.L6)
    assert fig['t_overlap_s'] == pytest.approx(first_side - t_x0, rel=1e-9)
    assert fig['t_rattle_s'] == pytest.approx(trans[-1].t - first_side, rel=1e-12)
    # pulled at the root against the torque: one contact from the flank met to the hold
    p = case_params('case2', back_taper_deg=5.0, T_s=-500.0, T_g=0.0, v_s0=0.0)
    x = p.x_f - 1e-3
    s0 = ha.State(0.0, x, 0.0, p.Phi_b + teeth.flank_offset(p, x) - 1e-4, 0.0, 0.0, 0.0)
    T = p.J_red * abs(ha.inputs(p, 0.0, p.T_s).a_rel)
    F = -0.95 * teeth.pull_in(p, T)
    sim = quality.SegmentSimulator(p, s0)
    figures = quality.ShiftQuality(p, quality.sample_of(s0, p))
    trans = []
    for _ in range(100):
        trans += quality.advance(sim, figures, quality.TICK, F, p.T_s, p.T_g, True)
    fig = figures.result()
    entries = [tr for tr in trans if ha.impacts(tr.src, tr.dst, tr.guard).side]
    assert any(tr.guard == taper.G15 for tr in trans) and sim.state.loc == taper.L7
    assert fig['side_impacts'] == len(entries)
    assert fig['side_impulses_Nms'][-1] == pytest.approx(
        p.J_red * abs(entries[-1].state.dw - sim.state.dw), rel=1e-12)
