"""
rosbag2-compatible MCAP bags: writer for the node, crash-tolerant reader for the tools.

No rclpy here: messages arrive serialized (CDR, as rclpy's ``serialize_message`` gives
them).  A bag is a directory like ``ros2 bag record -o PATH`` makes: ``PATH/PATH_0.mcap``
and, once closed cleanly, ``PATH/metadata.yaml``.  Chunks are closed at least once a second
and written and fsynced by a writer thread, so after SIGKILL or power loss at most the last
second is missing; :func:`repair` (``dogclutch bag-repair``) completes such a file.
"""
from array import array
import ctypes
import io
import os
import queue
import re
import struct
import sys
import threading
import time
import zlib

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)
import yaml
import zstandard

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEP = '=' * 80


class BagError(Exception):
    """A bag cannot be written or read; the message says what and where."""


def _share_dirs():
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [os.path.join(p, 'share') for p in prefixes + [sys.prefix]]


def _msg_text(pkg, name):
    for share in _share_dirs():
        path = os.path.join(share, pkg, 'msg', name + '.msg')
        if os.path.isfile(path):
            with open(path, encoding='utf-8') as f:
                return f.read()
    raise BagError(f'message definition {pkg}/msg/{name} not found under {_share_dirs()}')


def definition(type_name):
    """Return the ros2msg schema text of ``pkg/msg/Name`` with all its dependencies."""
    pkg, _, name = type_name.split('/')
    out, seen, todo = [], set(), [(pkg, name)]
    while todo:
        pkg, name = todo.pop(0)
        if (pkg, name) in seen:
            continue
        seen.add((pkg, name))
        text = _msg_text(pkg, name)
        if out:
            out.append(f'{_SEP}\nMSG: {pkg}/{name}')
        out.append(text.rstrip('\n'))
        for line in text.splitlines():
            parts = line.split('#', 1)[0].split()
            if len(parts) < 2 or '=' in parts[1]:    # blank, comment or a constant
                continue
            typ = re.sub(r'\[.*\]$', '', parts[0])
            typ = re.sub(r'<=\d+$', '', typ)
            if typ in _PRIMITIVES:
                continue
            parts = typ.split('/')
            todo.append((parts[0], parts[-1]) if len(parts) > 1 else (pkg, parts[0]))
    return '\n'.join(out) + '\n'


_MAGIC = b'\x89MCAP0\r\n'
_RECORD = struct.Struct('<BQ')                   # opcode, length of what follows
# bag-repair turns a corrupt chunk with intact framing into this private record (MCAP keeps
# 0x80-0xff for them; every reader skips records it does not know), so the chunks after
# it stay in the file and its bytes are kept for whoever can still recover some of them
SET_ASIDE = 0x80
_MESSAGE = struct.Struct('<BQHIQQ')              # + channel, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct('<QQQI')             # start, end, uncompressed size and CRC


def _big_buffers_to_the_os():
    """
    Have glibc mmap every allocation above 256 kB, so freed chunk buffers go back to the OS.

    Its adaptive threshold otherwise moves them onto the heap after the first free, where a
    backlog of waiting chunks (a disk that stalled) leaves RSS at its high-water mark.
    """
    try:
        ctypes.CDLL(None).mallopt(-3, 256 << 10)         # -3: M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        pass                                             # not glibc: nothing to tune


def _records(*recs):
    b = RecordBuilder()
    for r in recs:
        r.write(b)
    return b.end()


