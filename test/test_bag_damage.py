"""
Damaged bags: a real sim_node recording, bit-flipped, cut short and with broken zstd data.

``dogclutch replay`` of any damaged copy either gives exactly the numbers of the intact bag
(exit 0) or names the damage (exit 1 with what could be read, or 2): never a traceback, and
never other numbers with exit 0.
"""
import contextlib
import io
import json
import os
import random
import struct
import subprocess
import sys

from dogclutch_ros import cli
from dogclutch_ros.bag import BagWriter
from dogclutch_ros.bag_read import BagReader
from dogclutch_ros.interface import QoS
from mcap.data_stream import ReadDataStream
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
import pytest
import rosutil

rosutil.isolate()
EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
STATE = ('integrity', 'lost', 'damage')
CHUNKS = 5                                   # of the re-chunked copy


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Record case 2 with sim_node; write its messages again in one and in CHUNKS chunks."""
    d = tmp_path_factory.mktemp('bags')
    rec = str(d / 'case2')
    proc = rosutil.sim_node(str(d), record=rec, idle_force=150.0, real_time_factor=0.0,
                            exit_on_engaged=True, rate_hz=250.0)   # 400 messages: fast
    assert proc.wait(60) == 0, proc.output()
    proc.stop()
    msgs = list(BagReader(rec).messages(raw=True))
    out = {'dir': d}
    for name, n in (('one', 1), ('multi', CHUNKS)):
        w = BagWriter(str(d / name))
        cids = {}
        for i, (topic, typ, t, data) in enumerate(msgs):
            if topic not in cids:
                cids[topic] = w.add_topic(topic, typ, QoS().rosbag2())
            # a chunk closes when a write finds FLUSH_PERIOD passed: every len/n messages
            w.FLUSH_PERIOD = 0.0 if n > 1 and (i + 1) % (len(msgs) // n + 1) == 0 else 1e9
            assert w.write(cids[topic], data, t)
        w.close()
        out[name] = str(d / name / f'{name}_0.mcap')
        assert len(chunks(read(out[name]))) == n
    return out


def read(path):
    with open(path, 'rb') as f:
        return f.read()


def records(data):
    """``[(offset, opcode, length)]`` of the file's records, data and summary section."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op, n = struct.unpack_from('<BQ', data, pos)
        out.append((pos, op, n))
        pos += 9 + n
    return out


def chunks(data):
    """``[(offset, length, Chunk)]``, read with the mcap library (the test's oracle)."""
    return [(p, n, Chunk.read(ReadDataStream(io.BytesIO(data[p + 9:p + 9 + n]))))
            for p, op, n in records(data) if op == 0x06]


