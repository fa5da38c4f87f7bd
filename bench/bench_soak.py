"""
Soak benchmark: sim_node recording in real time with controller_node commanding it.

Run:  bash tools/bench.sh soak [--minutes 10] [--keep]
Prints one table row per minute: RSS of both nodes, sim_node's RSS growth that minute, drift
of simulated against wall time since the first sample (positive: simulated time ahead),
worst tick and late ticks (from sim_node's diagnostics) and the bag's size; then sim_node's
RSS growth fitted over the run after its first minute, per minute and per hour.  The bag is
removed at the end unless --keep.
"""
import argparse
import os
import shutil
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

import rosutil  # noqa: E402, I100

rosutil.isolate()

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402, I100
import rclpy  # noqa: E402


def slope(xs, ys):
    """Least-squares slope of ys over xs."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else 0.0


def du(path):
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(path) for f in fs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--keep', action='store_true', help='keep the bag')
    args = ap.parse_args()
    out = os.path.join(HERE, '..', 'out')
    os.makedirs(out, exist_ok=True)
    bag = os.path.join(out, f'soak-{time.strftime("%Y%m%d-%H%M%S")}')
    rclpy.init()
    node = rclpy.create_node('soak_probe')
    diags = []                                   # (wall s, values dict)

    def on_diag(m):
        diags.append((time.monotonic(), {kv.key: kv.value for kv in m.status[0].values}))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    sim = rosutil.sim_node(out, start_paused=True, real_time_factor=1.0, record=bag,
                           command_timeout=1.0)
    ctl = rosutil.Proc('controller_node', '--ros-args', '-p', 'mode:=constant',
                       '-p', 'F:=150.0', log_dir=out)
    rosutil.spin_until(node, lambda: diags and diags[-1][1]['paused'] == 'False', proc=sim,
                       timeout=60)
    print(f'sim_node + controller_node, recording to {bag}, {args.minutes:g} min', flush=True)
    print('| minute | sim_node RSS [MB] | growth [kB/min] | controller RSS [MB] | '
          'drift sim-wall [ms] | worst tick [ms] | late ticks | overruns | bag [MB] |')
    print('|---|---|---|---|---|---|---|---|---|')
    rows = []                                    # (minute, sim_node RSS bytes)
    w0, v0 = diags[-1]
    s0 = float(v0['sim_time_s'])
    late0, over0 = int(v0['late_ticks']), int(v0['tick_overruns'])
    seen, worst = len(diags), 0.0
    minute = 1
    while minute <= round(args.minutes):
        rosutil.spin_until(node, lambda: diags[-1][0] >= w0 + minute * 60, proc=sim,
                           timeout=120)
        if ctl.p.poll() is not None:
            raise SystemExit(f'controller_node ended:\n{ctl.output()}')
        worst = max([worst] + [float(v['worst_tick_ms']) for _, v in diags[seen:]])
        seen = len(diags)
        w, v = diags[-1]
        drift = (float(v['sim_time_s']) - s0) - (w - w0)
        rss = rosutil.rss_bytes(sim.p.pid)
        growth = (rss - rows[-1][1]) / 1e3 if rows else float('nan')
        rows.append((minute, rss))
        print(f'| {minute} | {rss / 1e6:.2f} | {growth:.1f} | '
              f'{rosutil.rss_bytes(ctl.p.pid) / 1e6:.2f} | {drift * 1e3:.1f} | {worst:.3f} | '
              f'{int(v["late_ticks"]) - late0} | {int(v["tick_overruns"]) - over0} | '
              f'{du(bag) / 1e6:.1f} |', flush=True)
        worst = 0.0
        minute += 1
    ctl.stop()
    code = sim.stop()
    node.destroy_node()
    rclpy.shutdown()
    fit = rows[1:] if len(rows) > 2 else rows
    per_min = slope([m for m, _ in fit], [r for _, r in fit])
    print(f'\nsim_node RSS growth after minute {fit[0][0]}: {per_min / 1e3:.1f} kB/min = '
          f'{per_min * 60 / 1e6:.2f} MB/h; sim_node exit {code}, bag '
          f'{"kept" if args.keep else "removed"}: {du(bag) / 1e6:.1f} MB')
    if not args.keep:
        shutil.rmtree(bag, ignore_errors=True)


if __name__ == '__main__':
    main()
