"""
The shaft torques a recording's plant held, as ``dogclutch replay`` and ``--force-from`` read them.

Both read them through one reader (replay.RecordedInputs), so the same bag never gives the
figures one torque and the forced replay another.
"""
import json
import os
import subprocess
import sys

from conftest import CONFIG
from dogclutch_ros import quality, replay, rig
from dogclutch_ros.bag import BagWriter
from dogclutch_ros.core import from_values, load_file, Simulator
from dogclutch_ros.interface import QoS
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8

EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
MS = 1_000_000                   # ns


def _bag(path, applied=(), commands=(), config='back_taper.yaml', location=1, states=True):
    """
    Write a sim_node-like recording of three 1 ms ticks with a force of 150 N.

    Its states are ``config``'s under that force and the file's torques (engaged where the
    first ``location`` is l4), so the file replays it.  ``applied``: (stamp [ns], T_s, T_g)
    on applied_inputs; ``commands``: (t [ns], names, efforts) on joint_commands.  ``location``
    None: a rig's bag (no location, guard); ``states`` False: joint_states holds the force
    alone.
    """
    w = BagWriter(str(path))
    cid = {t: w.add_topic(t, ty, QoS().rosbag2()) for t, ty in (
        ('/location', 'std_msgs/msg/UInt8'), ('/guard', 'std_msgs/msg/UInt8'),
        ('/joint_states', 'sensor_msgs/msg/JointState'),
        ('/applied_inputs', 'sensor_msgs/msg/JointState'),
        ('/joint_commands', 'sensor_msgs/msg/JointState'))}
    msgs = [] if location is None else [(0, '/location', UInt8(data=location)),
                                        (0, '/guard', UInt8(data=0))]
    for t, T_s, T_g in applied:
        m = JointState(name=['sleeve_axial', 'sleeve', 'gear'], effort=[150.0, T_s, T_g])
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
        msgs.append((t, '/applied_inputs', m))
    for t, names, efforts in commands:
        msgs.append((t, '/joint_commands', JointState(name=names, effort=efforts)))
    p = from_values(load_file(os.path.join(CONFIG, config)))
    sim = Simulator(p.replace(start_engaged=p.start_engaged or location == 4))
    for i in (1, 2, 3):
        sim.advance(i * MS * 1e-9 - sim.state.t, 150.0, T_s=p.T_s, T_g=p.T_g)
        pos, vel, _ = rig.joint_values(sim, 150.0, p.T_s, p.T_g) if states else ([], [], 0)
        msgs.append((i * MS, '/joint_states', JointState(position=pos, velocity=vel,
                                                         effort=[150.0])))
    for t, topic, m in sorted(msgs, key=lambda m: m[0]):      # in log-time order
        w.write(cid[topic], serialize_message(m), t)
    w.close()
    return str(path)


def _replayed_torques(bag, monkeypatch):
    """Return [(t_end, T_s, T_g)] of the ticks as replay's figures took them."""
    seen = []
    step = quality.ShiftQuality.step

    def spy(self, s, F, T_s, T_g, tick=True):
        seen.append((s.t, T_s, T_g))
        return step(self, s, F, T_s, T_g, tick)
    monkeypatch.setattr(quality.ShiftQuality, 'step', spy)
    replay.load(bag)
    return seen