class BagWriter:
    """
    Write a rosbag2 MCAP bag; never overwrites; survives write errors (reported).

    ``write`` only appends to the open chunk in memory.  A writer thread compresses each
    closed chunk, appends it with its message indexes and fsyncs, so the file on disk is
    always whole chunks (plus at most one torn at its end): a valid MCAP prefix that
    :func:`repair` completes.  ``close`` completes it the same way.
    """

    FLUSH_PERIOD = 1.0          # s of wall time between chunk closes: the loss bound
    CHUNK_BYTES = 8 << 20       # a chunk also closes at this size (very high rates)
    BEHIND = 64 << 20           # bytes waiting for a stalled disk before recording stops

    def __init__(self, path):
        path = os.path.abspath(path)
        if os.path.lexists(path):
            raise BagError(f'recording {path} already exists; refusing to overwrite it')
        made = []                                    # directories to remove on failure
        d = path
        while not os.path.lexists(d):
            made.append(d)
            d = os.path.dirname(d)
        self.file_name = os.path.basename(path) + '_0.mcap'
        f = None
        try:
            os.makedirs(path)
            f = open(os.path.join(path, self.file_name), 'xb')
            f.write(_MAGIC + _records(Header(profile='ros2', library='dogclutch_ros')))
            f.flush()
        except OSError as e:
            if f is not None:
                f.close()
                os.unlink(f.name)
            for d in made:                           # a retry with the same path must work
                try:
                    os.rmdir(d)
                except OSError:
                    break
            raise BagError(f'cannot create recording {path}: {e.strerror}') from None
        self.path, self._f = path, f
        _big_buffers_to_the_os()
        self._schemas, self._channels = {}, {}
        self._new_chunk()
        self._last_flush = time.monotonic()
        self.error = None
        self.closed = False
        self._queue = queue.Queue()
        self._waiting = 0                            # bytes queued, not yet written
        self._failed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._drain, name='bag writer', daemon=True)
        self._thread.start()

    def add_topic(self, topic, type_name, qos):
        """Register a topic; return its channel id."""
        recs = []
        if type_name not in self._schemas:
            self._schemas[type_name] = len(self._schemas) + 1
            recs.append(Schema(id=self._schemas[type_name], name=type_name, encoding='ros2msg',
                               data=definition(type_name).encode()))
        cid = len(self._channels) + 1
        self._channels[cid] = topic
        recs.append(Channel(id=cid, topic=topic, message_encoding='cdr',
                            schema_id=self._schemas[type_name], metadata={
                                'offered_qos_profiles': yaml.safe_dump([qos], sort_keys=False)}))
        self._queue.put(_records(*recs))
        self._index[cid] = array('Q')
        return cid

    def write(self, cid, data, t_ns):
        """Append one serialized message at log time ``t_ns`` [ns]; False after an error."""
        if self.error is not None or self.closed:
            return False
        buf = self._buf
        idx = self._index[cid]
        idx.append(t_ns)
        idx.append(len(buf))
        buf += _MESSAGE.pack(0x05, 22 + len(data), cid, 0, t_ns, t_ns)
        buf += data
        if t_ns < self._t0:
            self._t0 = t_ns
        if t_ns > self._t1:
            self._t1 = t_ns
        now = time.monotonic()
        if now - self._last_flush >= self.FLUSH_PERIOD or len(buf) > self.CHUNK_BYTES:
            self._hand_over(now)
        return self.error is None

    def sync(self):
        """Wait until everything handed to the writer thread is on disk."""
        self._hand_over(time.monotonic())
        self._queue.join()

    def close(self):
        """
        Finish the file (summary, rosbag2 metadata record) and write metadata.yaml.

        After a write error the file ends with the last chunk written whole.  Raises
        BagError only if finishing fails (the file stays a prefix :func:`repair` completes).
        """
        if self.closed:
            return
        self._hand_over(time.monotonic())
        self.closed = True
        self._queue.put(None)
        self._thread.join()
        try:
            self._f.close()
        except OSError:
            pass                      # reported by the writer thread; the file is cut there
        _complete(self.path, verify=False)

    def _new_chunk(self):
        self._buf = bytearray()
        self._index = {cid: array('Q') for cid in self._channels}
        self._t0, self._t1 = 2 ** 64, -1

    def _hand_over(self, now):
        self._last_flush = now
        if not self._buf or self.error is not None:
            return
        chunk = (self._buf, self._index, self._t0, self._t1)
        with self._lock:
            if self._waiting + len(self._buf) > self.BEHIND:
                self.error = (f'write to {self.path} stopped: the disk is '
                              f'{self._waiting / 1e6:.0f} MB behind')
                return
            self._waiting += len(self._buf)
        self._new_chunk()
        self._queue.put(chunk)

    def _drain(self):
        """Writer thread: compress and append what ``_hand_over`` queued; fsync per batch."""
        while True:
            batch = [self._queue.get()]
            while True:                    # behind a slow fsync: write all, then fsync once
                try:
                    batch.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            try:
                if not self._failed:       # after a failed write the file ends there
                    for item in batch:
                        if item is not None:
                            self._f.write(item if isinstance(item, bytes) else
                                          _chunk_bytes(*item))
                    self._f.flush()
                    os.fsync(self._f.fileno())
            except (OSError, ValueError) as e:
                self._failed = True
                self.error = f'write to {self.path} failed: {getattr(e, "strerror", None) or e}'
            finally:
                with self._lock:
                    self._waiting -= sum(len(i[0]) for i in batch if isinstance(i, tuple))
                for _ in batch:
                    self._queue.task_done()
            if None in batch:
                return


