"""The users' loop over DDS: plant + controller, recorded, replayed; bad bags refused."""
import json
import os
import signal
import subprocess
import sys

from dogclutch_ros.bag import BagWriter
from dogclutch_ros.interface import QoS
import pytest
import rosutil

rosutil.isolate()
EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')


def dogclutch(*args, timeout=180):
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=rosutil.ROOT)


def demo(tmp_path, params, mode, *more):
    r = dogclutch('demo', '--params', params, '--mode', mode, '--out', str(tmp_path), *more)
    assert r.returncode == 0, r.stdout + r.stderr
    bag = next(os.path.join(tmp_path, d) for d in os.listdir(tmp_path)
               if d.endswith(mode) and os.path.isdir(os.path.join(tmp_path, d)))
    rep = dogclutch('replay', bag, '--params', params, '--json')
    assert rep.returncode == 0, rep.stderr
    return bag, json.loads(rep.stdout), r.stdout


def test_two_nodes_engage_case2_and_replay_equals_live(tmp_path):
    bag, summ, out = demo(tmp_path, 'config/case2.yaml', 'constant')
    assert 'engaged at' in out
    # At 500 rpm one millisecond of command delay is 3 deg of xi, so whether the first
    # arrival meets a face depends on DDS timing; engaging does not.
    assert summ['outcome'] == 'engaged' and summ['transitions'][-1]['guard'] == 10
    assert (summ.pop('integrity'), summ.pop('lost'), summ.pop('damage')) == ('ok', [], [])
    with open(os.path.join(bag, 'summary.json')) as f:
        assert json.load(f) == summ                        # what the node wrote, figures too
    from dogclutch_ros.bag_read import read_messages
    times = [t for _, _, t, _ in read_messages(bag, raw=True)]
    assert times == sorted(times)                          # recorded in time order
    sim = dogclutch('simulate', '--params', 'config/case2.yaml', '--force-from', bag, '--json')
    off = json.loads(sim.stdout)
    offline = off['transitions']
    assert [t['guard'] for t in offline] == [t['guard'] for t in summ['transitions']]
    for a, b in zip(offline, summ['transitions']):
        assert abs(a['t'] - b['t']) < 1e-9
    # the exact peaks between ticks are recorded, not the tick-end samples
    assert summ['peak_side_torque_Nm'] == pytest.approx(off['peak_side_torque_Nm'], rel=1e-9)
    assert summ['peak_face_force_N'] == pytest.approx(off['peak_face_force_N'], rel=1e-9)


def test_a_shift_laws_recording_replays_offline_with_its_torques(tmp_path):
    # speed_sync commands motor torques: --force-from takes what the plant applied
    # (applied_inputs), not only the force (it gave g1 g8 g1 g8, not engaged, before)
    bag, summ, _ = demo(tmp_path, 'config/default.yaml', 'speed_sync', '--lockstep',
                        '--real-time-factor', '0')
    assert summ['outcome'] == 'engaged'
    sim = dogclutch('simulate', '--params', 'config/default.yaml', '--force-from', bag,
                    '--json')
    assert sim.returncode == 0, sim.stderr
    off = json.loads(sim.stdout)
    assert off['outcome'] == 'engaged'
    assert [t['guard'] for t in off['transitions']] == [t['guard'] for t in summ['transitions']]
    for a, b in zip(off['transitions'], summ['transitions']):
        assert abs(a['t'] - b['t']) < 1e-9
    from dogclutch_ros.bag_read import read_messages
    torques = {tuple(m.effort)[1] for topic, _, _, m in read_messages(bag)
               if topic.endswith('/applied_inputs')}
    assert len(torques) > 2                            # the law's torque, tick by tick


def test_synchronized_avoids_the_face_impact_constant_hits(tmp_path):
    # in lockstep: on a busy machine a late command meets the faces (issue 10)
    fast = ('--lockstep', '--real-time-factor', '0')
    _, const, _ = demo(tmp_path, 'config/default.yaml', 'constant', *fast)
    _, sync, _ = demo(tmp_path, 'config/default.yaml', 'synchronized', *fast)
    assert const['face_impacts'] >= 1
    assert sync['face_impacts'] == 0 and sync['outcome'] == 'engaged'


