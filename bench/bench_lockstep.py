"""
Benchmark of the lockstep pair: sim_node and the shipped controller_node, as fast as possible.

Run:  bash tools/bench.sh lockstep [--seconds 20]
sim_node (config/default.yaml, lockstep, real_time_factor 0, run until stopped) and
controller_node (lockstep, the file's mode: constant) over DDS; prints one table row: ticks
per wall second (median of the node's 1 s diagnostics windows, first one left out),
lockstep misses, and the CPU % of each process.
"""
import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

import rosutil  # noqa: E402, I100

rosutil.isolate()

from bench_node import cpu_seconds  # noqa: E402, I100
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402, I100
import rclpy  # noqa: E402, I100


def run(seconds, log_dir):
    sim = rosutil.sim_node(log_dir, params='config/default.yaml', lockstep=True,
                           real_time_factor=0.0, start_paused=True, lockstep_timeout=1.0)
    ctl = rosutil.Proc('controller_node', '--ros-args', '--params-file',
                       os.path.join(rosutil.ROOT, 'config/default.yaml'), '-p', 'lockstep:=true',
                       log_dir=log_dir)
    node = rclpy.create_node('bench_lockstep')
    diags = []
    node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)

    def value(m, key):
        return next(kv.value for kv in m.status[0].values if kv.key == key)
    try:
        rosutil.spin_until(node, lambda: diags and value(diags[-1], 'paused') == 'False',
                           proc=sim, timeout=60)
        c0 = {p: cpu_seconds(p.p.pid) for p in (sim, ctl)}
        t0 = time.monotonic()
        end = t0 + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        wall = time.monotonic() - t0
        cpu = {p: (cpu_seconds(p.p.pid) - c0[p]) / wall * 100 for p in (sim, ctl)}
    finally:
        ctl.stop()
        sim.stop()
        node.destroy_node()
    running = [m for m in diags if value(m, 'paused') == 'False'][1:]
    rates = [float(value(m, 'achieved_rate_hz')) for m in running]
    return (f'| {statistics.median(rates):.0f} | {min(rates):.0f} | '
            f'{value(running[-1], "lockstep_misses")} | {cpu[sim]:.0f} | {cpu[ctl]:.0f} |')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=20.0)
    args = ap.parse_args()
    rclpy.init()
    log_dir = os.path.join(HERE, '..', 'out')
    os.makedirs(log_dir, exist_ok=True)
    print('| ticks/s median | ticks/s min | lockstep misses | '
          'sim_node CPU [%] | controller_node CPU [%] |')
    print('|---|---|---|---|---|')
    print(run(args.seconds, log_dir), flush=True)
    rclpy.shutdown()


if __name__ == '__main__':
    main()
