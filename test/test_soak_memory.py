"""sim_node's memory stays flat while it ticks (issue 11, item 1): RSS per tick, not per second."""
import rosutil
from rosutil import rss_bytes, sim_node, spin_until

rosutil.isolate()

WARM_UP = 5.0                 # simulated s before the first sample (discovery, first chunks)
TICKS = 40_000                # ticks between the two samples
BOUND = 1.0e6                 # bytes of RSS growth allowed per 1e5 ticks


def test_rss_bounded_per_tick(tmp_path):
    """
    Twice real time at 1 kHz, so nearly every executor iteration runs one tick.

    The old spin_until_future_complete grew a done-callback per iteration: about 230 bytes
    each, 10-20 MB per 1e5 ticks here; the bound is 1 MB per 1e5 ticks.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    rclpy.init()
    node = rclpy.create_node('rss_probe')
    samples = []                                  # (simulated s, RSS bytes) per diagnostics
    proc = sim_node(str(tmp_path), idle_force=150.0, real_time_factor=2.0)

    def on_diag(m):
        t = next(float(kv.value) for kv in m.status[0].values if kv.key == 'sim_time_s')
        samples.append((t, rss_bytes(proc.p.pid)))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    try:
        spin_until(node, lambda: samples and samples[-1][0] >= WARM_UP, proc=proc, timeout=120)
        t0, rss0 = samples[-1]
        dt = 1e-3                                  # case2: rate_hz 1000
        spin_until(node, lambda: samples[-1][0] >= t0 + TICKS * dt, proc=proc, timeout=300)
        t1, rss1 = samples[-1]
    finally:
        proc.stop()
        node.destroy_node()
        rclpy.shutdown()
    per_1e5 = (rss1 - rss0) / ((t1 - t0) / dt) * 1e5
    assert per_1e5 < BOUND, (f'RSS grew {(rss1 - rss0) / 1e6:.2f} MB in {(t1 - t0) / dt:.0f} '
                             f'ticks: {per_1e5 / 1e6:.2f} MB per 1e5 ticks')
