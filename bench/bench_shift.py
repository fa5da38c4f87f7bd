"""
Shift strategies against the naive one (a constant push): impacts, blocked shifts, time.

Run:  bash tools/bench.sh shift [--runs 24] [--t-g 0 -0.5]
Each run is a law in closed loop with the plant (core.control.closed_loop: one command per
1 ms tick, as controller_node answers sim_node in lockstep), on config/default.yaml with
xi0 spread evenly over one pitch, at several mismatch speeds dw0 and gear-side loads T_g.
The shift laws use their default parameters (core.control.SHIFT_SPECS: F 150 N,
max_torque 1000 N m, sync_dw_rpm 20).  A second table runs full_shift out of an engaged
start (config/default.yaml without flank friction, config/realistic.yaml with mu_flank 0.1)
under load and gives each phase's time.
"""
import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))

from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402
from dogclutch_ros.core.control import (closed_loop, ForceLaw, plant_of,  # noqa: E402
                                        ShiftLaw)

STRATEGIES = ('constant', 'synchronized', 'speed_sync', 'recover', 'full_shift')
T_END = 2.0        # s: a shift not engaged by then counts as not engaged


def law_of(mode, p):
    if mode in ('constant', 'synchronized'):
        return ForceLaw(mode, F=150.0, plant=plant_of(p), latency=0.0)
    return ShiftLaw(mode, plant_of(p))


def one(mode, p):
    """Return ``(outcome, face impacts, side impacts, time [s], law)`` of one shift."""
    sim = Simulator(p)
    law = law_of(mode, p)
    closed_loop(sim, law, T_END)
    return sim.outcome(), sim.tally.face_impacts, sim.tally.side_impacts, sim.state.t, law


def med(xs):
    return f'{statistics.median(xs):.3f}' if xs else '-'


def strategies(n, loads, dws):
    print('| T_g [N m] | dw0 [rpm] | strategy | engaged | blocked | runs with a face impact '
          '| face impacts | side impacts | median / max shift time [s] |')
    print('|---|---|---|---|---|---|---|---|---|')
    for T_g in loads:
        for dw in dws:
            for mode in STRATEGIES:
                eng = blk = hit = faces = sides = 0
                times = []
                for i in range(n):
                    p = case_params('default', dw0_rpm=dw, xi0_deg=36.0 * i / n, T_g=T_g,
                                    t_end=T_END)
                    out, f, s, t, _ = one(mode, p)
                    eng += out == 'engaged'
                    blk += out == 'blocked'
                    hit += f > 0
                    faces += f
                    sides += s
                    if out == 'engaged':
                        times.append(t)
                worst = f'{max(times):.3f}' if times else '-'
                name = 'full_shift (neutral start)' if mode == 'full_shift' else mode
                print(f'| {T_g:g} | {dw:g} | {name} | {eng} / {n} | {blk} | {hit} | {faces} | '
                      f'{sides} | {med(times)} / {worst} |')


def full_shift(n):
    print()
    print('full_shift out of an engaged start (start_engaged; config/default.yaml: no flank '
          'friction, realistic.yaml: mu_flank 0.1), xi0 over one pitch: median phase time [ms]')
    print()
    names = ('unload', 'pull_out', 'neutral', 'sync', 'push', 'land', 'reload')
    print('| file | T_s drive, T_g load [N m] | engaged | face / side impacts | '
          + ' | '.join(names) + ' | total |')
    print('|---|---|---|---|' + '---|' * (len(names) + 1))
    for name, T_s, T_g in (('default', 0.0, 0.0), ('default', 20.0, -2.0),
                           ('realistic', 20.0, -2.0), ('realistic', 500.0, -50.0)):
        eng, imp, per = 0, 0, {k: [] for k in names + ('total',)}
        for i in range(n):
            p = case_params(name, start_engaged=True, T_s=T_s, T_g=T_g,
                            xi0_deg=36.0 * i / n, t_end=T_END)
            out, f, s, t, law = one('full_shift', p)
            eng += out == 'engaged' and law.done(4)
            imp += f + s
            for k, v in law.phase_times().items():
                per[k].append(v * 1e3)
            per['total'].append(t * 1e3)
        cells = ' | '.join(f'{statistics.median(per[k]):.1f}' if per[k] else '-'
                           for k in names + ('total',))
        print(f'| {name} | {T_s:g}, {T_g:g} | {eng} / {n} | {imp} | {cells} |')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--runs', type=int, default=24, help='xi0 values over one pitch')
    ap.add_argument('--t-g', type=float, nargs='+', default=[0.0, -0.5],
                    help='gear-side loads T_g [N m] (negative: drag on a positive dw)')
    ap.add_argument('--dw-rpm', type=float, nargs='+', default=[0.0, 5.0, 50.0, 500.0])
    a = ap.parse_args()
    t0 = time.perf_counter()
    strategies(a.runs, a.t_g, a.dw_rpm)
    full_shift(a.runs)
    print(f'\n({time.perf_counter() - t0:.0f} s)')


if __name__ == '__main__':
    main()
