"""sim_node over DDS: real processes, a probe node, this run's own domain."""
import json
import math
import os
import signal
import subprocess
import sys

from conftest import case_params
from dogclutch_ros import quality
from dogclutch_ros.bag_read import read_messages
from dogclutch_ros.core import Simulator
from dogclutch_ros.interface import I_AXIAL, JOINTS
import pytest
import rosutil
from rosutil import Probe, spin_until, stamp_s

rosutil.isolate()
DOGCLUTCH = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
CASE2 = os.path.join(rosutil.ROOT, 'config', 'case2.yaml')


@pytest.fixture
def probe(ros):
    pr = Probe()
    yield pr
    pr.destroy()


def start_when_connected(probe, proc):
    """Wait until sim_node (started paused) and the probe see each other, then start it."""
    from std_srvs.srv import SetBool
    n = probe.node
    spin_until(n, lambda: all(n.count_publishers(t) for t in (
        '/guard', '/location', '/joint_states', '/clock')), proc=proc)
    # the latched location is in, and the (volatile) guard stream is matched
    spin_until(n, lambda: probe.msgs['location'][:1] == [1] and
               probe.matched('guard', 'joint_states', 'clock'), proc=proc)
    probe.call(SetBool, '/sim_node/pause', SetBool.Request(data=False), proc)


def test_state_answers_a_force_step(probe, procs):
    proc = procs()                                # idle_force 0: the sleeve rests
    spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > 20, proc=proc)
    assert probe.msgs['joint_states'][-1].position[I_AXIAL] == 0.0
    spin_until(probe.node, lambda: probe.force.get_subscription_count() > 0, proc=proc)
    n0 = len(probe.msgs['joint_states'])

    def moving():
        probe.send(150.0)
        js = probe.msgs['joint_states'][n0:]
        return js and js[-1].velocity[I_AXIAL] > 0.05
    spin_until(probe.node, moving, proc=proc)
    js = probe.msgs['joint_states'][-1]
    assert tuple(js.name) == JOINTS
    assert js.position[I_AXIAL] > 0.0 and js.effort[I_AXIAL] == 150.0


