"""The bag writer and reader without ROS: format, crash tolerance, errors."""
import errno

from dogclutch_ros.bag import BagError, BagWriter, definition, qos_profile, read_messages
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64


def _bag(tmp_path, n=2500):
    w = BagWriter(str(tmp_path / 'b'))
    cid = w.add_topic('/x', 'std_msgs/msg/Float64', qos_profile())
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


def test_truncated_file_gives_what_was_flushed(tmp_path, monkeypatch):
    monkeypatch.setattr(BagWriter, 'FLUSH_PERIOD', 0.0)      # flush at every message
    w = _bag(tmp_path, 50)
    f = tmp_path / 'b' / 'b_0.mcap'
    data = f.read_bytes()                                   # never closed: like SIGKILL
    f.write_bytes(data[:-7])                                # and a torn last record
    got = [m.data for _, _, _, m in read_messages(str(tmp_path / 'b'))]
    assert got == [float(i) for i in range(len(got))] and len(got) >= 45
    del w


def test_not_an_mcap_file(tmp_path):
    f = tmp_path / 'x.mcap'
    f.write_text('hello')
    with pytest.raises(BagError, match='not an MCAP file'):
        list(read_messages(str(f)))


def test_refuses_to_overwrite(tmp_path):
    (tmp_path / 'b').mkdir()
    with pytest.raises(BagError, match='already exists'):
        BagWriter(str(tmp_path / 'b'))


def test_disk_full_is_reported_and_earlier_data_kept(tmp_path, monkeypatch):
    monkeypatch.setattr(BagWriter, 'FLUSH_PERIOD', 0.0)
    w = _bag(tmp_path, 20)

    def full(*a, **k):
        raise OSError(errno.ENOSPC, 'No space left on device')
    monkeypatch.setattr(w._w, 'add_message', full)
    assert not w.write(0, b'', 0)
    assert 'No space left on device' in w.error
    assert len(list(read_messages(str(tmp_path / 'b')))) >= 19
