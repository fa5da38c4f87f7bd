"""
The machine's own share of sim_node's overrun counts: fixed Python work on a tick cadence.

Run:  bash tools/bench.sh stall [--seconds 60] [--rates 1000,2000,5000] [--work-us 140,140,100]

Each period it sleeps to the next deadline, as sim_node's loop does out of lockstep, then
runs a pure-Python workload calibrated to ``--work-us`` of CPU (about the CPU of sim_node's
tick thread a tick; calibrated warm, it runs somewhat longer after a sleep) and counts, as
sim_node's diagnostics count its ticks, the periods whose work took longer than the
period: in wall time (overruns) and in thread CPU time too (CPU overruns).  No ROS, no
model, no allocation: a workload that cannot be slower by itself, so what it counts is
what the machine (the hypervisor, the kernel, other tenants) does to a tick.  The first
rate runs ``--seconds``, the others at most 15 s, as in ``bench.sh node``.  Steal is the
kernel's count (/proc/stat) over the run.
"""
import argparse
import math
import os
import statistics
import time


def work(n):
    """Spin ``n`` rounds of float arithmetic (no allocation that outlives a round)."""
    s = 0.0
    for i in range(n):
        s += math.sin(i * 1e-3)
    return s


def calibrate(us):
    """Return the rounds of :func:`work` that take ``us`` [us] of thread CPU (median of 21)."""
    n = 1000
    times = []
    for _ in range(21):
        c0 = time.thread_time()
        work(n)
        times.append(time.thread_time() - c0)
    return max(1, round(n * us * 1e-6 / statistics.median(times)))


def steal_s():
    """Steal time [s] of all CPUs so far (the eighth figure of /proc/stat's cpu line)."""
    with open('/proc/stat') as f:
        return int(f.readline().split()[8]) / os.sysconf('SC_CLK_TCK')


def run(rate, seconds, us):
    period, n = 1.0 / rate, calibrate(us)
    cpu, wall = [], []
    overruns = cpu_overruns = late = 0
    s0 = steal_s()
    end = anchor = time.monotonic()
    end += seconds
    k = 0
    while time.monotonic() < end:
        k += 1
        due = anchor + k * period
        now = time.monotonic()
        if due > now:
            time.sleep(due - now)
        elif now - due > period:                   # started more than a period late
            late += 1
            anchor, k = now, 0                     # from now on: no burst to catch up
        c0, w0 = time.thread_time(), time.perf_counter()
        work(n)
        c, w = time.thread_time() - c0, time.perf_counter() - w0
        cpu.append(c)
        wall.append(w)
        if w > period:
            overruns += 1
            if c > period:
                cpu_overruns += 1
    cpu.sort()
    return (f'{us} | {len(cpu)} | {statistics.median(cpu) * 1e6:.0f} | '
            f'{cpu[int(0.99 * len(cpu))] * 1e6:.0f} | {cpu[-1] * 1e3:.3f} | {max(wall) * 1e3:.3f}'
            f' | {overruns} | {cpu_overruns} | {late} | {steal_s() - s0:.2f} |')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--rates', default='1000,2000,5000')
    ap.add_argument('--work-us', default='140,140,100',
                    help='CPU [us] of the work a period, one per rate (the last repeats)')
    args = ap.parse_args()
    rates = [int(r) for r in args.rates.split(',')]
    us = [int(u) for u in args.work_us.split(',')]
    print('| rate_hz | work [us] | periods | CPU median [us] | p99 [us] | CPU max [ms] | '
          'wall max [ms] | overruns | CPU overruns | late | steal [s] |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for k, rate in enumerate(rates):
        secs = args.seconds if k == 0 else min(args.seconds, 15.0)
        print(f'| {rate} | ' + run(rate, secs, us[min(k, len(us) - 1)]), flush=True)


if __name__ == '__main__':
    main()