def test_case2_engages_as_offline(probe, procs, tmp_path):
    p = case_params('case2')
    sim = Simulator(p)
    offline = sim.run(p.t_end)
    bag = str(tmp_path / 'case2')
    proc = procs(idle_force=150.0, real_time_factor=0.0, exit_on_engaged=True, record=bag,
                 start_paused=True)
    start_when_connected(probe, proc)
    assert proc.wait(60) == 0, proc.output()
    # topics have no order between them: wait for the last message of each
    spin_until(probe.node, lambda: probe.msgs['guard'][-1:] == [10] and
               probe.msgs['location'][-1:] == [4], proc=None)
    # every transition, live (and the start's 0 if the probe matched before it went out)
    assert [g for g in probe.msgs['guard'] if g] == [t.guard for t in offline]
    live = [(t, m.data) for topic, _, t, m in read_messages(bag) if topic == '/guard']
    assert [g for _, g in live[1:]] == [t.guard for t in offline]
    for (t_ns, _), tr in zip(live[1:], offline):
        assert abs(t_ns * 1e-9 - tr.t) < 1e-9
    # replay takes its own file; one of other initial conditions is refused, though the
    # first state of a run out of lockstep is a tick in
    ok = subprocess.run([DOGCLUTCH, 'replay', bag, '--params', CASE2], capture_output=True,
                        text=True)
    assert ok.returncode == 0, ok.stderr
    other = tmp_path / 'other.yaml'
    other.write_text(open(CASE2).read().replace('dw0_rpm:', 'dw0_rpm: 1.0  # was'))
    bad = subprocess.run([DOGCLUTCH, 'replay', bag, '--params', str(other)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and 'at 0.001 s' in bad.stderr, bad.stderr


def test_clock_lockstep_at_rtf_0(probe, procs):
    proc = procs(real_time_factor=0.0, idle_force=150.0, t_end=0.3, start_paused=True)
    start_when_connected(probe, proc)
    assert proc.wait(60) == 0, proc.output()
    spin_until(probe.node, lambda: len(probe.msgs['clock']) >= 300 and
               len(probe.msgs['joint_states']) >= 300, timeout=10)
    clock = [st.sec * 10**9 + st.nanosec for st in probe.msgs['clock']]
    assert all(b - a == 1_000_000 for a, b in zip(clock, clock[1:]))
    js = {st.header.stamp.sec * 10**9 + st.header.stamp.nanosec
          for st in probe.msgs['joint_states']}
    assert js <= set(clock) and clock[-1] == 300_000_000


def test_pause_and_reset(probe, procs):
    from std_srvs.srv import SetBool, Trigger
    proc = procs(idle_force=150.0)
    spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > 50, proc=proc)
    r = probe.call(SetBool, '/sim_node/pause', SetBool.Request(data=True), proc)
    assert r.success and r.message == 'paused'
    n = len(probe.msgs['diagnostics'])
    spin_until(probe.node, lambda: len(probe.msgs['diagnostics']) > n + 1, proc=proc)
    t_paused = stamp_s(probe.msgs['joint_states'][-1].header.stamp)
    n = len(probe.msgs['diagnostics'])
    spin_until(probe.node, lambda: len(probe.msgs['diagnostics']) > n, proc=proc)
    assert stamp_s(probe.msgs['joint_states'][-1].header.stamp) == t_paused
    assert probe.diag('paused') == 'True'
    probe.call(SetBool, '/sim_node/pause', SetBool.Request(data=False), proc)
    spin_until(probe.node, lambda: stamp_s(probe.msgs['joint_states'][-1].header.stamp) >
               t_paused + 0.01, proc=proc)
    x_before = probe.msgs['joint_states'][-1].position[I_AXIAL]
    r = probe.call(Trigger, '/sim_node/reset', Trigger.Request(), proc)
    assert r.success and 'restarted at t = ' in r.message
    n = len(probe.msgs['joint_states'])
    # the sleeve comes back to its start, and simulated time runs on (never back)
    spin_until(probe.node, lambda: any(m.position[I_AXIAL] < x_before
                                       for m in probe.msgs['joint_states'][n:]), proc=proc)
    stamps = [stamp_s(m.header.stamp) for m in probe.msgs['joint_states']]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    clock = [stamp_s(c) for c in probe.msgs['clock']]
    assert all(b > a for a, b in zip(clock, clock[1:]))


def test_stage_latched_at_start_and_again_after_reset(ros, procs):
    from std_srvs.srv import SetBool, Trigger
    proc = procs(idle_force=150.0, start_paused=True)
    early = Probe('early')
    n = early.node
    spin_until(n, lambda: n.count_publishers('/stage') and early.msgs['location'], proc=proc)
    late = Probe('late')                          # joins after the node published stage
    spin_until(late.node, lambda: late.msgs['stage'] == [1] and late.msgs['location'] == [1],
               proc=proc)
    early.destroy()
    late.call(SetBool, '/sim_node/pause', SetBool.Request(data=False), proc)
    spin_until(late.node, lambda: late.msgs['stage'][-1:] == [4], proc=proc)
    r = late.call(Trigger, '/sim_node/reset', Trigger.Request(), proc)
    assert r.success
    spin_until(late.node, lambda: late.msgs['stage'][-1:] == [1], proc=proc)
    assert late.msgs['location'][-1] in (1, 2)
    late.destroy()


def test_a_late_subscriber_gets_exactly_the_current_location_and_stage(ros, procs):
    """Location and stage are latest values (depth 1): no history, however many changed."""
    proc = procs(idle_force=150.0, real_time_factor=0.0, start_paused=True)
    early = Probe('early')
    start_when_connected(early, proc)                    # engages, then steps on
    spin_until(early.node, lambda: early.msgs['location'][-1:] == [4] and
               early.msgs['stage'][-1:] == [4], proc=proc, timeout=60)
    assert len(early.msgs['location']) > 1                   # it went through other values
    early.destroy()
    late = Probe('late')
    try:
        spin_until(late.node, lambda: late.msgs['location'] and late.msgs['stage'], proc=proc)
        n = len(late.msgs['joint_states'])
        # a history would arrive with the match, before these later states
        spin_until(late.node, lambda: len(late.msgs['joint_states']) > n + 50, proc=proc)
        assert late.msgs['location'] == [4] and late.msgs['stage'] == [4]
        assert late.msgs['guard'] == []                      # the transitions are not replayed
    finally:
        late.destroy()


def test_reset_refused_while_recording_and_replay_agrees(probe, procs, tmp_path):
    import json
    import subprocess
    import sys
    from std_srvs.srv import Trigger
    bag = tmp_path / 'rec'
    proc = procs(idle_force=150.0, record=str(bag))
    spin_until(probe.node, lambda: probe.msgs['location'][-1:] == [4], proc=proc, timeout=60)
    r = probe.call(Trigger, '/sim_node/reset', Trigger.Request(), proc)
    assert not r.success and 'refused while recording' in r.message
    n = len(probe.msgs['joint_states'])
    spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > n + 20, proc=proc)
    assert proc.stop() == 0
    times = [t for _, _, t, _ in read_messages(str(bag), raw=True)]
    assert times == sorted(times)
    exe = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
    rep = subprocess.run([exe, 'replay', str(bag), '--json'], capture_output=True, text=True)
    assert rep.returncode == 0, rep.stderr
    got = json.loads(rep.stdout)
    assert (got.pop('integrity'), got.pop('lost'), got.pop('damage')) == ('ok', [], [])
    # the node's figures are replay's with its parameters (test_lockstep); without them
    # replay knows no masses (None), but the counts and times are the same
    node = json.loads((bag / 'summary.json').read_text())
    fig, node_fig = got.pop('figures'), node.pop('figures')
    known = [k for k in quality.FIELDS if fig[k] is not None and k != 'energy_dissipated_J']
    assert known and {k: fig[k] for k in known} == {k: node_fig[k] for k in known}
    assert got == node


