"""
Every controller mode against the naive one (a constant push) on the paper's case 1.

Run:  bash tools/bench.sh control [--runs 24]
Each run is the controller's law in closed loop with the plant (offline, one command per
1 ms tick, as the two nodes run in lockstep), case-1 parameters at several mismatch speeds,
xi0 spread evenly over one pitch; the shift laws at their defaults (SHIFT_SPECS).
"""
import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))

from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402
from dogclutch_ros.core.control import (closed_loop, ForceLaw, plant_of,  # noqa: E402
                                        ShiftLaw)

MODES = ('constant', 'synchronized', 'speed_sync', 'recover', 'full_shift')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--runs', type=int, default=24)
    n = ap.parse_args().runs
    print('| dw0 [rpm] | mode | runs with a face impact | side impacts | engaged | '
          'median time to engage [s] |')
    print('|---|---|---|---|---|---|')
    for dw in (20.0, 50.0, 200.0, 500.0):
        for mode in MODES:
            hit, side, times = 0, 0, []
            for i in range(n):
                p = case_params('case1', dw0_rpm=dw, xi0_deg=36.0 * i / n, t_end=2.0)
                sim = Simulator(p)
                law = ShiftLaw(mode, plant_of(p)) if mode in MODES[2:] else \
                    ForceLaw(mode, F=150.0, plant=plant_of(p), latency=0.0)
                closed_loop(sim, law, 2.0)
                hit += sim.tally.face_impacts > 0
                side += sim.tally.side_impacts
                if sim.outcome() == 'engaged':
                    times.append(sim.state.t)
            med = f'{statistics.median(times):.3f}' if times else '-'
            name = 'full_shift (neutral start)' if mode == 'full_shift' else mode
            print(f'| {dw:g} | {name} | {hit} / {n} | {side} | {len(times)} / {n} | {med} |')


if __name__ == '__main__':
    main()