def replay(path, *args):
    """``dogclutch replay PATH --json`` in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(['replay', path, '--json', *args])   # an exception fails the test
    return code, out.getvalue(), err.getvalue()


def numbers(stdout):
    return {k: v for k, v in json.loads(stdout).items() if k not in STATE}


def judge(code, out, err, good):
    """Return the kind of outcome; raise AssertionError for a forbidden one."""
    lines = err.strip().splitlines()
    if code == 0:
        assert json.loads(out)['integrity'] == 'ok' and not err
        assert numbers(out) == good, 'exit 0 with other numbers'
        return 'same numbers, exit 0'
    assert len(lines) == 1 and 'Traceback' not in err, err
    if code == 1:
        got = json.loads(out)
        assert got['integrity'] in ('truncated', 'corrupt') and got['damage'], got
        assert lines[0].startswith('dogclutch: warning: ') and got['integrity'] in lines[0]
        return f'{got["integrity"]}, summary of the rest, exit 1'
    assert code == 2 and lines[0].startswith('dogclutch: error: '), (code, err)
    assert any(w in lines[0] for w in ('truncated', 'corrupt', 'not an MCAP file')), err
    return 'nothing usable, exit 2'


def damaged_copies(data):
    """Yield ``(label, bytes)``: bit flips, truncations and zstd damage (fixed seeds)."""
    rng = random.Random(11)
    recs = records(data)
    index_recs = [r for r in recs if r[1] == 0x07]
    for pos, op, n in [r for r in recs if r[1] != 0x07] + rng.sample(index_recs, 10):
        picks = [pos + rng.randrange(9) for _ in range(2)]            # opcode and length
        picks += [pos + 9 + rng.randrange(n) for _ in range(2 if n else 0)]
        if op == 0x06:
            picks += [pos + 9 + rng.randrange(44) for _ in range(8)]   # chunk header fields
            picks += [pos + 53 + rng.randrange(n - 44) for _ in range(15)]   # zstd data
        for at in picks:
            yield f'flip {at} in 0x{op:02x}@{pos}', flip(data, at, rng.randrange(8))
    tail = list(range(4)) + rng.sample(range(len(data) - 37, len(data)), 12)
    for at in tail:                                                   # magic and footer
        yield f'flip {at} (magic/footer)', flip(data, at, rng.randrange(8))
    for at in rng.sample(range(len(data)), 30):
        yield f'flip {at} (anywhere)', flip(data, at, rng.randrange(8))
    cuts = rng.sample(range(len(data)), 30) + rng.sample([p for p, _, _ in recs], 20)
    for at in cuts + [8, 9, len(data) - 1]:
        yield f'cut at {at}', data[:at]
    for pos, n, ch in chunks(data):
        body = pos + n + 9 - len(ch.data)                 # where the zstd data start
        yield f'zeros in zstd @{pos}', splice(data, body + len(ch.data) // 2, b'\0' * 16)
        yield f'random zstd @{pos}', splice(data, body, rng.randbytes(len(ch.data)))
        yield f'zstd frame of other data @{pos}', splice(
            data, body, other_frame(ch, len(ch.data)))
        yield f'compression name @{pos}', splice(data, body - 12, b'zstx')


def flip(data, at, bit):
    b = bytearray(data)
    b[at] ^= 1 << bit
    return bytes(b)


def splice(data, at, new):
    return data[:at] + new + data[at + len(new):]


def other_frame(ch, n):
    """Return a valid zstd frame of other content, ``n`` B: it decompresses, fails the CRC."""
    import zstandard
    raw = bytearray(zstandard.decompress(ch.data))
    raw[len(raw) // 2] ^= 0xff
    for level in range(1, 20):
        out = zstandard.compress(bytes(raw), level)
        if len(out) <= n:
            return out + b'\0' * (n - len(out))
    pytest.skip('no zstd frame of the same size')


def test_replay_of_damaged_copies_never_exits_0_with_other_numbers(bags, tmp_path):
    """Hundreds of damaged copies of a 5-chunk recording: same numbers or named damage."""
    code, out, err = replay(bags['multi'])
    assert code == 0, err
    good = numbers(out)
    assert good['outcome'] == 'engaged' and len(good['transitions']) >= 4
    tally, flips = {}, 0
    path = str(tmp_path / 'bad.mcap')
    for label, data in damaged_copies(read(bags['multi'])):
        with open(path, 'wb') as f:
            f.write(data)
        try:
            kind = judge(*replay(path), good)
        except AssertionError as e:
            raise AssertionError(f'{label}: {e}') from None
        tally[kind] = tally.get(kind, 0) + 1
        flips += label.startswith('flip')
    print(f'\n{sum(tally.values())} damaged copies ({flips} bit flips):', tally)
    assert flips >= 350
    assert tally.get('corrupt, summary of the rest, exit 1', 0) > 100    # the rest is read
    assert tally.get('truncated, summary of the rest, exit 1', 0) > 20


def test_corrupt_chunk_is_skipped_and_reported_with_its_time_range(bags, tmp_path):
    data = read(bags['multi'])
    pos, n, ch = chunks(data)[2]
    path = str(tmp_path / 'c.mcap')
    with open(path, 'wb') as f:
        f.write(flip(data, pos + n - 40, 3))                  # inside its zstd data
    code, out, err = replay(path)
    got = json.loads(out)
    assert code == 1 and got['integrity'] == 'corrupt'
    assert [(x['t_start'], x['t_end']) for x in got['lost']] == [
        (ch.message_start_time * 1e-9, ch.message_end_time * 1e-9)]
    assert f'byte {pos}: chunk' in got['lost'][0]['reason'] and 'corrupt' in err
    lost = sum(isinstance(m, Message) for m in breakup_chunk(ch))
    every = list(BagReader(bags['multi']).messages(raw=True))
    bag = BagReader(path)
    rest = list(bag.messages(raw=True))
    assert len(rest) == len(every) - lost and set(rest) <= set(every)
    assert bag.integrity == 'corrupt' and len(bag.damage) == 1


def test_first_chunk_lost_the_summary_still_names_the_channels(bags, tmp_path):
    data = read(bags['multi'])
    pos, n, ch = chunks(data)[0]                # it holds all schema and channel records
    path = str(tmp_path / 'first.mcap')
    with open(path, 'wb') as f:
        f.write(flip(data, pos + n // 2, 0))
    code, out, _ = replay(path)
    got = json.loads(out)
    assert code == 1 and len(got['lost']) == 1
    assert got['lost'][0]['t_end'] == ch.message_end_time * 1e-9
    assert got['t_end'] == numbers(replay(bags['multi'])[1])['t_end']


def test_cut_inside_its_only_chunk_is_truncated_not_not_a_recording(bags, tmp_path):
    data = read(bags['one'])
    (pos, n, ch), = chunks(data)
    path = tmp_path / 'cut.mcap'
    path.write_bytes(data[:pos + n // 2])
    r = subprocess.run([EXE, 'replay', str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert 'truncated' in r.stderr and 'cut short' in r.stderr
    assert 'not a sim_node recording' not in r.stderr


def test_cut_mid_file_gives_the_complete_chunks_and_says_what_is_missing(bags, tmp_path):
    data = read(bags['multi'])
    cs = chunks(data)
    pos, n, ch = cs[3]
    path = str(tmp_path / 'mid.mcap')
    with open(path, 'wb') as f:
        f.write(data[:pos + 100])
    code, out, err = replay(path)
    got = json.loads(out)
    assert code == 1 and got['integrity'] == 'truncated' and 'cut short' in err
    assert got['lost'] == [{'t_start': ch.message_start_time * 1e-9,
                            't_end': ch.message_end_time * 1e-9, 'reason': got['damage'][0]}]
    assert got['t_end'] == cs[2][2].message_end_time * 1e-9      # the last complete chunk
    # cut between records, as a crash leaves it: what follows is unknown
    with open(path, 'wb') as f:
        f.write(data[:pos])
    code, out, err = replay(path)
    got = json.loads(out)
    assert got['integrity'] == 'truncated' and got['lost'][0]['t_end'] is None
    t_last = cs[2][2].message_end_time * 1e-9
    assert got['lost'][0]['t_start'] == t_last
    # the warning says from when, not a length: '0.5000 s to end' read as 0.5 s lost
    assert f'messages lost: after {t_last:.4f} s;' in err, err


def test_force_from_a_damaged_bag_is_an_error_naming_the_damage(bags, tmp_path):
    data = read(bags['multi'])
    pos, n, _ = chunks(data)[1]
    path = tmp_path / 'f.mcap'
    path.write_bytes(flip(data, pos + n - 30, 5))
    cfg = os.path.join(rosutil.ROOT, 'config', 'case2.yaml')
    r = subprocess.run([EXE, 'simulate', '--params', cfg, '--force-from', str(path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and 'corrupt' in r.stderr
    assert f'byte {pos}: chunk' in r.stderr
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(['simulate', '--params', cfg, '--force-from', bags['multi']]) == 0


def _file(p, content):
    p.write_bytes(content)
    return p


@pytest.mark.parametrize('make,words', [
    (lambda p: (p / 'd').mkdir() or p / 'd', ['holds no .mcap file']),
    (lambda p: _file(p / 'e.mcap', b''), ['is empty']),
    (lambda p: _file(p / 'g.mcap', random.Random(3).randbytes(5000)), ['not an MCAP file']),
    (lambda p: _file(p / 'm.mcap', b'\x89MCAP0\r\n'), ['truncated', 'cut short']),
    (lambda p: (p / 'b' / 'b_0.mcap').mkdir(parents=True) or p / 'b', ['cannot read']),
    (lambda p: '/dev/null', ['not a bag directory or an .mcap file']),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, make, words):
    path = str(make(tmp_path))
    code, out, err = replay(path)
    assert code == 2 and not out and len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err
    if path.endswith(('g.mcap', 'null')):           # and through the console script
        r = subprocess.run([EXE, 'replay', path], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stderr == err


@pytest.mark.skipif(os.geteuid() == 0, reason='root reads any file')
def test_unreadable_file_is_one_line(bags, tmp_path):
    p = tmp_path / 'locked.mcap'
    p.write_bytes(read(bags['multi']))
    p.chmod(0)
    code, out, err = replay(str(p))
    assert code == 2 and 'Permission denied' in err


def test_a_damaged_bag_warns_when_the_reader_of_stdout_has_gone(bags, tmp_path):
    # `dogclutch replay BAG | head -1`: the summary meets a closed pipe, the warning still comes
    data = read(bags['multi'])
    path = tmp_path / 'cut.mcap'
    path.write_bytes(data[:len(data) * 2 // 3])
    for extra in ([], ['--csv', '-'], ['--json']):
        r_out, w_out = os.pipe()
        os.close(r_out)
        p = subprocess.Popen([EXE, 'replay', str(path), *extra], stdout=w_out,
                             stderr=subprocess.PIPE)
        os.close(w_out)
        err = p.communicate(timeout=120)[1].decode()
        lines = err.strip().splitlines()
        assert p.returncode == 141 and len(lines) == 1, (extra, p.returncode, err)
        assert lines[0].startswith('dogclutch: warning: ') and 'truncated' in lines[0], err


def test_a_damaged_bag_and_an_output_that_cannot_be_written_is_one_line(bags, tmp_path):
    # the write's error is the one line (exit 2); the warning comes with a summary only
    data = read(bags['multi'])
    path = tmp_path / 'cut.mcap'
    path.write_bytes(data[:len(data) * 2 // 3])
    r = subprocess.run([EXE, 'replay', str(path), '--csv', '/dev/full'], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2 and not r.stdout, r.stderr
    assert r.stderr.splitlines() == [
        "dogclutch: error: [Errno 28] No space left on device: '/dev/full'"]
