"""
Benchmark of the core: real-time factor of the paper's cases and cost of one 1 ms step.

Run:  .venv/bin/python bench/bench_core.py    (prints two tables; single thread)
"""
import os
import statistics
import sys
import time

from dogclutch_ros.core import from_values, load_file, Simulator
from dogclutch_ros.core.automaton import L1, L2, L3, L4

CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'config')


def params(name, **over):
    v = load_file(os.path.join(CONFIG, name + '.yaml'))
    v.update(over)
    return from_values(v)


def case_table(repeat):
    print('| case | contact | simulated [s] | wall [ms] | real-time factor | transitions |')
    print('|---|---|---|---|---|---|')
    for name in ('case1', 'case2', 'case3'):
        for law in ('unilateral', 'printed'):
            p = params(name, contact=law)
            best = float('inf')
            for _ in range(repeat):
                sim = Simulator(p)
                t0 = time.perf_counter()
                tr = sim.run(p.t_end)
                best = min(best, time.perf_counter() - t0)
            print(f'| {name} | {law} | {sim.state.t:.4f} | {best * 1e3:.2f} | '
                  f'{sim.state.t / best:,.0f} | {len(tr)} |')


def snapshots():
    """States in each location, taken where the node would step them."""
    out = {}
    pull = {'F_act': -700.0}          # beyond the pull-out force of back_taper.yaml: sliding
    flat = {'chamfer_deg': 0.0, 'chamfer_depth': 0.0}
    for name, t, what, over in (
            ('case1', 0.010, 'l1 free flight', {}),
            ('case1', 0.02830, 'l2 face impact (transient)', {}),
            ('case1', 0.080, 'l2 resting on the face', {}),
            ('case2', 0.02985, 'l3 side impact', {}),
            ('case1', 0.40, 'l4 engaged', {}),
            # inclined contacts (issue 14): the engaged sleeve held, and sliding out, on
            # flat flanks with friction and on back-tapered ones
            ('back_taper', 0.010, 'l4 held under 200 N m, flat flanks', {'back_taper_deg': 0.0}),
            ('back_taper', 0.010, 'l4 held under 200 N m, back-taper 3 deg', {}),
            ('back_taper', 0.010, 'l4 sliding out, flat flanks', {'back_taper_deg': 0.0, **pull}),
            ('back_taper', 0.010, 'l4 sliding out, back-taper 3 deg', pull),
            # back-tapered flanks in side impacts (issue 14): the inclined flank contact l6
            ('case2', 0.0297, 'l1 -> l3 -> l1 side impact in the step, flat flanks', {}),
            ('case2', 0.0297, 'l1 -> l6 -> l1 side impact in the step, back-taper 3 deg',
             {'back_taper_deg': 3.0}),
            # chamfered tips (issue 14): the inclined bevel contact l5 and the lines it arms
            ('chamfer', 0.015, 'l2 resting on a chamfered face', {}),
            ('chamfer', 0.015, 'l2 resting on the same face, flat tips', flat),
            ('chamfer', 0.0052, 'l5 bevel hit (l1 -> l5 -> l1 in the step)', {}),
            ('chamfer', 0.0052, 'l5 bevel hit with friction on the bevel (mu_flank 0.1)',
             {'mu_flank': 0.1}),
            ('chamfer', 0.00555, 'l1 thrown back from a bevel onto the back stop', {})):
        p = params(name, **over)
        sim = Simulator(p)
        sim.advance(t, p.F_act, T_s=p.T_s, T_g=p.T_g)
        out[what] = (p, sim.state)
    return out


def step_table(n):
    print('| location | 1 ms step median [us] | p99 [us] | max [us] |')
    print('|---|---|---|---|')
    for what, (p, s) in snapshots().items():
        assert s.loc in (L1, L2, L3, L4)
        ts = []
        for _ in range(n):
            sim = Simulator(p, state=s)
            t0 = time.perf_counter()
            sim.advance(1e-3, p.F_act, T_s=p.T_s, T_g=p.T_g)
            ts.append(time.perf_counter() - t0)
        ts.sort()
        print(f'| {what} | {statistics.median(ts) * 1e6:.1f} | '
              f'{ts[int(0.99 * n)] * 1e6:.1f} | {ts[-1] * 1e6:.1f} |')


if __name__ == '__main__':
    quick = '--quick' in sys.argv
    case_table(3 if quick else 20)
    print()
    step_table(200 if quick else 5000)
