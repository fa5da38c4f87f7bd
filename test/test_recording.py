"""sim_node's recording over DDS: a crash, a full disk, no inodes (issue 11, item 6)."""
import os
from pathlib import Path
import signal
import subprocess
import sys

from dogclutch_ros.bag_read import read_messages
import pytest
import rosutil
from rosutil import Probe, spin_until, stamp_s, wait_output

rosutil.isolate()
EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')


@pytest.fixture(scope='module')
def probe():
    import rclpy
    rclpy.init()
    pr = Probe()
    yield pr
    pr.destroy()
    rclpy.shutdown()


@pytest.fixture
def small_fs(tmp_path):
    """Mount a tmpfs of the given size/inodes (needs root; skipped where mount is refused)."""
    mnt = tmp_path / 'fs'
    mnt.mkdir()

    def mount(opts, remount=False):
        r = subprocess.run(['mount', '-t', 'tmpfs', '-o', ('remount,' if remount else '') + opts,
                            'tmpfs', str(mnt)], capture_output=True, text=True)
        if r.returncode:
            pytest.skip(f'cannot mount a small tmpfs here: {r.stderr.strip()}')
        return mnt
    yield mount
    subprocess.run(['umount', str(mnt)], capture_output=True)


def dogclutch(*args):
    return subprocess.run([EXE, *args], capture_output=True, text=True, cwd=rosutil.ROOT,
                          timeout=120)


def assert_opens_everywhere(bag):
    """Open with the mcap reader (CRCs on), mcap_ros2 and rosbags; return /joint_states times."""
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    f = next(Path(bag).glob('*.mcap'))
    with open(f, 'rb') as s:
        mc = [m.log_time for _, ch, m in make_reader(s, validate_crcs=True).iter_messages()
              if ch.topic == '/joint_states']
    ros2 = [m.log_time_ns for m in read_ros2_messages(str(f))
            if m.channel.topic == '/joint_states']
    with AnyReader([Path(bag)]) as r:
        rb = [t for c, t, _ in r.messages() if c.topic == '/joint_states']
    assert mc == ros2 == rb and mc
    return [t * 1e-9 for t in mc]


def test_sigkilled_recording_repaired_opens_in_mcap_and_rosbags(probe, procs, tmp_path):
    bag = tmp_path / 'killed'
    proc = procs(record=str(bag), idle_force=150.0)
    spin_until(probe.node, lambda: probe.msgs['joint_states'] and
               stamp_s(probe.msgs['joint_states'][-1].header.stamp) > 2.5, proc=proc,
               timeout=60)
    t_seen = stamp_s(probe.msgs['joint_states'][-1].header.stamp)
    proc.stop(signal.SIGKILL)
    assert not (bag / 'metadata.yaml').exists()
    unrepaired = [t * 1e-9 for topic, _, t, _ in read_messages(str(bag))
                  if topic == '/joint_states']           # replay reads it as it is
    r = dogclutch('bag-repair', str(bag))
    assert r.returncode == 0 and 'chunks' in r.stdout and 'kept' in r.stdout, r.stderr
    ts = assert_opens_everywhere(bag)
    # at most the last second (and the writer's latency) lost; in order, from the start
    assert ts[0] == pytest.approx(0.001) and ts[-1] > t_seen - 1.2
    assert all(b > a for a, b in zip(ts, ts[1:]))
    assert unrepaired[:len(ts)] == ts


def test_bag_repair_of_a_bad_path_is_one_line(tmp_path):
    (tmp_path / 'x.mcap').write_text('not a bag')
    for path in (tmp_path / 'x.mcap', tmp_path / 'missing'):
        r = dogclutch('bag-repair', str(path))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert 'Traceback' not in r.stderr


def test_full_disk_is_reported_once_and_the_simulation_goes_on(probe, procs, small_fs):
    fs = small_fs('size=400k')
    bag = fs / 'full'
    proc = procs(record=str(bag), idle_force=150.0)
    spin_until(probe.node, lambda: (probe.diag('recording_error') or '') != '', proc=proc,
               timeout=60)
    assert 'No space left on device' in probe.diag('recording_error')
    t_err = stamp_s(probe.msgs['joint_states'][-1].header.stamp)
    spin_until(probe.node, lambda: stamp_s(probe.msgs['joint_states'][-1].header.stamp) >
               t_err + 1.0, proc=proc)                        # the plant still runs
    assert proc.stop() in (0, 1)
    out = proc.output()
    assert out.count('recording stopped') == 1 and 'Traceback' not in out, out
    small_fs('size=4M', remount=True)                         # space again: complete it
    r = dogclutch('bag-repair', str(bag))
    assert r.returncode == 0, r.stderr
    ts = assert_opens_everywhere(bag)
    assert ts[0] == pytest.approx(0.001) and all(b > a for a, b in zip(ts, ts[1:]))


def test_no_inodes_leaves_no_directory_and_a_retry_works(procs, small_fs):
    fs = small_fs('size=4M,nr_inodes=2')             # the bag directory, but not its file
    bag = fs / 'run'
    proc = procs(record=str(bag))
    assert proc.wait(30) == 2
    assert 'cannot create recording' in proc.output() and 'Traceback' not in proc.output()
    assert not bag.exists()
    small_fs('size=4M,nr_inodes=100', remount=True)
    proc = procs(record=str(bag), t_end=0.2, real_time_factor=0.0)
    assert proc.wait(30) == 0, proc.output()
    assert (bag / 'metadata.yaml').exists()


def test_a_summary_that_cannot_be_written_leaves_no_part_file(tmp_path):
    from dogclutch_ros.bag import BagError
    from dogclutch_ros.recorder import _write_json
    path = tmp_path / 'summary.json'
    path.mkdir()                                 # the rename over it fails
    with pytest.raises(BagError, match='cannot write .*summary.json'):
        _write_json(str(path), {'engaged': True})
    assert sorted(p.name for p in tmp_path.iterdir()) == ['summary.json']


