"""
Constant vs synchronized push: face impacts over a spread of initial relative angles.

Run:  bash tools/bench.sh control [--runs 24]
Each run is the controller's force law in closed loop with the plant (offline, one command
per 1 ms tick, as the two nodes run), case-1 parameters at several mismatch speeds, xi0
spread evenly over one pitch.
"""
import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))

from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402
from dogclutch_ros.core.control import closed_loop, ForceLaw  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--runs', type=int, default=24)
    n = ap.parse_args().runs
    print('| dw0 [rpm] | mode | runs with a face impact | engaged | median time to engage [s] |')
    print('|---|---|---|---|---|')
    for dw in (20.0, 50.0, 200.0, 500.0):
        for mode in ('constant', 'synchronized'):
            hit, times = 0, []
            for i in range(n):
                p = case_params('case1', dw0_rpm=dw, xi0_deg=36.0 * i / n, t_end=2.0)
                sim = Simulator(p)
                plant = {'x0': p.x0, 'x_fed': p.x_fed, 'Phi_b': p.Phi_b, 'phi': p.phi,
                         'm': p.m}
                closed_loop(sim, ForceLaw(mode, F=150.0, plant=plant, latency=0.0), 2.0)
                hit += sim.tally.face_impacts > 0
                if sim.outcome() == 'engaged':
                    times.append(sim.state.t)
            med = f'{statistics.median(times):.3f}' if times else '-'
            print(f'| {dw:g} | {mode} | {hit} / {n} | {len(times)} / {n} | {med} |')


if __name__ == '__main__':
    main()
