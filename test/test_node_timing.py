"""
sim_node's timing over real processes: overruns told from preemption, a real-time priority.

An overrun is a tick longer than its period in wall time; a CPU overrun one longer in the
tick thread's CPU time too (diagnostics.py).  ``realtime_priority`` runs the tick thread at
SCHED_FIFO, or says in one warning why it cannot.
"""
import os
import shutil
import signal

import pytest
import rosutil
from rosutil import Probe, spin_until

rosutil.isolate()


@pytest.fixture
def probe(ros):
    pr = Probe()
    yield pr
    pr.destroy()


def overruns(probe):
    return int(probe.diag('tick_overruns') or 0), int(probe.diag('tick_cpu_overruns') or 0)


def test_ticks_longer_than_their_period_in_cpu_time_are_cpu_overruns(probe, procs):
    """At 100 kHz a tick's work (tens of us) is longer than its period (10 us): all of them."""
    proc = procs(rate_hz=100000.0, idle_force=150.0)
    spin_until(probe.node, lambda: overruns(probe)[0] > 100, proc=proc)
    wall, cpu = overruns(probe)
    assert cpu == wall
    assert float(probe.diag('worst_tick_cpu_ms')) > 0.01


def test_a_tick_preempted_is_an_overrun_but_not_a_cpu_overrun(probe, procs):
    """At 1 kHz, stopped now and then (SIGSTOP): in a tick its wall time runs, CPU does not."""
    proc = procs(idle_force=150.0)
    n = probe.node
    spin_until(n, lambda: probe.diag('tick_overruns') is not None, proc=proc)

    import rclpy

    def preempted():
        os.kill(proc.p.pid, signal.SIGSTOP)
        try:
            rclpy.spin_once(n, timeout_sec=0.01)        # the process stays stopped meanwhile
        finally:
            os.kill(proc.p.pid, signal.SIGCONT)
        wall, cpu = overruns(probe)
        return wall > cpu
    spin_until(n, preempted, timeout=60, proc=proc)


def test_realtime_priority_runs_the_tick_thread_at_sched_fifo(probe, procs):
    proc = procs(realtime_priority=10)
    spin_until(probe.node, lambda: probe.diag('tick_thread_scheduler') is not None, proc=proc)
    if 'cannot set SCHED_FIFO' in proc.output():
        pytest.skip('this machine refuses SCHED_FIFO (not root, no CAP_SYS_NICE)')
    assert probe.diag('tick_thread_scheduler') == 'SCHED_FIFO 10'
    assert os.sched_getscheduler(proc.p.pid) == os.SCHED_FIFO        # the main thread
    assert 'SCHED_FIFO priority 10' in proc.output()


def test_a_refused_priority_is_one_warning_and_the_node_ticks_on(probe, procs):
    """Without CAP_SYS_NICE (and no rtprio limit) the kernel refuses SCHED_FIFO."""
    import resource
    if resource.getrlimit(resource.RLIMIT_RTPRIO)[0] != 0:
        pytest.skip('an rtprio limit lets any process here set SCHED_FIFO')
    if os.geteuid() == 0:                       # root: drop the capability for the node
        if shutil.which('setpriv') is None:
            pytest.skip('no setpriv to drop CAP_SYS_NICE with')
        prefix = ('setpriv', '--bounding-set=-sys_nice')
    else:
        prefix = ()
    proc = procs(realtime_priority=10, prefix=prefix)
    spin_until(probe.node, lambda: probe.diag('tick_thread_scheduler') is not None and
               len(probe.msgs['joint_states']) > 10, proc=proc)
    assert probe.diag('tick_thread_scheduler') == 'SCHED_OTHER'
    out = proc.output()
    warned = [ln for ln in out.splitlines() if 'realtime_priority 10' in ln]
    assert len(warned) == 1 and 'cannot set SCHED_FIFO (Operation not permitted)' in warned[0]
    assert 'Traceback' not in out