def _chunk_bytes(buf, index, t0, t1):
    """Return the Chunk record of the message records ``buf`` and its MessageIndex records."""
    data = bytes(buf)
    chunk = _records(Chunk(compression='zstd', data=zstandard.compress(data),
                           message_start_time=t0, message_end_time=t1,
                           uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data)))
    return chunk + _message_indexes(index)


def _message_indexes(index):
    out = []
    for cid, a in index.items():
        if a:
            out.append(struct.pack('<BQHI', 0x07, 6 + 8 * len(a), cid, 8 * len(a)))
            out.append(a.tobytes() if sys.byteorder == 'little' else
                       struct.pack(f'<{len(a)}Q', *a))
    return b''.join(out)


class _Scan:
    """What the data section of a bag's MCAP file holds, as :func:`_scan` found it."""

    def __init__(self):
        self.schemas, self.channels = {}, {}
        self.chunks, self.counts = [], []        # ChunkIndex and {channel: n} per chunk
        self.end = 8                             # offset after the last whole record kept
        self.finished = False                    # DataEnd found: closed cleanly
        self.lost = ''                           # what was dropped, for the report
        self.defs = []                           # (offset, bytes) of Schema/Channel records
        self.last_index = b''                    # rebuilt MessageIndex records of the last chunk
        self.set_aside = []                      # offsets of corrupt chunks with intact framing
        self.meta_at = None                      # offset of the data section's last Metadata
        self.data_end = None                     # offset of the DataEnd record


