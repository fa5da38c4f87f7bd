"""
Fit throughput: how long `dogclutch fit` takes for 10 bags.

Run:  bash tools/bench.sh fit [--bags 10] [--case case2]
Writes that many synthetic rig bags of a paper case (fitcases.T_END long, noise seeds 0..n-1),
then fits k, d, mu, d_t, J_s together from 10 % off the truth (one xi0 and dw0 per bag).
Every model run replays every bag through the scalar Simulator, tick by tick.
"""
import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))

from conftest import case_params  # noqa: E402
from dogclutch_ros import fit  # noqa: E402
from dogclutch_ros.rig import write_synthetic  # noqa: E402
from fitcases import FREE, start_params, T_END  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--bags', type=int, default=10)
    ap.add_argument('--case', default='case2')
    args = ap.parse_args()
    p = case_params(args.case)
    with tempfile.TemporaryDirectory() as d:
        paths = [write_synthetic(os.path.join(d, f'b{i}'), p, T_END[args.case], seed=i)
                 for i in range(args.bags)]
        load0 = os.getloadavg()[0]
        t0, c0 = time.perf_counter(), time.process_time()
        r = fit.fit(start_params(p), list(FREE), paths, xi0_grid=0, progress=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        load1 = os.getloadavg()[0]
    runs = r['model_runs']
    print(f'{args.case}, {args.bags} bags of {T_END[args.case]:g} s, free {",".join(FREE)}, '
          f'{os.cpu_count()} cores, load average {load0:.1f} before, {load1:.1f} after')
    print('| bags | residuals | unknowns | model runs | wall [s] | CPU [s] | per bag-run [ms] |')
    print('|---|---|---|---|---|---|---|')
    print(f'| {args.bags} | {r["residuals"]} | {r["unknowns"]} | {runs} | {wall:.1f} | '
          f'{cpu:.1f} | {1e3 * cpu / (runs * args.bags):.1f} |')
    for n, v in r['free'].items():
        lo, hi = v['ci95']
        print(f'  {n}: {v["value"]:.5g} (truth {getattr(p, n):.5g}) [{lo:.4g}, {hi:.4g}]'
              f'{"" if v["identifiable"] else "  not identifiable"}')


if __name__ == '__main__':
    main()