def test_a_recording_that_never_left_pause_replays_as_no_steps(procs, tmp_path):
    import json
    bag = tmp_path / 'paused'
    proc = procs(start_paused=True, record=str(bag))
    # the start-up line comes once the recording is open and the start is in it
    wait_output(proc, 'paused (~/pause false starts it), then stepping at 1000 Hz')
    assert proc.stop(signal.SIGINT) == 0, proc.output()
    summary = json.loads((bag / 'summary.json').read_text())
    r = subprocess.run([EXE, 'replay', str(bag)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == '', r.stderr
    assert r.stdout.splitlines() == [
        'paused: a sim_node recording with no steps (stopped before its first tick: while '
        'paused, or in start-up)']
    csv, png = tmp_path / 'c.csv', tmp_path / 'p.png'
    r = subprocess.run([EXE, 'replay', str(bag), '--csv', str(csv), '--plot', str(png)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.splitlines() == [
        'paused: a sim_node recording with no steps (stopped before its first tick: while '
        'paused, or in start-up); no plot', f'  trajectory (header only) written to {csv}']
    assert csv.read_text().startswith('t,x_s,') and len(csv.read_text().splitlines()) == 1
    assert not png.exists()
    r = subprocess.run([EXE, 'replay', str(bag), '--json'], capture_output=True, text=True)
    got = json.loads(r.stdout)
    assert r.returncode == 0 and got.pop('integrity') == 'ok'
    assert {k: v for k, v in got.items() if k not in ('lost', 'damage')} == summary


def test_a_second_signal_while_finishing_says_what_it_leaves(probe, procs, tmp_path):
    bag = tmp_path / 'twice'
    probe.msgs['diagnostics'].clear()            # the module's probe: earlier nodes' too
    proc = procs(record=str(bag), real_time_factor=0.0, idle_force=150.0)
    # a few thousand ticks: finishing (the file's summary, the figures read back) takes
    # long enough that the second signal lands in it
    # its own diagnostics (its bag's): an earlier test's node's last ones can still arrive,
    # and a signal sent at once stopped this node before it could handle one (CI, -2)
    spin_until(probe.node, lambda: probe.diag('recording') == str(bag)
               and float(probe.diag('sim_time_s')) > 3.0, proc=proc)
    proc.p.send_signal(signal.SIGINT)
    wait_output(proc, f'finishing the recording {bag}')
    rc = proc.stop(signal.SIGINT)
    out = proc.output()
    assert sorted(p.name for p in bag.iterdir() if p.suffix in ('.tmp', '.part')) == []
    if rc == 0:                           # it had finished before the second signal
        assert (bag / 'summary.json').exists() and 'second signal' not in out
        return
    line = next(ln for ln in out.splitlines() if ln.startswith('sim_node: second signal'))
    assert rc == 130
    if (bag / 'summary.json').exists():
        assert f'{bag} is complete' in line and f'dogclutch replay {bag}' in line
    else:
        assert 'left incomplete' in line and f'dogclutch bag-repair {bag}' in line
        r = subprocess.run([EXE, 'replay', str(bag)], capture_output=True, text=True)
        assert r.returncode in (0, 1), r.stderr        # read as it is (1: truncated)
        r = subprocess.run([EXE, 'bag-repair', str(bag)], capture_output=True, text=True)
        assert r.returncode == 0 and (bag / 'metadata.yaml').exists(), r.stderr


def test_an_interrupt_while_writing_metadata_or_summary_leaves_no_temporary_file(
        tmp_path, monkeypatch):
    from dogclutch_ros import bag as bagmod, recorder
    from dogclutch_ros.interface import QoS
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    w = bagmod.BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    assert w.write(cid, serialize_message(Float64(data=1.0)), 0)

    def interrupted(*a, **k):
        raise KeyboardInterrupt                  # a second signal, inside the write
    dump = bagmod.yaml.safe_dump

    def into_a_file(data, stream=None, **k):     # metadata.yaml, not the MCAP's own record
        return dump(data, **k) if stream is None else interrupted()
    with monkeypatch.context() as m:
        m.setattr(bagmod.yaml, 'safe_dump', into_a_file)
        with pytest.raises(KeyboardInterrupt):
            w.close()
    with monkeypatch.context() as m:
        m.setattr(recorder.json, 'dump', interrupted)
        with pytest.raises(KeyboardInterrupt):
            recorder._write_json(str(tmp_path / 'b' / 'summary.json'), {'t_end': 0.0})
    assert sorted(p.name for p in (tmp_path / 'b').iterdir()) == ['b_0.mcap']
    r = subprocess.run([EXE, 'bag-repair', str(tmp_path / 'b')], capture_output=True, text=True)
    assert r.returncode == 0 and 'was complete' in r.stdout, r.stderr      # only metadata
    assert (tmp_path / 'b' / 'metadata.yaml').exists()


def test_a_wait_for_output_that_never_comes_fails_naming_it(tmp_path):
    # a hang fails in the deadline with the text and the output so far, not in CI's 90 min
    import time
    proc = rosutil.Proc('python', '-c', 'import time; print("started", flush=True); '
                        'time.sleep(60)', log_dir=str(tmp_path))
    try:
        t0 = time.monotonic()
        with pytest.raises(AssertionError, match="'stepping at' not printed in 1 s") as e:
            wait_output(proc, 'stepping at', timeout=1.0)
        assert time.monotonic() - t0 < 10.0 and 'started' in str(e.value)
    finally:
        proc.stop(signal.SIGKILL)
