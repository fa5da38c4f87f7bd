"""The bag writer and reader without ROS: format, crash tolerance, errors."""
import errno

from dogclutch_ros.bag import BagError, BagWriter, definition
from dogclutch_ros.bag_read import BagReader, read_messages
from dogclutch_ros.interface import QoS
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64


def _bag(tmp_path, n=2500):
    w = BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    for i in range(n):
        assert w.write(cid, serialize_message(Float64(data=float(i))), i * 1_000_000)
    return w


def test_definition_has_dependencies():
    d = definition('sensor_msgs/msg/JointState')
    assert 'MSG: std_msgs/Header' in d and 'MSG: builtin_interfaces/Time' in d


def test_round_trip_and_metadata(tmp_path):
    w = _bag(tmp_path)
    w.close()
    got = [(t, m.data) for _, _, t, m in read_messages(str(tmp_path / 'b'))]
    assert got[0] == (0, 0.0) and got[-1] == (2499_000_000, 2499.0) and len(got) == 2500
    assert 'message_count: 2500' in (tmp_path / 'b' / 'metadata.yaml').read_text()


def test_a_topic_without_messages_is_an_intact_bag(tmp_path):
    w = _bag(tmp_path)
    w.add_topic('/never', 'std_msgs/msg/Float64', QoS().rosbag2())   # counted 0 in the summary
    w.close()
    r = BagReader(str(tmp_path / 'b'))
    assert sum(1 for _ in r.messages()) == 2500 and r.integrity == 'ok', r.damage


def test_truncated_file_gives_what_was_flushed(tmp_path):
    w = BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    for i in range(50):
        w.write(cid, serialize_message(Float64(data=float(i))), i * 1_000_000)
        w.sync()                                            # a chunk per message
    f = tmp_path / 'b' / 'b_0.mcap'
    data = f.read_bytes()                                   # never closed: like SIGKILL
    f.write_bytes(data[:-7])                                # and a torn last record
    got = [m.data for _, _, _, m in read_messages(str(tmp_path / 'b'))]
    assert got == [float(i) for i in range(len(got))] and len(got) >= 45


def test_not_an_mcap_file(tmp_path):
    f = tmp_path / 'x.mcap'
    f.write_text('hello')
    with pytest.raises(BagError, match='not an MCAP file'):
        list(read_messages(str(f)))


def test_refuses_to_overwrite(tmp_path):
    (tmp_path / 'b').mkdir()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(str(tmp_path / 'b'))


