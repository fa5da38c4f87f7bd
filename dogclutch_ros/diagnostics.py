"""
The diagnostics of sim_node: what its ticks did in the last window, as one DiagnosticStatus.

``new_stats`` makes the counters the node updates per tick; ``status`` turns them and the
node's state into the DiagnosticArray published once a second (``/diagnostics``), named by
the node's full name (two plants in one domain: ``-r __ns:=/r1``).
"""
import gc
import os
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def new_stats(now):
    """
    Return the tick counters, the window starting at wall time ``now``.

    An overrun is a tick whose wall time exceeded its period; a CPU overrun one whose thread
    CPU time did too (the work itself was too long).  The overruns that are not CPU overruns
    were the thread preempted (or its CPU taken by the VM's host) in the tick.  Late ticks
    and skipped periods: see :func:`paced`.
    """
    return {'ticks': 0, 'overruns': 0, 'cpu_overruns': 0, 'late': 0, 'skipped': 0,
            'last_late': None,
            'worst': 0.0, 'worst_cpu': 0.0, 'rejected': 0, 't_wall': now, 't_sim': 0.0,
            'window_ticks': 0}


def paced(st, due, t_sim):
    """
    Count in ``st`` what the pacer's Due ``due`` says at simulated time ``t_sim`` [s].

    Late: ticks that started more than a period late and were caught up; skipped: periods
    the plant fell so far behind by that the pacer started again from now (never caught
    up: simulated time lags the wall clock by them).
    """
    if due.late or due.skipped:
        st['late'] += due.late
        st['skipped'] += due.skipped
        st['last_late'] = t_sim


def collect_garbage():
    """
    Collect the young generations; return the wall seconds it took.

    Automatic collections land mid-tick and cost milliseconds (overruns at 1 kHz): sim_node
    turns them off and collects here, between ticks, once a second.
    """
    t0 = time.perf_counter()
    gc.collect(1)
    return time.perf_counter() - t0


def scheduler():
    """Return the calling thread's scheduler: ``SCHED_FIFO 50`` or ``SCHED_OTHER``, say."""
    policy = os.sched_getscheduler(0)
    name = {os.SCHED_OTHER: 'SCHED_OTHER', os.SCHED_FIFO: 'SCHED_FIFO',
            os.SCHED_RR: 'SCHED_RR'}.get(policy, str(policy))
    prio = os.sched_getparam(0).sched_priority
    return f'{name} {prio}' if prio else name


def status(st, now, *, name, state, paused, command_stale, fault, bag, gate, gc_s, started):
    """
    Return the DiagnosticArray of the window of ``st`` ending at wall time ``now``.

    ``state`` is the plant's (``.t``, ``.loc``); ``fault`` why it is paused (or None);
    ``bag`` the BagWriter if recording, ``gate`` the lockstep Gate if any (else None);
    ``gc_s`` the collection's seconds, ``started`` the perf_counter time this report began.
    The window starts again (``st`` updated).
    """
    wall = now - st['t_wall']
    rate = st['window_ticks'] / wall if wall > 0 else 0.0
    rtf = (state.t - st['t_sim']) / wall if wall > 0 else 0.0
    level = DiagnosticStatus.OK
    msgs = []
    if fault:
        level, msgs = DiagnosticStatus.ERROR, [f'paused: {fault}']
    elif bag is not None and bag.error:
        level, msgs = DiagnosticStatus.ERROR, [bag.error]
    elif st['overruns'] or st['rejected'] or (gate and gate.misses):
        level = DiagnosticStatus.WARN
        msgs.append(f'{st["overruns"]} tick overruns, {st["rejected"]} rejected commands' +
                    (f', {gate.misses} lockstep misses' if gate else ''))
    if st['late']:
        msgs.append(f'{st["late"]} ticks started more than a period late (caught up)')
    if st['skipped']:
        msgs.append(f'{st["skipped"]} tick periods skipped far behind (not caught up: '
                    'simulated time lags the wall clock by them)')
    values = {'achieved_rate_hz': f'{rate:.1f}', 'real_time_factor': f'{rtf:.3f}',
              'tick_overruns': str(st['overruns']),
              'tick_cpu_overruns': str(st['cpu_overruns']), 'late_ticks': str(st['late']),
              'skipped_periods': str(st['skipped']),
              'last_late_tick_sim_s': '' if st['last_late'] is None else
              f'{st["last_late"]:.3f}',
              'worst_tick_ms': f'{st["worst"] * 1e3:.3f}',
              'worst_tick_cpu_ms': f'{st["worst_cpu"] * 1e3:.3f}',
              'rejected_commands': str(st['rejected']), 'command_stale': str(command_stale),
              'lockstep_misses': str(gate.misses) if gate else '',
              'lockstep_stale_commands': str(gate.stale) if gate else '',
              'tick_thread_scheduler': scheduler(),
              'sim_time_s': f'{state.t:.6f}', 'location': str(state.loc),
              'paused': str(paused), 'gc_ms': f'{gc_s * 1e3:.3f}',
              'diagnostics_ms': f'{(time.perf_counter() - started) * 1e3:.3f}',
              'recording': bag.path if bag else '',
              'recording_error': (bag.error or '') if bag else ''}
    arr = DiagnosticArray(status=[DiagnosticStatus(
        level=level, name=name, hardware_id=f'dogclutch_sim:{name}',
        message='; '.join(msgs) or 'running',
        values=[KeyValue(key=k, value=v) for k, v in values.items()])])
    st.update(t_wall=now, t_sim=state.t, window_ticks=0, worst=0.0, worst_cpu=0.0)
    return arr