@pytest.mark.parametrize('rate', [10000.0, 20000.0])
def test_catch_up_stops_exactly_at_t_end(procs, tmp_path, rate):
    """At this rate in real time the ticks cannot keep up: every timer call catches up."""
    bag = tmp_path / 'tend'
    proc = procs(rate_hz=rate, real_time_factor=1.0, t_end=500 / rate, record=str(bag))
    assert proc.wait(60) == 0, proc.output()
    ts = [t for topic, _, t, _ in read_messages(str(bag)) if topic == '/joint_states']
    assert len(ts) == 500 and ts[-1] == round(500 / rate * 1e9)


def test_a_recording_longer_than_figures_max_ticks_closes_without_reading_it_back(
        procs, tmp_path):
    """summary.json is written, its figures left to replay, and the log says so."""
    bag = tmp_path / 'long'
    proc = procs(real_time_factor=0.0, t_end=0.3, record=str(bag), figures_max_ticks=100)
    assert proc.wait(60) == 0, proc.output()
    summ = json.loads((bag / 'summary.json').read_text())
    assert summ['figures'] is None and summ['shift_phases_s'] == {}
    assert 'figures_max_ticks = 100' in proc.output()


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf, 1e9])
def test_bad_commands_rejected_and_state_stays_finite(probe, procs, bad):
    proc = procs(command_timeout=3600.0)     # freshness is a wall-clock race; not tested here
    spin_until(probe.node, lambda: probe.force.get_subscription_count() > 0, proc=proc)

    def applied():              # matched on our side is not yet matched on the node's
        probe.send(150.0)
        js = probe.msgs['joint_states']
        return js and js[-1].effort[I_AXIAL] == 150
    spin_until(probe.node, applied, proc=proc)

    def rejected():
        probe.send(bad)
        return probe.diag('rejected_commands') not in (None, '0')
    spin_until(probe.node, rejected, proc=proc)
    n = len(probe.msgs['joint_states'])

    def valid_then_bad():
        probe.send(150.0)
        probe.send(bad)
        F = [js.effort[I_AXIAL] for js in probe.msgs['joint_states'][n:]]
        return 150.0 in F and len(F) - F.index(150.0) > 100     # 100 states since
    spin_until(probe.node, valid_then_bad, proc=proc)
    assert all(rosutil.finite(js) for js in probe.msgs['joint_states'])
    # the bad value never became the force: from the first valid one on, it holds
    F = [js.effort[I_AXIAL] for js in probe.msgs['joint_states']]
    assert 150.0 in F and set(F[F.index(150.0):]) == {150.0}
    assert 'rejected actuator_force' in proc.output()


def test_rejections_are_counted_and_logged_at_most_once_a_second(probe, procs):
    import re
    import time
    t0 = time.monotonic()                      # before the node's first line
    proc = procs()
    spin_until(probe.node, lambda: probe.force.get_subscription_count() > 0, proc=proc)

    def counted():
        probe.send(math.nan)
        return int(probe.diag('rejected_commands') or 0) >= 300
    spin_until(probe.node, counted, proc=proc)

    shown = proc.output().count('rejected actuator_force')  # those logged before it counted

    def logged_again():                        # a line a second on: it counts those between
        probe.send(math.nan)
        return proc.output().count('rejected actuator_force') > shown
    spin_until(probe.node, logged_again, proc=proc)
    assert proc.stop() == 0
    wall = time.monotonic() - t0               # the node ran within this time
    lines = [ln for ln in proc.output().splitlines() if 'rejected actuator_force' in ln]
    # one line a second at most, however loaded the machine: lines are >= 1 s apart
    assert 2 <= len(lines) <= 1 + wall, (len(lines), wall)
    held = [int(m) for m in
            re.findall(r'\((\d+) more since the last such line\)', proc.output())]
    assert held and sum(held) + len(lines) >= 300        # each one counted, held or shown


@pytest.mark.parametrize('over,words', [
    ({'m': -6.0}, ["'m'", '-6', '>= 0.001']),
    ({'z': 2.5}, ["'z'", 'integer']),
    ({'Phi_b_deg': 50.0}, ["'Phi_b_deg'", 'pitch']),
    ({'rate_hz': 0.0}, ["'rate_hz'", '>= 10']),
    ({'contact': 'sticky'}, ["'contact'", 'unilateral']),
])
def test_bad_parameters_end_startup_with_the_message(procs, over, words):
    proc = procs(**over)
    assert proc.wait(30) == 2
    out = proc.output()
    assert 'sim_node: error:' in out and 'Traceback' not in out
    for w in words:
        assert w in out