class _Full:
    """A file whose writes fail as on a full disk, once ``full`` is set."""

    def __init__(self, f):
        self.f, self.full = f, False

    def write(self, data):
        if self.full:
            self.f.write(data[:len(data) // 2])              # the disk took half of it
            self.f.flush()
            raise OSError(errno.ENOSPC, 'No space left on device')
        return self.f.write(data)

    def __getattr__(self, name):
        return getattr(self.f, name)


def test_disk_full_is_reported_and_earlier_data_kept(tmp_path):
    w = _bag(tmp_path, 20)
    w.sync()
    w._f = _Full(w._f)
    w._f.full = True
    cid = 1
    assert w.write(cid, serialize_message(Float64(data=1.0)), 10**9)   # queued, not yet lost
    w.sync()
    assert not w.write(cid, b'', 0)                                 # from now on refused
    assert 'No space left on device' in w.error
    w.close()                         # space again: the file ends after the last whole chunk
    assert [m.data for _, _, _, m in read_messages(str(tmp_path / 'b'))] == \
        [float(i) for i in range(20)]


def test_disk_work_runs_on_the_writer_thread(tmp_path, monkeypatch):
    """Compression, writes and fsync never run in the caller's (the tick's) thread."""
    import threading
    import zstandard
    from dogclutch_ros import bag
    callers = []

    def spy(real):
        def f(*a, **k):
            callers.append(threading.current_thread())
            return real(*a, **k)
        return f
    monkeypatch.setattr(bag.os, 'fsync', spy(bag.os.fsync))
    monkeypatch.setattr(zstandard, 'compress', spy(zstandard.compress))
    w = BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    for i in range(100):
        assert w.write(cid, serialize_message(Float64(data=float(i))), i * 1_000_000)
        w.sync()                                            # a chunk at every message
    assert len(callers) >= 2 * 100
    assert threading.main_thread() not in callers
    w.close()


def _crashed(tmp_path, chunks=4, per_chunk=100, sizes=None):
    """Write a bag of ``chunks`` whole chunks, not closed (as after SIGKILL); return its writer."""
    from sensor_msgs.msg import JointState
    w = BagWriter(str(tmp_path / 'b'))
    cx = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    cj = w.add_topic('/joint_states', 'sensor_msgs/msg/JointState', QoS(depth=7).rosbag2())
    ends = []
    for c in range(chunks):
        for i in range(c * per_chunk, c * per_chunk + (sizes[c] if sizes else per_chunk)):
            w.write(cx, serialize_message(Float64(data=float(i))), i * 1_000_000)
            w.write(cj, serialize_message(JointState(position=[float(i)])), i * 1_000_000)
        w.sync()
        ends.append((tmp_path / 'b' / 'b_0.mcap').stat().st_size)
    return tmp_path / 'b', ends, w


def _read_everywhere(bag):
    """Values of /x as the mcap reader, mcap_ros2 and rosbags give them (each must open)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    f = bag / 'b_0.mcap'
    with open(f, 'rb') as s:
        r = make_reader(s, validate_crcs=True)
        summ = r.get_summary()
        r = make_reader(s, decoder_factories=[DecoderFactory()], validate_crcs=True)
        mc = [m.data for _, ch, _, m in r.iter_decoded_messages() if ch.topic == '/x']
    ros2 = [m.ros_msg.data for m in read_ros2_messages(str(f)) if m.channel.topic == '/x']
    with AnyReader([bag]) as r:
        got = [r.deserialize(raw, c.msgtype).data for c, _, raw in r.messages()
               if c.topic == '/x']
        counts = {c.topic: c.msgcount for c in r.connections}
    assert mc == ros2 == got
    assert counts == {'/x': len(got), '/joint_states': len(got)}
    assert summ.statistics.message_count == 2 * len(got)
    return got


@pytest.mark.parametrize('cut', ['none', 'in_last_chunk', 'in_last_indexes', 'at_boundary'])
def test_repair_makes_a_crashed_bag_readable_by_mcap_and_rosbags(tmp_path, cut):
    from dogclutch_ros.bag import repair
    bag, ends, _ = _crashed(tmp_path)
    f = bag / 'b_0.mcap'
    data = f.read_bytes()
    keep = {'none': (ends[-1], 4), 'in_last_chunk': (ends[-2] + 100, 3),
            'in_last_indexes': (ends[-1] - 20, 4), 'at_boundary': (ends[-2], 3)}[cut]
    f.write_bytes(data[:keep[0]])
    from mcap.reader import make_reader
    with open(f, 'rb') as s, pytest.raises(Exception):      # why repair exists
        list(make_reader(s).iter_messages())
    line = repair(str(bag))
    assert f'{keep[1]} chunks, {2 * 100 * keep[1]} messages' in line
    assert _read_everywhere(bag) == [float(i) for i in range(100 * keep[1])]
    assert repair(str(bag)).endswith(f'was complete; {keep[1]} chunks, '
                                     f'{200 * keep[1]} messages, '
                                     f'{(100 * keep[1] - 1) * 1e-3:.3f} s kept')


def test_repair_of_a_file_path_repairs_that_file_not_another_in_its_folder(tmp_path):
    """``bag-repair DIR/b.mcap`` beside a crashed ``DIR/a.mcap`` completes b, leaves a."""
    from dogclutch_ros.bag import repair
    bag, ends, _ = _crashed(tmp_path, chunks=2)
    f = bag / 'b_0.mcap'
    f.write_bytes(f.read_bytes()[:ends[-1] - 20])           # crashed, a torn index
    other = bag / 'a.mcap'                                  # sorts first in the folder
    other.write_bytes(f.read_bytes()[:ends[0] + 100])
    before = other.read_bytes()
    line = repair(str(f))
    assert other.read_bytes() == before, 'repaired the other file of the folder'
    assert '2 chunks, 400 messages' in line, line
    assert 'path: b_0.mcap' in (bag / 'metadata.yaml').read_text()
    other.unlink()
    assert _read_everywhere(bag) == [float(i) for i in range(200)]


@pytest.mark.parametrize('cut', [50, 500, -300, -30, -5])
def test_repair_redoes_a_close_cut_short(tmp_path, cut):
    """The disk filled up while close wrote the summary: bag-repair writes it again."""
    from dogclutch_ros.bag import repair
    bag, _, w = _crashed(tmp_path, chunks=2)
    f = bag / 'b_0.mcap'
    size = f.stat().st_size
    w.close()
    data = f.read_bytes()
    f.write_bytes(data[:size + cut if cut > 0 else cut])   # inside metadata / summary / footer
    assert '2 chunks, 400 messages' in repair(str(bag))
    assert _read_everywhere(bag) == [float(i) for i in range(200)]


def _flip(bag, at):
    """Flip one bit of the bag's file at byte ``at``; return the file's path."""
    f = bag / 'b_0.mcap'
    data = bytearray(f.read_bytes())
    data[at] ^= 0x10
    f.write_bytes(bytes(data))
    return f


@pytest.mark.parametrize('closed', [False, True])
def test_repair_sets_a_corrupt_chunk_aside_and_keeps_the_chunks_after_it(tmp_path, closed):
    """A bit flipped inside a chunk loses that chunk only, on a crashed or a closed bag."""
    from dogclutch_ros.bag import repair
    from dogclutch_ros.bag_read import BagReader
    bag, ends, w = _crashed(tmp_path, sizes=(100, 100, 50, 100))    # unequal: counts checked
    if closed:
        w.close()
    f = _flip(bag, ends[1] + 200)                            # inside the third chunk
    line = repair(str(bag))
    assert '3 chunks, 600 messages' in line and 'set aside 1 corrupt chunk' in line, line
    assert 'was complete' not in line and 'dropped' not in line
    kept = [float(i) for i in (*range(200), *range(300, 400))]          # chunk 3: 200-249
    assert _read_everywhere(bag) == kept
    assert len(f.read_bytes()) >= ends[-1]                   # its bytes are still there
    r = BagReader(str(bag))
    got = [m.data for topic, _, _, m in r.messages() if topic == '/x']
    assert got == kept
    assert r.integrity == 'corrupt' and 'bag-repair set aside' in r.describe()
    assert [(x.t_start_ns, x.t_end_ns) for x in r.lost] == [(199_000_000, 300_000_000)]
    again = repair(str(bag))                                # the same, nothing lost
    assert again.endswith('was complete; 3 chunks, 600 messages, 0.399 s kept'), again
    assert _read_everywhere(bag) == kept


def test_repair_drops_a_corrupt_last_chunk_of_a_crashed_bag(tmp_path):
    """Nothing intact after it: the torn end a crash leaves, dropped (not set aside)."""
    from dogclutch_ros.bag import repair
    bag, ends, _ = _crashed(tmp_path, chunks=3)
    _flip(bag, ends[1] + 200)                                # inside the last chunk
    line = repair(str(bag))
    assert '2 chunks, 400 messages' in line and 'dropped a corrupt chunk' in line, line
    assert 'set aside' not in line
    assert _read_everywhere(bag) == [float(i) for i in range(200)]


def test_repair_refuses_to_cut_a_bag_whose_damage_intact_chunks_follow(tmp_path):
    """A record's length damaged mid-file: cutting there would lose what follows; untouched."""
    from dogclutch_ros.bag import BagError, repair
    bag, ends, w = _crashed(tmp_path)
    w.close()
    f = bag / 'b_0.mcap'
    data = bytearray(f.read_bytes())
    data[ends[1] + 1 + 5] ^= 0x40                            # the third chunk's length
    f.write_bytes(bytes(data))
    with pytest.raises(BagError, match='an intact chunk follows at byte'):
        repair(str(bag))
    assert f.read_bytes() == bytes(data)


def test_closed_bag_reads_everywhere(tmp_path):
    w = BagWriter(str(tmp_path / 'b'))
    cx = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    cj = w.add_topic('/joint_states', 'sensor_msgs/msg/JointState', QoS().rosbag2())
    from sensor_msgs.msg import JointState
    for i in range(300):
        w.write(cx, serialize_message(Float64(data=float(i))), i * 1_000_000)
        w.write(cj, serialize_message(JointState(position=[float(i)])), i * 1_000_000)
        if i == 100:
            w.sync()
    w.close()                                               # the last chunk only in memory
    assert _read_everywhere(tmp_path / 'b') == [float(i) for i in range(300)]


@pytest.mark.parametrize('depth', [0, 2])
def test_cannot_create_leaves_no_directory(tmp_path, monkeypatch, depth):
    from dogclutch_ros import bag
    path = tmp_path.joinpath(*['sub'] * depth, 'b')

    def no_inodes(*a, **k):
        raise OSError(errno.ENOSPC, 'No space left on device')
    monkeypatch.setattr(bag, 'open', no_inodes, raising=False)
    with pytest.raises(BagError, match='No space left on device'):
        BagWriter(str(path))
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    BagWriter(str(path)).close()                            # the retry works
    assert (path / 'metadata.yaml').exists()


def test_a_stalled_disk_delays_the_writer_but_never_the_caller(tmp_path, monkeypatch):
    import threading
    from dogclutch_ros import bag
    stall = threading.Event()
    real = bag.os.fsync
    monkeypatch.setattr(bag.os, 'fsync', lambda fd: stall.wait() and real(fd))
    w = BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    for i in range(30):                                     # 30 chunks while fsync hangs
        assert w.write(cid, serialize_message(Float64(data=float(i))), i * 1_000_000)
        w._hand_over(0.0)
    assert w.error is None
    stall.set()
    w.close()
    assert [m.data for _, _, _, m in read_messages(str(tmp_path / 'b'))] == \
        [float(i) for i in range(30)]


def test_too_far_behind_stops_recording_once(tmp_path, monkeypatch):
    import threading
    from dogclutch_ros import bag
    stall = threading.Event()
    real = bag.os.fsync
    monkeypatch.setattr(bag.os, 'fsync', lambda fd: stall.wait() and real(fd))
    monkeypatch.setattr(BagWriter, 'BEHIND', 1000)
    w = BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', QoS().rosbag2())
    ok = []
    for i in range(100):
        ok.append(w.write(cid, serialize_message(Float64(data=float(i))), i * 1_000_000))
        w._hand_over(0.0)
    assert ok[0] and not ok[-1] and 'behind' in w.error
    stall.set()
    w.close()
    got = [m.data for _, _, _, m in read_messages(str(tmp_path / 'b'))]
    assert got == [float(i) for i in range(len(got))] and 0 < len(got) < 100


def test_repair_of_a_damaged_schema_record_is_one_error_and_leaves_the_bag(tmp_path):
    from dogclutch_ros.bag import BagError, repair
    bag, ends, _ = _crashed(tmp_path, chunks=2)
    f = bag / 'b_0.mcap'
    data = bytearray(f.read_bytes())
    pos = 8
    while data[pos] != 0x03:                      # the first top-level Schema record
        pos += 9 + int.from_bytes(data[pos + 1:pos + 9], 'little')
    data[pos + 9 + 2:pos + 9 + 6] = b'\xff\xff\xff\x7f'     # its name's length, past the end
    f.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r'the schema record at byte \d+ is damaged'):
        repair(str(bag))
    assert f.read_bytes() == bytes(data)