def _scan(f, verify):
    """
    Walk the top-level records; keep everything up to the last whole, intact chunk.

    With ``verify`` every chunk is decompressed and its CRC checked; otherwise only the
    last one.  A bad chunk followed by intact records is set aside (:data:`SET_ASIDE`), a
    bad one at the end dropped with what a crash tore after it.  Damage that would drop
    intact chunks after it (a record's length itself damaged) is refused: BagError, the
    file untouched.  The last chunk's message indexes are always rebuilt from its messages,
    as a crash can cut them short.
    """
    size = os.fstat(f.fileno()).st_size
    f.seek(0)
    if f.read(8) != _MAGIC:
        raise BagError(f'{f.name} is not an MCAP file')
    s = _Scan()
    pos = 8
    while pos + 9 <= size:
        f.seek(pos)
        op, n = _RECORD.unpack(f.read(9))
        end = pos + 9 + n
        if end > size:
            _refuse_cut(f, pos, size, 'a record runs past the end of the file')
            s.lost = f'a torn record ({size - pos} bytes) at the end'
            break
        if op == Opcode.DATA_END:
            s.data_end = pos
            # finished only with its footer: a close cut short (disk full) is redone
            f.seek(size - 8 - 29)
            s.finished = f.read(9) == _RECORD.pack(Opcode.FOOTER, 20) and \
                f.seek(size - 8) >= 0 and f.read(8) == _MAGIC
            break
        if op != Opcode.METADATA:
            s.meta_at = None                     # only a Metadata just before DataEnd
        if op == Opcode.CHUNK and verify and not _chunk_messages(f, pos):
            # set aside only with an intact chunk after it: a last one is the torn end
            if _intact_after(f, pos + 1, size) is None:
                s.lost = f'a corrupt chunk at byte {pos} and the {size - pos} bytes after it'
                break
            if not _framed(f, end, size):
                _refuse_cut(f, pos + 1, size, f'the chunk at byte {pos} is corrupt')
            s.set_aside.append(pos)
            s.chunks.append(None)                # its message indexes are nobody's
            s.counts.append({})
        elif op == SET_ASIDE:                    # set aside by an earlier repair
            s.chunks.append(None)
            s.counts.append({})
        elif op == Opcode.CHUNK:
            f.seek(pos + 9)
            head = f.read(min(n, 104))
            t0, t1, usize, _ = _CHUNK_HEAD.unpack_from(head)
            (clen,) = struct.unpack_from('<I', head, 28)
            (dlen,) = struct.unpack_from('<Q', head, 32 + clen)
            s.chunks.append(ChunkIndex(
                message_start_time=t0, message_end_time=t1, chunk_start_offset=pos,
                chunk_length=9 + n, message_index_offsets={}, message_index_length=0,
                compression=head[32:32 + clen].decode(), compressed_size=dlen,
                uncompressed_size=usize))
            s.counts.append({})
        elif op == Opcode.MESSAGE_INDEX and s.chunks and s.chunks[-1] is not None:
            cid, rlen = struct.unpack('<HI', f.read(6))
            s.chunks[-1].message_index_offsets[cid] = pos
            s.chunks[-1].message_index_length += 9 + n
            s.counts[-1][cid] = rlen // 16
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            body = f.read(n)
            kind = 'schema' if op == Opcode.SCHEMA else 'channel'
            try:
                rec = (Schema if op == Opcode.SCHEMA else Channel).read(
                    ReadDataStream(io.BytesIO(body)))
            except (McapError, ValueError, struct.error, UnicodeDecodeError) as e:
                raise BagError(f'{f.name}: the {kind} record at byte {pos} is damaged ({e}): '
                               'bag-repair cannot write a summary without it; the bag is '
                               'left as it was (dogclutch replay reads around the damage)'
                               ) from None
            (s.schemas if op == Opcode.SCHEMA else s.channels)[rec.id] = rec
            s.defs.append((pos, _RECORD.pack(op, n) + body))
        elif op == Opcode.METADATA:
            s.meta_at = pos
        pos = s.end = end
    s.counts = [c for c, ch in zip(s.counts, s.chunks) if ch is not None]
    s.chunks = [ch for ch in s.chunks if ch is not None]
    if not s.finished:
        _last_chunk(f, s)
    return s


def _framed(f, end, size):
    """Tell whether a record ends at ``end``: the file's end, or a known record whole there."""
    if end == size:
        return False                             # a last chunk: what a crash tears
    if end + _RECORD.size > size:
        return False
    f.seek(end)
    op, n = _RECORD.unpack(f.read(_RECORD.size))
    return op in (Opcode.CHUNK, Opcode.MESSAGE_INDEX, Opcode.SCHEMA, Opcode.CHANNEL,
                  Opcode.METADATA, Opcode.DATA_END, SET_ASIDE) and end + 9 + n <= size


def _intact_after(f, pos, size):
    """Return the offset of the first intact chunk in [pos, size), or None."""
    import mmap
    from .bag_read import next_intact_chunk
    with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
        return next_intact_chunk(m, pos, size)


def _refuse_cut(f, pos, size, what):
    """Raise BagError if an intact chunk lies in [pos, size): cutting there would lose it."""
    at = _intact_after(f, pos, size)
    if at is not None:
        raise BagError(f'{f.name}: {what}, but an intact chunk follows at byte {at}: this is '
                       'not the torn end a crash leaves, and cutting the file there would '
                       'lose it; the bag is left as it was (dogclutch replay reads around '
                       'the damage)')