def test_invalid_runtime_change_is_refused(probe, procs):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    proc = procs()
    spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > 5, proc=proc)

    def setp(name, value):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        req = SetParameters.Request(parameters=[Parameter(name=name, value=v)])
        return probe.call(SetParameters, '/sim_node/set_parameters', req, proc).results[0]
    r = setp('m', -1.0)                           # refused by the descriptor's range
    assert not r.successful and 'm out of range' in r.reason
    r = setp('rate_hz', 500.0)
    assert not r.successful and 'read-only' in r.reason
    assert setp('max_force', 100.0).successful


def test_existing_recording_is_never_overwritten(procs, tmp_path):
    bag = tmp_path / 'exists'
    bag.mkdir()
    (bag / 'keep').write_text('precious')
    proc = procs(record=str(bag))
    assert proc.wait(30) == 2
    assert 'already exists' in proc.output()
    assert (bag / 'keep').read_text() == 'precious'


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_recording_stopped_by_signal_opens_in_rosbags_and_mcap(probe, procs, tmp_path, sig):
    from pathlib import Path
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    bag = tmp_path / 'run'
    proc = procs(record=str(bag), idle_force=150.0)
    spin_until(probe.node, lambda: probe.force.get_subscription_count() > 0, proc=proc)
    spin_until(probe.node, lambda: len(probe.msgs['joint_states']) > 100, proc=proc)
    probe.send(120.0)
    spin_until(probe.node, lambda: probe.msgs['joint_states'][-1].effort[I_AXIAL] == 120.0,
               proc=proc)
    assert proc.stop(sig) == 0, proc.output()
    assert (bag / 'metadata.yaml').exists()
    with AnyReader([Path(bag)]) as r:
        topics = {c.topic: c.msgcount for c in r.connections}
        forces = [r.deserialize(raw, c.msgtype).data for c, _, raw in r.messages()
                  if c.topic == '/actuator_force']
    assert topics['/joint_states'] > 100 and 120.0 in forces
    for t in ('/location', '/guard', '/stage', '/xi_wrapped', '/dw', '/contact_force',
              '/contact_torque', '/diagnostics', '/actuator_force'):
        assert t in topics
    got = {m.channel.topic for m in read_ros2_messages(str(bag / 'run_0.mcap'))}
    assert '/joint_states' in got and '/actuator_force' in got


def test_command_stale_even_when_it_equals_the_idle_force(probe, procs):
    proc = procs(idle_force=150.0, command_timeout=0.05)
    spin_until(probe.node, lambda: probe.force.get_subscription_count() > 0, proc=proc)

    def fresh():
        probe.send(150.0)
        return probe.diag('command_stale') == 'False'
    spin_until(probe.node, fresh, proc=proc)
    n = len(probe.msgs['diagnostics'])               # no more commands: 0.05 s later, stale
    spin_until(probe.node, lambda: len(probe.msgs['diagnostics']) > n, proc=proc)
    assert probe.diag('command_stale') == 'True'


def test_a_tick_over_its_work_budget_pauses_and_the_node_stays_responsive(probe, procs):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger
    # the least budget (10 witness samples): realistic.yaml's side impact at 0.155 s takes 15
    # (case2's ticks all fit in 10 since a stop pressed for good has no release to watch)
    proc = procs(params='config/realistic.yaml', tick_work_budget=10, idle_force=150.0)

    def level():
        d = probe.msgs['diagnostics']
        return d[-1].status[0] if d else None
    spin_until(probe.node, lambda: level() is not None and level().level == b'\x02', proc=proc,
               timeout=60)
    assert 'paused' in level().message and 'witness samples' in level().message
    n = len(probe.msgs['joint_states'])
    # services answer while paused: the budget raised, then ~/reset runs the new engagement
    v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=100000)
    req = SetParameters.Request(parameters=[Parameter(name='tick_work_budget', value=v)])
    assert probe.call(SetParameters, '/sim_node/set_parameters', req, proc).results[0].successful
    assert len(probe.msgs['joint_states']) == n                # nothing stepped meanwhile
    assert probe.call(Trigger, '/sim_node/reset', Trigger.Request(), proc).success
    spin_until(probe.node, lambda: probe.msgs['location'][-1:] == [4], proc=proc, timeout=60)
    spin_until(probe.node, lambda: level().level != b'\x02', proc=proc, timeout=30)
    assert proc.stop() == 0 and 'Traceback' not in proc.output()
