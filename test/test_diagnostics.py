"""sim_node's diagnostics (diagnostics.py) without DDS: level, message, values, the window."""
from collections import namedtuple
import time

from dogclutch_ros import diagnostics
from dogclutch_ros.lockstep import Gate

State = namedtuple('State', 't loc')
Bag = namedtuple('Bag', 'path error')


def report(st, now, **over):
    kw = {'name': '/r1/sim_node', 'state': State(2.0, 3), 'paused': False,
          'command_stale': False, 'fault': None, 'bag': None, 'gate': None, 'gc_s': 1e-4,
          'started': time.perf_counter()}
    kw.update(over)
    s = diagnostics.status(st, now, **kw).status[0]
    return s, {kv.key: kv.value for kv in s.values}


def test_a_window_of_ticks_is_reported_then_starts_again():
    from diagnostic_msgs.msg import DiagnosticStatus
    st = diagnostics.new_stats(10.0)
    st.update(ticks=1000, window_ticks=1000, worst=4e-4, worst_cpu=2.5e-4, overruns=0)
    s, v = report(st, 11.0)
    assert s.level == DiagnosticStatus.OK and s.message == 'running'
    assert s.name == '/r1/sim_node' and s.hardware_id == 'dogclutch_sim:/r1/sim_node'
    assert v['achieved_rate_hz'] == '1000.0' and v['real_time_factor'] == '2.000'
    assert v['worst_tick_ms'] == '0.400' and v['gc_ms'] == '0.100' and v['recording'] == ''
    assert v['worst_tick_cpu_ms'] == '0.250' and st['worst_cpu'] == 0.0
    assert v['lockstep_misses'] == '' and v['location'] == '3' and v['sim_time_s'] == '2.000000'
    assert st['window_ticks'] == 0 and st['worst'] == 0.0 and st['t_wall'] == 11.0
    assert st['t_sim'] == 2.0 and st['ticks'] == 1000          # the totals run on


def test_overruns_warn_and_a_fault_or_a_bag_error_is_an_error():
    from diagnostic_msgs.msg import DiagnosticStatus
    st = diagnostics.new_stats(0.0)
    gate = Gate(0.5)
    gate.misses = 2                                     # misses alone warn
    s, v = report(st, 0.5, gate=gate)
    assert s.level == DiagnosticStatus.WARN and s.message.endswith(', 2 lockstep misses')
    st.update(overruns=3, cpu_overruns=1, late=7)
    s, v = report(st, 1.0, gate=gate)
    assert s.level == DiagnosticStatus.WARN and v['lockstep_misses'] == '2'
    assert v['tick_overruns'] == '3' and v['tick_cpu_overruns'] == '1'
    assert s.message == ('3 tick overruns, 0 rejected commands, 2 lockstep misses; '
                         '7 ticks started more than a period late (caught up)')
    s, _ = report(st, 2.0, fault='Zeno')
    assert s.level == DiagnosticStatus.ERROR and s.message.startswith('paused: Zeno')
    s, v = report(st, 3.0, bag=Bag('/tmp/b', 'disk full'))
    assert s.level == DiagnosticStatus.ERROR and v['recording_error'] == 'disk full'
    assert v['recording'] == '/tmp/b'
