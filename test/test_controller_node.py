"""controller_node over DDS: namespaces, the plant's parameters, its own, a stranger's location."""
import os
import signal

from conftest import case_params
from dogclutch_ros.bag_read import read_messages
from dogclutch_ros.core import Simulator
from dogclutch_ros.core.control import closed_loop, ForceLaw
from dogclutch_ros.interface import I_AXIAL
import pytest
import rosutil
from rosutil import Probe, Proc, spin_until

rosutil.isolate()
CASE2 = os.path.join(rosutil.ROOT, 'config', 'case2.yaml')


def controller(tmp_path, *args):
    return Proc('controller_node', '--ros-args', *args, log_dir=str(tmp_path))


def lockstep_plant(procs, bag, *args, params='config/case2.yaml', **over):
    return procs(params=params, args=args, lockstep=True, real_time_factor=0.0,
                 start_paused=True, exit_on_engaged=True, record=str(bag), **over)


def transitions(bag):
    return [(t, m.data) for topic, _, t, m in read_messages(str(bag)) if topic.endswith('guard')]


def test_two_plants_in_namespaces_each_with_its_controller(ros, procs, tmp_path):
    """-r __ns on both nodes; /clock remapped per plant; diagnostics tell the plants apart."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    plants = {ns: lockstep_plant(procs, tmp_path / ns, '-r', f'__ns:=/{ns}',
                                 '-r', f'/clock:=/{ns}/clock') for ns in ('r1', 'r2')}
    probe = Probe()
    n = probe.node
    diags, clocks = {}, {'r1': [], 'r2': [], '': []}
    n.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diags.update(
        {s.name: s.hardware_id for s in m.status}), 10)
    for ns in clocks:
        n.create_subscription(Clock, f'{"/" + ns if ns else ""}/clock',
                              lambda m, ns=ns: clocks[ns].append(m.clock), 1000)
    try:
        spin_until(n, lambda: len(diags) == 2 and all(
            n.count_publishers(f'/{ns}/clock') for ns in plants), proc=plants['r1'])
        assert n.count_publishers('/clock') == 0              # nobody on the global clock
        assert set(diags) == {'/r1/sim_node', '/r2/sim_node'}
        assert len(set(diags.values())) == 2                  # two hardware ids
        ctls = [controller(tmp_path, '--params-file', CASE2, '-r', '__ns:=/r1',
                           '-p', 'lockstep:=true'),           # the plant by a relative name
                controller(tmp_path, '--params-file', CASE2, '-r', '__ns:=/r2',
                           '-p', 'lockstep:=true', '-p', 'sim_node:=/r2/sim_node')]
        try:
            for ns, pr in plants.items():
                assert pr.wait(120) == 0, pr.output() + ''.join(c.output() for c in ctls)
        finally:
            for c in ctls:
                c.stop()
        for c in ctls:
            assert 'Traceback' not in c.output(), c.output()
    finally:
        probe.destroy()
    one, two = transitions(tmp_path / 'r1'), transitions(tmp_path / 'r2')
    assert one == two and one[-1][1] == 10                   # both engaged, the same way
    stamps = [c.sec * 10**9 + c.nanosec for c in clocks['r1']]
    assert stamps == sorted(set(stamps)) and not clocks['']


@pytest.mark.parametrize('name', ['a b', '/a//sim_node', 'sim_node/', '1plant'])
def test_a_bad_plant_name_is_one_line_and_exit_2_at_once(tmp_path, name):
    proc = controller(tmp_path, '-p', f'sim_node:={name}')
    try:
        assert proc.wait(20) == 2                 # before the 30 s wait for a plant
    finally:
        proc.stop(signal.SIGKILL)
    lines = proc.output().strip().splitlines()
    want = f"controller_node: error: parameter 'sim_node' = {name!r}"
    assert len(lines) == 1 and lines[0].startswith(want), lines


@pytest.mark.parametrize('rules,words', [
    (['rate_hz:=-5'], ["'rate_hz'", '> 0']),
    (['rate_hz:=0.0'], ["'rate_hz'", '> 0']),
    (['mode:=bogus'], ["'mode'", "'bogus'", 'constant, ramp, profile, synchronized']),
    (['profile_t:=[0.0, 0.1]'], ['profile_t has 2 times', 'profile_F 1 forces']),
    (['profile_t:=[0.1, 0.0]', 'profile_F:=[1.0, 2.0]'], ['must rise']),
    (['profile_F:=[.nan]'], ["'profile_F'", 'finite']),
    (['F:=1e9'], ["'F'", '<= 100000']),
])
def test_own_parameters_checked_before_any_wait(tmp_path, rules, words):
    proc = controller(tmp_path, *[a for r in rules for a in ('-p', r)])
    try:
        assert proc.wait(20) == 2                 # no plant runs: checked before the wait
    finally:
        proc.stop(signal.SIGKILL)
    lines = proc.output().strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('controller_node: error:'), lines
    for w in words:
        assert w in lines[0], lines


def test_integer_values_of_the_plant_are_read_as_numbers(procs, tmp_path):
    """-p m:=6 -p x0:=1 on sim_node: the synchronized push is planned for x0 = 1 m, m = 6 kg."""
    bag = tmp_path / 'int'
    plant = lockstep_plant(procs, bag, '-p', 'm:=6', '-p', 'x0:=1', params='config/default.yaml')
    ctl = controller(tmp_path, '-p', 'mode:=synchronized', '-p', 'lockstep:=true')
    try:
        assert plant.wait(120) == 0, plant.output() + ctl.output()
    finally:
        ctl.stop()
    p = case_params('default', m=6, x0=1)
    law = ForceLaw('synchronized', F=150.0, latency=0.0,
                   plant={'x0': p.x0, 'x_fed': p.x_fed, 'Phi_b': p.Phi_b, 'phi': p.phi, 'm': p.m})
    offline = closed_loop(Simulator(p), law, 2.0)
    live = transitions(bag)[1:]
    assert [g for _, g in live] == [t.guard for t in offline]
    assert [t * 1e-9 for t, _ in live] == pytest.approx([t.t for t in offline], abs=1e-9)


def test_a_strangers_location_does_not_drive_the_controller(ros, procs, tmp_path):
    """Someone else latches location = 4 (engaged): the controller still pushes F, not hold."""
    import rclpy
    from std_msgs.msg import UInt8
    from std_srvs.srv import SetBool
    from dogclutch_ros import interface as ifc
    bag = tmp_path / 'stranger'
    plant = lockstep_plant(procs, bag)
    stranger = rclpy.create_node('stranger')
    fake = ifc.LOCATION.publisher(stranger)
    fake.publish(UInt8(data=4))
    probe = Probe()
    ctl = controller(tmp_path, '-p', 'lockstep:=true', '-p', 'start_sim:=false',
                     '-p', 'F:=150.0', '-p', 'hold_force:=20.0')
    try:
        spin_until(stranger, lambda: fake.get_subscription_count() >= 2, proc=ctl)   # + probe
        n = probe.node        # the controller's endpoints on the graph before the start
        spin_until(n, lambda: n.count_publishers('/joint_commands') and
                   n.count_subscribers('/joint_states') >= 2, proc=ctl)
        probe.call(SetBool, '/sim_node/pause', SetBool.Request(data=False), plant)
        assert plant.wait(120) == 0, plant.output() + ctl.output()
    finally:
        ctl.stop()
        probe.destroy()
        stranger.destroy_node()
    F = [m.effort[I_AXIAL] for topic, _, _, m in read_messages(str(bag))
         if topic == '/joint_commands']
    assert len(F) > 100 and set(F) == {150.0}         # never the hold force of location 4
    assert 'also published by /stranger' in ctl.output()
