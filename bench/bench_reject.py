"""
Benchmark of sim_node fed commands it rejects: what a controller's bad values cost the plant.

Run:  bash tools/bench.sh reject [--t-end 1.0] [--repeat 2]
sim_node (config/case2.yaml, real_time_factor 0, start paused, t_end) is started once the
controller here has matched, and runs to t_end; one table row per mode and value: the node
process's user and system CPU seconds over its whole life (start-up included, from wait4),
its wall seconds from the unpause to its exit, ticks per wall second in that time, and its
rejected_commands.  Modes: ``timer`` publishes the value on actuator_force every 1 ms of
wall time; ``lockstep`` answers each joint_states with joint_commands (sleeve_axial) of
the value, as a controller in lockstep does.  A valid 150 N against NaN, which every
command is rejected for, shows what a rejection costs (its throttled log line).  First a
table of the CPU time one command costs sim_node's callback, in this process (no DDS).
"""
import argparse
import math
import os
import signal
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

import rosutil  # noqa: E402, I100

rosutil.isolate()

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402, I100
import rclpy  # noqa: E402, I100
from rclpy.clock import Clock, ClockType  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402, I100
from std_srvs.srv import SetBool  # noqa: E402, I100

from dogclutch_ros import interface as ifc  # noqa: E402, I100


def run(mode, F, t_end, log_dir):
    """Return (user CPU s, system CPU s, wall s, ticks/s, rejected) of one run."""
    lockstep = mode == 'lockstep'
    proc = rosutil.sim_node(log_dir, real_time_factor=0.0, t_end=t_end, start_paused=True,
                            lockstep=lockstep, command_timeout=3600.0)
    node = rclpy.create_node('bench_reject')
    force = ifc.ACTUATOR_FORCE.publisher(node)
    cmds = ifc.JOINT_COMMANDS.publisher(node)
    diags, ticks = [], [0]

    def on_state(m):
        ticks[0] += 1
        if lockstep:
            cmds.publish(JointState(header=m.header, name=[ifc.AXIAL], effort=[F]))
    ifc.JOINT_STATES.subscription(node, on_state)
    node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    pub = cmds if lockstep else force
    try:
        rosutil.spin_until(node, lambda: pub.get_subscription_count() > 0 and
                           node.count_publishers('/joint_states') > 0, proc=proc, timeout=60)
        if not lockstep:
            node.create_timer(1e-3, lambda: force.publish(Float64(data=F)),
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        cli = node.create_client(SetBool, '/sim_node/pause')
        rosutil.spin_until(node, cli.service_is_ready, proc=proc, timeout=60)
        fut = cli.call_async(SetBool.Request(data=False))
        rosutil.spin_until(node, fut.done, proc=proc, timeout=60)
        t0 = time.monotonic()
        pid = 0
        while not pid:                   # wait4: the CPU time of this child alone
            rclpy.spin_once(node, timeout_sec=0.01)
            pid, status, usage = os.wait4(proc.p.pid, os.WNOHANG)
        wall = time.monotonic() - t0
        proc.p.returncode = os.waitstatus_to_exitcode(status)
    finally:
        if proc.p.returncode is None:
            proc.stop(signal.SIGINT)
        node.destroy_node()
    rejected = next((kv.value for kv in diags[-1].status[0].values
                     if kv.key == 'rejected_commands'), '-') if diags else '-'
    return usage.ru_utime, usage.ru_stime, wall, t_end * 1000.0 / wall, rejected


def per_command(n=2000):
    """
    Return the tick thread's CPU time [us] a command costs, valid (150 N) and rejected (NaN).

    In this process, without DDS traffic: sim_node's actuator_force callback called ``n``
    times on a SimNode (thread CPU time, so the machine's load does not count).
    """
    from dogclutch_ros.sim_node import SimNode
    node = SimNode()
    out = {}
    try:
        for F in (150.0, math.nan):
            msg = Float64(data=F)
            c0 = time.thread_time()
            for _ in range(n):
                node._on_command(msg)
            out[F] = (time.thread_time() - c0) / n * 1e6
    finally:
        node.destroy_node()
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--t-end', type=float, default=1.0, help='simulated seconds a run')
    ap.add_argument('--repeat', type=int, default=2, help='runs of each row (median shown)')
    args = ap.parse_args()
    rclpy.init()
    log_dir = os.path.join(HERE, '..', 'out')
    os.makedirs(log_dir, exist_ok=True)
    cost = per_command()
    print('| command on actuator_force | tick thread CPU per command [us] |')
    print('|---|---|')
    for F, us in cost.items():
        print(f'| {F:g} ({"rejected" if math.isnan(F) else "valid"}) | {us:.1f} |')
    print()
    print(f't_end {args.t_end:g} s at 1000 Hz, real_time_factor 0; median of {args.repeat}')
    print('| mode | value [N] | user CPU [s] | system CPU [s] | wall [s] | ticks/s | '
          'rejected (last diagnostics) |')
    print('|---|---|---|---|---|---|---|')
    for mode in ('timer', 'lockstep'):
        for F in (150.0, math.nan):
            rows = [run(mode, F, args.t_end, log_dir) for _ in range(args.repeat)]
            med = [statistics.median(r[i] for r in rows) for i in range(4)]
            print(f'| {mode} | {F:g} | {med[0]:.2f} | {med[1]:.2f} | {med[2]:.2f} | '
                  f'{med[3]:.0f} | {rows[-1][4]} |', flush=True)
    rclpy.shutdown()


if __name__ == '__main__':
    main()