def _chunk_messages(f, pos):
    """
    Return ``[(offset, Message)]`` of the chunk at ``pos``, or None if it is damaged.

    The reader's check (bag_read: decompressed, CRC, records parsed), so a chunk the repair
    keeps is one replay reads.
    """
    from .bag_read import _Damaged, _unpack_chunk
    f.seek(pos)
    head = f.read(_RECORD.size)
    if len(head) < _RECORD.size:
        return None
    n = _RECORD.unpack(head)[1]
    body = f.read(n)
    try:
        return [(off, r) for off, r in _unpack_chunk(body, 0, len(body))[1]
                if isinstance(r, Message)] if len(body) == n else None
    except _Damaged:
        return None


def _last_chunk(f, s):
    """Drop a damaged last chunk; rebuild the message indexes of the one that stays last."""
    while s.chunks:
        c = s.chunks[-1]
        data = _chunk_messages(f, c.chunk_start_offset)
        if data is not None:
            break
        s.lost = s.lost or f'a damaged last chunk at byte {c.chunk_start_offset}'
        s.chunks.pop()
        s.counts.pop()
        s.end = c.chunk_start_offset
    if not s.chunks:
        return
    index = {}
    for off, r in data:
        index.setdefault(r.channel_id, array('Q')).extend((r.log_time, off))
    c.message_index_offsets, off = {}, c.chunk_start_offset + c.chunk_length
    for cid, a in index.items():
        c.message_index_offsets[cid] = off
        off += 9 + 6 + 8 * len(a)
    c.message_index_length = off - c.chunk_start_offset - c.chunk_length
    s.counts[-1] = {cid: len(a) // 2 for cid, a in index.items()}
    s.end = c.chunk_start_offset + c.chunk_length
    s.last_index = _message_indexes(index)


def _complete(path, verify):
    """
    Give the bag at ``path`` its summary, footer and metadata.yaml; return what was kept.

    An unfinished file is cut after its last whole, intact chunk (the rest is what a crash
    tore) and the rebuilt message indexes of that chunk are appended before the summary; a
    finished one with chunks set aside gets its summary again; corrupt chunks inside are
    set aside (:func:`_scan`).
    """
    f_path = mcap_file(path)             # a file named is that file, not its folder's first
    bag = os.path.dirname(f_path) or os.curdir
    try:
        with open(f_path, 'r+b') as f:
            s = _scan(f, verify)
            info = _metadata(s, os.path.basename(f_path))
            if s.finished and s.set_aside:
                # the summary indexes the chunks set aside: cut first (an interrupted repair
                # leaves an unfinished file the next one completes), then mark, then write
                f.seek(s.meta_at if s.meta_at is not None else s.data_end)
                f.truncate()
                f.flush()
                os.fsync(f.fileno())
                _set_aside(f, s)
                f.seek(0, os.SEEK_END)
                _write_summary(f, s, info)
                f.flush()
                os.fsync(f.fileno())
            elif not s.finished:
                _set_aside(f, s)
                # topics registered after the last chunk are written again after its indexes
                tail = b''.join(raw for at, raw in s.defs if at >= s.end)
                f.seek(s.end)
                f.truncate()
                f.write(s.last_index + tail)
                _write_summary(f, s, info)
                f.flush()
                os.fsync(f.fileno())
        tmp = os.path.join(bag, 'metadata.yaml.tmp')
        try:
            with open(tmp, 'w', encoding='utf-8') as f:
                yaml.safe_dump({'rosbag2_bagfile_information': info}, f, sort_keys=False)
            os.replace(tmp, os.path.join(bag, 'metadata.yaml'))
        except BaseException:              # a second signal too: no stray .tmp left
            if os.path.exists(tmp):
                os.remove(tmp)
            raise
    except OSError as e:
        raise BagError(f'cannot complete {f_path}: {e.strerror}') from None
    n = info['message_count']
    span = info['duration']['nanoseconds'] * 1e-9
    aside = len(s.set_aside)
    return (f'{bag}: ' + ('was complete; ' if s.finished and not aside else '') +
            f'{len(s.chunks)} chunks, {n} messages, {span:.3f} s kept' +
            (f'; set aside {aside} corrupt chunk{"s" * (aside > 1)} (at byte '
             f'{", ".join(map(str, s.set_aside))}), with the chunks after kept'
             if aside else '') +
            (f'; dropped {s.lost}' if s.lost else ''))


def _set_aside(f, s):
    """Turn the corrupt chunks :func:`_scan` set aside into :data:`SET_ASIDE` records."""
    for at in s.set_aside:
        f.seek(at)
        f.write(bytes([SET_ASIDE]))


def repair(path):
    """
    Make a bag cut short by a crash (SIGKILL, power loss) readable by any MCAP reader.

    Checks every chunk; keeps everything up to the last whole, intact chunk, setting aside
    a corrupt one inside (:func:`_scan`); writes the summary, footer and metadata.yaml.
    Returns one line saying what was kept and lost.
    """
    return _complete(path, verify=True)


def _write_summary(f, s, info):
    meta = _records(Metadata(name='rosbag2', metadata={
        'serialized_metadata': yaml.safe_dump(info, sort_keys=False)}))
    meta_at = f.tell()
    f.write(meta + _records(DataEnd(data_section_crc=0)))
    start = f.tell()
    stats = Statistics(
        message_count=info['message_count'], schema_count=len(s.schemas),
        channel_count=len(s.channels), attachment_count=0, metadata_count=1,
        chunk_count=len(s.chunks), message_start_time=_first(s), message_end_time=_last(s),
        channel_message_counts=_channel_counts(s))
    summary, offsets = b'', []
    for op, recs in ((Opcode.SCHEMA, s.schemas.values()), (Opcode.CHANNEL, s.channels.values()),
                     (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, s.chunks),
                     (Opcode.METADATA_INDEX, [MetadataIndex(offset=meta_at, length=len(meta),
                                                            name='rosbag2')])):
        group = _records(*recs)
        offsets.append(SummaryOffset(group_opcode=op, group_start=start + len(summary),
                                     group_length=len(group)))
        summary += group
    at = start + len(summary)
    summary += _records(*offsets)
    crc = zlib.crc32(struct.pack('<BQQQ', Opcode.FOOTER, 20, start, at), zlib.crc32(summary))
    f.write(summary + _records(Footer(summary_start=start, summary_offset_start=at,
                                      summary_crc=crc)) + _MAGIC)


def _first(s):
    return min((c.message_start_time for c in s.chunks), default=0)


def _last(s):
    return max((c.message_end_time for c in s.chunks), default=0)


def _channel_counts(s):
    out = dict.fromkeys(s.channels, 0)
    for counts in s.counts:
        for cid, n in counts.items():
            out[cid] = out.get(cid, 0) + n
    return out


def _metadata(s, file_name):
    """rosbag2 (format 9) metadata of the scanned file."""
    t0 = _first(s)
    dur = _last(s) - t0
    counts = _channel_counts(s)
    count = sum(counts.values())
    topics = []
    for cid, ch in s.channels.items():
        qos = yaml.safe_load(ch.metadata.get('offered_qos_profiles', '[]')) or [{}]
        topics.append({'topic_metadata': {
            'name': ch.topic, 'type': s.schemas[ch.schema_id].name,
            'serialization_format': ch.message_encoding, 'offered_qos_profiles': qos,
            'type_description_hash': ''}, 'message_count': counts[cid]})
    return {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': dur},
        'starting_time': {'nanoseconds_since_epoch': t0},
        'message_count': count,
        'topics_with_message_count': topics,
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': t0},
                   'duration': {'nanoseconds': dur}, 'message_count': count}],
        'custom_data': {},
        'ros_distro': 'jazzy',
    }


def mcap_file(path):
    """Return the .mcap file of a bag directory, or the path itself if it is a file."""
    if os.path.isdir(path):
        try:
            files = sorted(f for f in os.listdir(path) if f.endswith('.mcap'))
        except OSError as e:
            raise BagError(f'cannot read {path}: {e.strerror}') from None
        if not files:
            raise BagError(f'{path} holds no .mcap file')
        return os.path.join(path, files[0])
    if not os.path.exists(path):
        raise BagError(f'{path}: no such bag')
    if not os.path.isfile(path):
        raise BagError(f'{path} is not a bag directory or an .mcap file')
    return path