def test_replay_of_a_sigkilled_run(tmp_path):
    bag = tmp_path / 'killed'
    proc = rosutil.sim_node(str(tmp_path), record=str(bag), idle_force=150.0)
    import rclpy
    rclpy.init()
    try:
        probe = rosutil.Probe()
        rosutil.spin_until(probe.node, lambda: probe.msgs['location'][-1:] == [4] and
                           len(probe.msgs['joint_states']) > 1500, proc=proc, timeout=60)
        probe.destroy()
    finally:
        rclpy.shutdown()
    proc.stop(signal.SIGKILL)
    png = tmp_path / 'k.png'
    r = dogclutch('replay', str(bag), '--plot', str(png), '--csv', str(tmp_path / 'k.csv'))
    assert r.returncode == 1, r.stderr                     # truncated: see README
    assert 'engaged at' in r.stdout and 'cut short' in r.stderr
    assert png.stat().st_size > 1000


def _bag(path, topics):
    w = BagWriter(str(path))
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    for topic, typ in topics:
        cid = w.add_topic(topic, typ, QoS().rosbag2())
        if typ == 'std_msgs/msg/Float64':
            w.write(cid, serialize_message(Float64(data=1.0)), 1000)
    w.close()
    return str(path)


@pytest.mark.parametrize('make,words', [
    (lambda p: (p / 'x.mcap').write_text('not a bag') and str(p / 'x.mcap'),
     ['not an MCAP file']),
    (lambda p: (p / 'y.mcap').write_bytes(b'\x89MCAP0\r\n\x01\x02') and str(p / 'y.mcap'),
     ['is truncated', 'cut short']),
    (lambda p: _bag(p / 'b', [('/dw', 'std_msgs/msg/Float64')]),
     ['no /joint_states, /location, /guard']),
    (lambda p: _bag(p / 'c', [('/joint_states', 'std_msgs/msg/Float64')]),
     ['/joint_states has type std_msgs/msg/Float64', 'sensor_msgs/msg/JointState']),
    (lambda p: str(p / 'missing'), ['no such bag']),
])
def test_bad_bags_end_with_one_clear_line(tmp_path, make, words):
    r = dogclutch('replay', make(tmp_path))
    assert r.returncode == 2
    assert 'Traceback' not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for w in words:
        assert w in r.stderr


def test_replay_publish_plays_topics_back_with_clock(tmp_path):
    bag, summ, out = demo(tmp_path, 'config/case2.yaml', 'constant')
    # the demo records in its namespace, and playback publishes the names recorded
    ns = out.split('in namespace ', 1)[1].split()[0]
    import rclpy
    rclpy.init()
    try:
        probe = rosutil.Probe('replay_probe', namespace=ns)
        # --delay: playback waits (up to 30 s) until the probe is matched, however busy
        proc = rosutil.Proc('dogclutch', 'replay', bag, '--publish', '--rate', '2.0',
                            '--delay', '30', log_dir=str(tmp_path))
        clock = probe.msgs['clock']
        rosutil.spin_until(probe.node, lambda: probe.msgs['guard'][-1:] == [10] and
                           probe.msgs['joint_states'] and clock and
                           rosutil.stamp_s(clock[-1]) >= summ['t_end'] - 1e-9, timeout=60)
        assert proc.wait(60) == 0, proc.output()
        probe.destroy()
    finally:
        rclpy.shutdown()
    got = [g for g in probe.msgs['guard'] if g]
    assert got == [t['guard'] for t in summ['transitions']]
    clock = [rosutil.stamp_s(c) for c in probe.msgs['clock']]
    assert clock == sorted(clock) and clock[-1] == pytest.approx(summ['t_end'], abs=2e-3)


def test_controller_honours_use_sim_time(tmp_path):
    """Plant at 5x real time; the controller runs on /clock and still engages case 2."""
    bag = tmp_path / 'simtime'
    sim = rosutil.sim_node(str(tmp_path), record=str(bag), real_time_factor=5.0,
                           start_paused=True, exit_on_engaged=True)
    ctl = rosutil.Proc('controller_node', '--ros-args', '--params-file',
                       os.path.join(rosutil.ROOT, 'config/case2.yaml'),
                       '-p', 'use_sim_time:=true', log_dir=str(tmp_path))
    try:
        assert sim.wait(60) == 0, sim.output() + ctl.output()
    finally:
        ctl.stop()
        sim.stop()
    r = dogclutch('replay', str(bag), '--json')
    out = json.loads(r.stdout)
    assert out['outcome'] == 'engaged'
    assert out['t_end'] > 0.1