def test_replay_and_force_from_take_the_same_torques_in_every_tick(tmp_path, monkeypatch):
    # a change stamped inside the tick (1, 2] ms holds from the next tick on, for both
    bag = _bag(tmp_path / 'b', applied=[(0, 0.0, 0.0), (3 * MS // 2, 50.0, -5.0)])
    forced = [(t1, T_s, T_g) for _, t1, _, T_s, T_g in replay.force_history(bag).ticks]
    assert forced == [(pytest.approx(0.001), 0.0, 0.0), (pytest.approx(0.002), 0.0, 0.0),
                      (pytest.approx(0.003), 50.0, -5.0)]
    assert _replayed_torques(bag, monkeypatch) == forced


def test_a_change_at_a_ticks_start_holds_over_that_tick(tmp_path, monkeypatch):
    bag = _bag(tmp_path / 'b', applied=[(0, 0.0, 0.0), (2 * MS, 50.0, -5.0)])
    forced = [(t1, T_s, T_g) for _, t1, _, T_s, T_g in replay.force_history(bag).ticks]
    assert [T for _, T, _ in forced] == [0.0, 0.0, 50.0]
    assert _replayed_torques(bag, monkeypatch) == forced


def _force_from(bag, params='back_taper.yaml'):
    return subprocess.run([EXE, 'simulate', '--params', os.path.join(CONFIG, params),
                           '--force-from', bag, '--json'],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('effort', [0.0, 30.0])
def test_an_old_recording_that_commands_a_torque_is_refused_by_force_from(tmp_path, effort):
    # before applied_inputs: the commands are all it has; a torque of 0 is commanded too
    # (the file's T_s is 200 N m: taking the file's would replay another engagement)
    bag = _bag(tmp_path / 'b', commands=[(0, ['sleeve_axial', 'sleeve'], [150.0, effort])])
    r = _force_from(bag)
    assert r.returncode == 2 and r.stdout == '', r.stdout + r.stderr
    err = r.stderr.strip()
    assert '\n' not in err and 'Traceback' not in err, err
    assert 'applied_inputs' in err and 'cannot be replayed' in err and bag in err, err


def test_an_old_recording_of_force_commands_only_replays_on_the_files_torques(tmp_path):
    bag = _bag(tmp_path / 'b', commands=[(0, ['sleeve_axial'], [150.0])])
    assert [h[3:] for h in replay.force_history(bag).ticks] == [(None, None)] * 3
    assert _force_from(bag).returncode == 0


def test_force_from_refuses_a_parameter_file_of_other_initial_conditions(tmp_path):
    # the same forces from another start are another engagement: refused as replay refuses
    # it, for the default file too (simulate's --params when none is given)
    bag = _bag(tmp_path / 'b', commands=[(0, ['sleeve_axial'], [150.0])])
    for given in (['--params', os.path.join(CONFIG, 'case2.yaml')], []):
        r = subprocess.run([EXE, 'simulate', *given, '--force-from', bag], capture_output=True,
                           text=True, timeout=120)
        err = r.stderr.strip()
        assert r.returncode == 2 and r.stdout == '' and '\n' not in err, r.stdout + err
        assert 'does not match' in err and bag in err and 'Traceback' not in err, err
        assert ('case2.yaml' if given else 'default.yaml') in err, err


def test_force_from_starts_engaged_where_the_plant_announced_it(tmp_path):
    # dogclutch demo's full_shift starts default.yaml (no start_engaged) engaged: the
    # recording's first location is l4, and replay and --force-from both start there
    bag = _bag(tmp_path / 'b', commands=[(0, ['sleeve_axial'], [150.0])],
               config='default.yaml', location=4)
    r = _force_from(bag, 'default.yaml')
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)['time_in_location_s']['l4'] == pytest.approx(3e-3), r.stdout


def test_force_from_replays_a_rigs_bag_on_the_file_as_given(tmp_path):
    # a rig's states are measured (noise, other initial conditions): nothing to refuse
    bag = _bag(tmp_path / 'b', commands=[(0, ['sleeve_axial'], [150.0])], location=None)
    assert _force_from(bag, 'case2.yaml').returncode == 0


def test_a_recording_without_states_is_refused_by_the_start_check_in_one_line(tmp_path):
    bag = _bag(tmp_path / 'b', commands=[(0, ['sleeve_axial'], [150.0])], states=False)
    r = _force_from(bag)
    err = r.stderr.strip()
    assert r.returncode == 2 and '\n' not in err and 'Traceback' not in err, err
    assert 'lacks the positions' in err and bag in err, err
