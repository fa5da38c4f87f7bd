"""
Sweep throughput: engagements per second, one worker vs all cores, case-2-like engagements.

Run:  bash tools/bench.sh sweep [--samples 1000]
Case 2 parameters (500 rpm, no face impact at the nominal angle) with xi0 stratified over one
pitch; every engagement is simulated exactly to its outcome.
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
    ap.add_argument('--samples', type=int, default=1000)
    K = ap.parse_args().samples
    p = case_params('case2')
    print('| engagements | workers | wall [s] | engagements/s | time for 10^5 [s] |')
    print('|---|---|---|---|---|')
    for workers in (1, 2):
        dws = [300.0, 400.0, 500.0, 600.0]
        t0 = time.perf_counter()
        sweep.run(p, dws, [150.0], K, workers=workers, progress=False)
        wall = time.perf_counter() - t0
        n = len(dws) * K
        print(f'| {n} | {workers} | {wall:.2f} | {n / wall:,.0f} | {1e5 * wall / n:.0f} |')


if __name__ == '__main__':
    main()
