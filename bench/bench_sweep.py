"""
Sweep throughput: engagements per second, scalar loop vs batch, on 1 and 2 cores.

Run:  bash tools/bench.sh sweep [--samples 25000] [--scalar-samples 1000]
Case-2-like engagements (case 2 parameters, 150 N, dw0 300-600 rpm) with xi0 stratified over
one pitch; every engagement is simulated exactly to its outcome (no shift-quality figures:
those are a tick-by-tick run of each).  The batch runs a sweep of 4 x 25000 = 10^5
engagements; the scalar loop, 40 times slower, a smaller one.  The last column is what 10^5
such engagements take.
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))

from conftest import case_params  # noqa: E402
from dogclutch_ros import sweep  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--samples', type=int, default=25000,
                    help='engagements per grid point, batch')
    ap.add_argument('--scalar-samples', type=int, default=1000,
                    help='engagements per grid point, scalar loop')
    args = ap.parse_args()
    p = case_params('case2')
    dws = [300.0, 400.0, 500.0, 600.0]
    axes = [sweep.Axis('dw0_rpm', tuple(dws)), sweep.Axis('F_act', (150.0,))]
    print(f'case-2-like engagements, {os.cpu_count()} cores')
    print('| engine | workers | engagements | wall [s] | engagements/s | time for 10^5 [s] |')
    print('|---|---|---|---|---|---|')
    for engine, K in (('scalar', args.scalar_samples), ('batch', args.samples)):
        n = len(dws) * K
        for workers in (1, 2):
            t0 = time.perf_counter()
            sweep.run(p, axes, K, workers=workers, progress=False, engine=engine, figures=False)
            wall = time.perf_counter() - t0
            print(f'| {engine} | {workers} | {n} | {wall:.2f} | {n / wall:,.0f} | '
                  f'{1e5 * wall / n:.0f} |', flush=True)


if __name__ == '__main__':
    main()
