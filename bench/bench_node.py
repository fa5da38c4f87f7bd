"""
Benchmark of sim_node in real time over DDS, with a controller commanding it at 1 kHz.

Run:  bash tools/bench.sh node [--seconds 60] [--rates 1000,2000,4000]
Prints one table row per rate: achieved rate (seen by the subscriber, and the node's own
from its diagnostics: a starved subscriber drops states), tick period median/p99/max (seen
by the subscriber), overruns (a tick's work longer than its period in wall time), CPU
overruns (of those, the ticks whose thread CPU time was longer too: the rest were
preempted), late ticks (started more than a period late, caught up) and worst tick (from
the node's diagnostics), CPU % of the node process and its CPU time per tick, and
command-to-state latency median/p99 (a command's send time to the first state whose effort
carries that command's unique value).

``--fifo`` also runs each rate under ``chrt -f 50`` (every thread of the process SCHED_FIFO),
``--priority N`` with sim_node's ``realtime_priority:=N`` (its tick thread only).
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

import rclpy  # noqa: E402, I100
from rclpy.clock import Clock, ClockType  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402, I100

from dogclutch_ros.interface import I_AXIAL, JOINT_STATES  # noqa: E402, I100


def cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def run(rate, seconds, log_dir, prefix=(), priority=0):
    proc = rosutil.sim_node(log_dir, rate_hz=float(rate), idle_force=150.0, t_end=0.0,
                            command_timeout=1.0, max_force=5000.0, prefix=prefix,
                            realtime_priority=priority)
    node = rclpy.create_node('bench_controller')
    sent, arrivals, lat = {}, [], []
    pub = node.create_publisher(Float64, 'actuator_force', 10)

    def on_state(m):
        now = time.perf_counter()
        arrivals.append(now)
        t = sent.pop(round(m.effort[I_AXIAL], 6), None)
        if t is not None:
            lat.append(now - t)
    node.create_subscription(JointState, JOINT_STATES.name, on_state, 100)
    i = [0]

    def command():
        i[0] += 1
        F = round(150.0 + i[0] * 1e-6, 6)
        sent[F] = time.perf_counter()
        pub.publish(Float64(data=F))
    rosutil.spin_until(node, lambda: pub.get_subscription_count() > 0 and arrivals,
                       proc=proc, timeout=30)
    node.create_timer(1e-3, command, clock=Clock(clock_type=ClockType.STEADY_TIME))
    diags = []
    from diagnostic_msgs.msg import DiagnosticArray
    node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    arrivals.clear()
    c0, t0 = cpu_seconds(proc.p.pid), time.monotonic()
    end = t0 + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    wall = time.monotonic() - t0
    cpu = (cpu_seconds(proc.p.pid) - c0) / wall * 100

    def diag(key):
        return [kv.value for m in diags for kv in m.status[0].values if kv.key == key]

    def grown(key):                 # '-' from a node without the key (an older commit)
        return int(diag(key)[-1]) - int(diag(key)[0]) if diag(key) else '-'
    overruns, cpu_overruns = grown('tick_overruns'), grown('tick_cpu_overruns')
    late = grown('late_ticks')
    worst = max(float(v) for v in diag('worst_tick_ms'))
    node_rate = statistics.mean(float(v) for v in diag('achieved_rate_hz')[1:])
    proc.stop()
    node.destroy_node()
    periods = [(b - a) * 1e3 for a, b in zip(arrivals, arrivals[1:])]
    return (f'{len(arrivals) / wall:.1f} | {node_rate:.1f} | {statistics.median(periods):.3f} | '
            f'{pct(periods, 0.99):.3f} | {max(periods):.3f} | {overruns} | {cpu_overruns} | '
            f'{late} | {worst:.3f} | {cpu:.0f} | {cpu / 100 / node_rate * 1e6:.0f} | '
            f'{statistics.median(lat) * 1e3:.3f} | {pct(lat, 0.99) * 1e3:.3f} |')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--rates', default='1000,2000,4000')
    ap.add_argument('--fifo', action='store_true',
                    help='also run each rate under chrt -f 50 (SCHED_FIFO)')
    ap.add_argument('--priority', type=int, default=0,
                    help="also run each rate with sim_node's realtime_priority:=N")
    args = ap.parse_args()
    scheds = [('normal', (), 0)]
    if args.fifo:
        scheds.append(('fifo', ('chrt', '-f', '50'), 0))
    if args.priority:
        scheds.append((f'prio {args.priority}', (), args.priority))
    rclpy.init()
    log_dir = os.path.join(HERE, '..', 'out')
    os.makedirs(log_dir, exist_ok=True)
    print('| rate_hz | sched | achieved [Hz] | node [Hz] | period median [ms] | p99 [ms] | '
          'max [ms] | overruns | CPU overruns | late ticks | worst tick [ms] | node CPU [%] | '
          'CPU per tick [us] | cmd->state median [ms] | p99 [ms] |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    for k, rate in enumerate(int(r) for r in args.rates.split(',')):
        secs = args.seconds if k == 0 else min(args.seconds, 15.0)
        for name, prefix, priority in scheds:
            print(f'| {rate} | {name} | ' + run(rate, secs, log_dir, prefix, priority),
                  flush=True)
    rclpy.shutdown()


if __name__ == '__main__':
    main()
