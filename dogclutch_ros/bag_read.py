"""
Reading rosbag2 MCAP bags chunk by chunk, checked, saying what could not be read.

The writer and ``bag-repair`` are in :mod:`dogclutch_ros.bag`; this module only reads.
"""
from dataclasses import dataclass
import io
import mmap
import struct
from typing import Optional
import zlib

import lz4.frame
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode as Op
from mcap.records import (Attachment, AttachmentIndex, Channel, ChunkIndex, DataEnd, Header,
                          Message, MessageIndex, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)
import zstandard

from .bag import _MAGIC, BagError, mcap_file, SET_ASIDE


@dataclass(frozen=True)
class Loss:
    """Messages a damaged bag does not give: log times [ns] (None: unknown) and why."""

    t_start_ns: Optional[int]
    t_end_ns: Optional[int]
    reason: str


class _Damaged(Exception):
    """One record cannot be used; ``span`` is the log-time range it held, if known."""

    def __init__(self, reason, span=None):
        super().__init__(reason)
        self.span = span


class _Exact(ReadDataStream):
    """mcap's record parsers on a byte string, failing on a short read instead of going on."""

    def read(self, length):
        data = super().read(length)
        if len(data) != length:
            raise EndOfFile()
        return data


_HEAD = struct.Struct('<BQ')                 # opcode, record length
_FOOTER = struct.Struct('<BQQQI')            # ... summary_start, summary_offset_start, crc
_CHUNK = struct.Struct('<QQQII')             # start, end, uncompressed size and crc, len
_MESSAGE = struct.Struct('<HIQQ')            # channel, sequence, log and publish time
_RECORDS = {Op.SCHEMA: Schema, Op.CHANNEL: Channel, Op.MESSAGE_INDEX: MessageIndex,
            Op.HEADER: Header, Op.ATTACHMENT: Attachment, Op.METADATA: Metadata,
            Op.STATISTICS: Statistics, Op.CHUNK_INDEX: ChunkIndex, Op.DATA_END: DataEnd,
            Op.ATTACHMENT_INDEX: AttachmentIndex, Op.METADATA_INDEX: MetadataIndex,
            Op.SUMMARY_OFFSET: SummaryOffset}
_BAD = (McapError, ValueError, struct.error, KeyError, IndexError, MemoryError)


def _parse(op, body):
    """Return the record of opcode ``op`` in ``body`` (bytes); raise _Damaged if it is not one."""
    try:
        if op == Op.MESSAGE:                 # the many: parsed here, not by a stream
            cid, seq, t_log, t_pub = _MESSAGE.unpack_from(body)
            return Message(cid, t_log, body[_MESSAGE.size:], t_pub, seq)
        return _RECORDS[op].read(_Exact(io.BytesIO(body)))
    except _BAD as e:
        raise _Damaged(f'{Op(op).name.lower()} record does not parse ({e or "too short"})') \
            from None


def _crc(m, start, end):
    with memoryview(m) as v:
        return zlib.crc32(v[start:end])


def _unpack_chunk(m, body, length):
    """Return ``(span, records)`` of the chunk whose body starts at ``body``; checks its CRC."""
    if length < _CHUNK.size + 8:
        raise _Damaged('chunk header is cut')
    t0, t1, size, crc, n = _CHUNK.unpack_from(m, body)
    if _CHUNK.size + n + 8 > length:
        raise _Damaged('chunk header is damaged (compression name runs past the chunk)')
    comp = m[body + _CHUNK.size:body + _CHUNK.size + n]
    at = body + _CHUNK.size + n + 8
    (n_data,) = struct.unpack_from('<Q', m, at - 8)
    if _CHUNK.size + n + 8 + n_data != length:
        raise _Damaged('chunk header is damaged (its lengths disagree)')
    span = (t0, t1)
    data = m[at:at + n_data]
    try:
        if comp == b'zstd':
            d = zstandard.ZstdDecompressor().decompressobj()
            raw = d.decompress(data)
            if not d.eof:
                raise _Damaged('zstd data ends early', span)
        elif comp == b'lz4':
            raw = lz4.frame.decompress(data)
        elif comp == b'':
            raw = data
        else:
            raise _Damaged(f'unknown compression {comp[:20]!r}', span)
    except (zstandard.ZstdError, RuntimeError, MemoryError) as e:
        raise _Damaged(f'{comp.decode(errors="replace")} data do not decompress ({e})',
                       span) from None
    if len(raw) != size:
        raise _Damaged(f'uncompressed size {len(raw)} B, header says {size} B', span)
    if crc and zlib.crc32(raw) != crc:
        raise _Damaged(f'CRC mismatch (computed {zlib.crc32(raw):08x}, stored {crc:08x})', span)
    recs, pos = [], 0
    while pos < len(raw):
        if len(raw) - pos < _HEAD.size:
            raise _Damaged('records inside the chunk are cut', span)
        op, n = _HEAD.unpack_from(raw, pos)
        if pos + _HEAD.size + n > len(raw):
            raise _Damaged('a record inside the chunk runs past its end', span)
        if op in (Op.SCHEMA, Op.CHANNEL, Op.MESSAGE):
            try:
                recs.append((pos, _parse(op, raw[pos + _HEAD.size:pos + _HEAD.size + n])))
            except _Damaged as e:
                raise _Damaged(f'inside the chunk: {e}', span) from None
        pos += _HEAD.size + n
    return span, recs


def next_intact_chunk(m, pos, limit):
    """Return the offset of the first intact chunk record in ``m[pos:limit]``, or None."""
    while True:
        pos = m.find(bytes([Op.CHUNK]), pos, limit)
        if pos < 0:
            return None
        if limit - pos >= _HEAD.size + _CHUNK.size + 8:
            n = _HEAD.unpack_from(m, pos)[1]
            if pos + _HEAD.size + n <= limit:
                try:
                    _unpack_chunk(m, pos + _HEAD.size, n)
                    return pos
                except _Damaged:
                    pass
        pos += 1


class BagReader:
    """
    Read a rosbag2 MCAP bag chunk by chunk, checking it, and say what it could not read.

    Every chunk is decompressed and CRC-checked on its own; a damaged one is skipped, its
    log-time range (from its header) recorded in ``lost``, and reading goes on with the next
    record, or with the next intact chunk when the damage hides where the next record starts.
    A file without a footer (a crash, an incomplete copy) is read up to its last complete
    chunk and reported as cut short.  Also checked: the data-section CRC where the writer
    stored one, the summary CRC, the message indexes, chunk index and statistics against what
    the chunks hold, and the chunk header times against their messages.

    After :meth:`messages` has run, ``integrity`` is ``'ok'``, ``'truncated'`` or
    ``'corrupt'``; ``damage`` lists what is wrong, one line each, and ``lost`` the
    :class:`Loss` of messages not read.  Bad input (no such file, not MCAP) is a BagError.
    """

    def __init__(self, path):
        self.path = path
        self.file = mcap_file(path)
        self.corrupt, self.lost = [], []
        self.truncated = None                            # where the file was cut short
        self.count = 0                                   # messages read
        try:
            with open(self.file, 'rb') as f:
                head = f.read(len(_MAGIC))
        except OSError as e:
            raise BagError(f'cannot read {self.file}: {e.strerror}') from None
        if not head:
            raise BagError(f'{self.file} is empty')
        if head != _MAGIC:
            raise BagError(f'{self.file} is not an MCAP file')

    @property
    def damage(self):
        """Everything found wrong, one line each."""
        return self.corrupt + ([self.truncated] if self.truncated else [])

    @property
    def integrity(self):
        """``'ok'``, ``'truncated'`` (cut short, nothing else wrong) or ``'corrupt'``."""
        return 'corrupt' if self.corrupt else 'truncated' if self.truncated else 'ok'

    def describe(self, most=3):
        """Return one line: what is wrong with the bag (after :meth:`messages`)."""
        more = len(self.damage) - most
        return f'{self.file} is {self.integrity}: ' + '; '.join(self.damage[:most]) + (
            f'; and {more} more' if more > 0 else '')

    def messages(self, raw=False):
        """
        Yield ``(topic, type_name, log_time_ns, message)`` in file order, decoding CDR.

        With ``raw`` the message is the CDR bytes as recorded.
        """
        try:
            f = open(self.file, 'rb')
            m = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError) as e:
            raise BagError(f'cannot read {self.file}: {getattr(e, "strerror", None) or e}') \
                from None
        with f, m:
            yield from _Scan(self, m, raw).run()


class _Scan:
    """One pass over an MCAP file for a BagReader: the state of that pass."""

    def __init__(self, reader, m, raw):
        from mcap_ros2.decoder import DecoderFactory
        self.r, self.m, self.raw = reader, m, raw
        self.size = len(m)
        self.factory = DecoderFactory()
        self.schemas, self.channels, self.decoders = {}, {}, {}
        self.spare = {}                       # schemas and channels from the summary section
        self.unknown = {}                     # channel id -> [first, last] log time [ns]
        self.undecodable = {}                 # topic -> [first, last, why]
        self.t_last = None                    # log time of the last message read [ns]
        self.gap = None                       # why a region was skipped, until data resume
        self.index = None                     # {channel: [(log_time, offset)]} of last chunk
        self.chunks, self.counts = set(), {}
        self.stats = self.chunk_index = None  # what the summary section says
        self.complete = False                 # the file ends in footer and magic
        self.end = None                       # end of the data section, from the footer
        self.limit = self.size                # where scanning the data section stops

    def damaged(self, what, span=None, lost=True):
        """Note damage; ``span``: the log-time range lost, else lost up to the next data."""
        self.r.corrupt.append(what)
        if span is not None:
            self.r.lost.append(Loss(span[0], span[1], what))
        elif lost and self.gap is None:
            self.gap = what

    def run(self):
        """Yield the messages; leave the findings in the reader."""
        self.tail()
        pos = len(_MAGIC)
        while True:
            if self.limit - pos < _HEAD.size:
                self.cut(pos, 'between records' if pos == self.limit else
                         f'inside the record header at byte {pos}')
                break
            op, n = _HEAD.unpack_from(self.m, pos)
            body, nxt = pos + _HEAD.size, pos + _HEAD.size + n
            if pos == len(_MAGIC) and op != Op.HEADER:
                self.damaged(f'byte {pos}: the header record is missing', lost=False)
            if nxt > self.limit:
                if not self.complete:
                    self.cut(pos, f'inside the {_name(op)} record at byte {pos} '
                                  f'({self.size - pos} of {nxt - pos} B present)', op == Op.CHUNK)
                    break
                self.damaged(f'byte {pos}: a {_name(op)} record runs past the data section')
                pos = self.resync(pos + 1)
                continue
            if op == Op.DATA_END:
                self.data_end(pos, body, nxt)
                break
            try:
                if op == Op.CHUNK:
                    yield from self.chunk(pos, body, n)
                elif op in (Op.SCHEMA, Op.CHANNEL, Op.MESSAGE):
                    if op == Op.MESSAGE and self.chunks:
                        # no writer mixes them: a damaged record that looks like one
                        raise _Damaged('a message outside chunks in a chunked file')
                    self.index = None
                    yield from self.records([(0, _parse(op, self.m[body:nxt]))])
                elif op == Op.MESSAGE_INDEX:
                    self.check_index(pos, _parse(op, self.m[body:nxt]))
                elif op in _RECORDS:
                    _parse(op, self.m[body:nxt])
                elif op == SET_ASIDE:
                    self.index = None
                    raise _Damaged('a corrupt chunk that bag-repair set aside')
                else:
                    raise _Damaged(f'unknown record opcode 0x{op:02x}')
            except _Damaged as e:
                self.damaged(f'byte {pos}: {_name(op)}: {e}', e.span)
                trusted = e.span is not None or op in _RECORDS   # its length, to skip it
                if not trusted:
                    pos = self.resync(pos + 1)
                    continue
            pos = nxt
        self.finish()

    def tail(self):
        """Read footer and summary section: where the data end, spare channels, counts."""
        m, at = self.m, self.size - len(_MAGIC) - _FOOTER.size
        if at < len(_MAGIC) or m[self.size - len(_MAGIC):] != _MAGIC:
            return
        self.complete, self.limit = True, at
        op, n, start, _, crc = _FOOTER.unpack_from(m, at)
        if op != Op.FOOTER or n != _FOOTER.size - _HEAD.size or \
                start and not len(_MAGIC) < start <= at:
            self.damaged(f'byte {at}: the footer is damaged', lost=False)
            return
        if crc and _crc(m, start or at, self.size - len(_MAGIC) - 4) != crc:
            self.damaged(f'bytes {start or at}-{self.size}: the summary section fails its '
                         'CRC', lost=False)
            return
        self.end = self.limit = start or at
        pos = start or at
        while pos < at:
            op, n = _HEAD.unpack_from(m, pos) if at - pos >= _HEAD.size else (0, at)
            try:
                if pos + _HEAD.size + n > at or op not in _RECORDS:
                    raise _Damaged('a record runs past it')
                rec = _parse(op, m[pos + _HEAD.size:pos + _HEAD.size + n])
            except _Damaged as e:
                self.damaged(f'byte {pos}: summary section: {e}', lost=False)
                return
            if op in (Op.SCHEMA, Op.CHANNEL):
                self.spare[op, rec.id] = rec
            elif op == Op.STATISTICS:
                self.stats = rec.channel_message_counts
            elif op == Op.CHUNK_INDEX:
                self.chunk_index = (self.chunk_index or set()) | {
                    (rec.chunk_start_offset, rec.chunk_length)}
            pos += _HEAD.size + n

    def cut(self, pos, where, in_chunk=False):
        """Note that the data section ends at ``pos``, without its data end record."""
        if self.complete:
            self.damaged(f'byte {pos}: the data section ends without a data end record')
            return
        self.r.truncated = f'cut short at byte {self.size} {where}, no footer'
        span = (self.t_last, None)          # whatever was recorded after the last message
        if in_chunk and self.size - pos >= _HEAD.size + 16:
            span = _CHUNK.unpack_from(self.m, pos + _HEAD.size)[:2]
        else:
            self.r.truncated += ': anything recorded after it is missing'
        self.r.lost.append(Loss(span[0], span[1], self.r.truncated))

    def resync(self, pos):
        """Return the offset of the next intact chunk from ``pos`` on (or of the data end)."""
        m, limit, start = self.m, self.limit, pos
        pos = next_intact_chunk(m, pos, limit)
        if pos is not None:
            return pos
        if self.end is not None and self.end - 13 >= start and m[self.end - 13] == Op.DATA_END:
            return self.end - 13             # a data end record is 13 B
        return limit

    def chunk(self, pos, body, n):
        self.index = None
        span, recs = _unpack_chunk(self.m, body, n)
        self.chunks.add((pos, _HEAD.size + n))
        times = [r.log_time for _, r in recs if isinstance(r, Message)]
        if times and (min(times), max(times)) != span:
            self.damaged(f'byte {pos}: chunk header says messages {span[0]}-{span[1]} ns, '
                         f'it holds {min(times)}-{max(times)} ns', lost=False)
        self.index = {}
        for off, r in recs:
            if isinstance(r, Message):
                self.index.setdefault(r.channel_id, []).append((r.log_time, off))
        yield from self.records(recs)

    def check_index(self, pos, rec):
        if self.index is not None and \
                sorted(rec.records) != sorted(self.index.pop(rec.channel_id, [])):
            self.damaged(f'byte {pos}: the message index of channel {rec.channel_id} '
                         'disagrees with its chunk', lost=False)

    def records(self, recs):
        for _, r in recs:
            if isinstance(r, (Schema, Channel)):
                op = Op.SCHEMA if isinstance(r, Schema) else Op.CHANNEL
                if self.spare.get((op, r.id), r) != r:        # the summary has a CRC
                    self.damaged(f'{_name(op)} {r.id} differs from its summary copy', lost=False)
                    r = self.spare[op, r.id]
                known = self.schemas if op == Op.SCHEMA else self.channels
                if known.setdefault(r.id, r) != r:
                    raise _Damaged(f'{type(r).__name__.lower()} {r.id} defined twice, '
                                   'differently')
            else:
                if self.gap is not None:             # data resume after a skipped region
                    self.r.lost.append(Loss(self.t_last, r.log_time, self.gap))
                    self.gap = None
                self.counts[r.channel_id] = self.counts.get(r.channel_id, 0) + 1
                self.t_last = r.log_time
                out = self.decode(r)
                if out is not None:
                    self.r.count += 1
                    yield out

    def decode(self, r):
        ch = self.channels.get(r.channel_id) or self.spare.get((Op.CHANNEL, r.channel_id))
        if ch is not None and ch.schema_id == 0:
            return None                               # no schema: not a ROS message
        sc = ch and (self.schemas.get(ch.schema_id) or self.spare.get((Op.SCHEMA, ch.schema_id)))
        if sc is None:
            self.unknown.setdefault(r.channel_id, [r.log_time, r.log_time])[1] = r.log_time
            return None
        if self.raw:
            return ch.topic, sc.name, r.log_time, bytes(r.data)
        try:
            dec = self.decoders.get(sc.id)
            if dec is None:
                dec = self.decoders[sc.id] = self.factory.decoder_for(ch.message_encoding, sc)
            if dec is None:
                return None                           # not CDR with a ros2msg schema
            return ch.topic, sc.name, r.log_time, dec(r.data)
        except (*_BAD, AttributeError, TypeError) as e:
            self.undecodable.setdefault(ch.topic, [r.log_time, r.log_time, e])[1] = r.log_time
            return None

    def data_end(self, pos, body, nxt):
        if self.end is not None and nxt != self.end:
            self.damaged(f'byte {pos}: the data section ends at byte {nxt}, the footer says '
                         f'{self.end}', lost=False)
        try:
            crc = _parse(Op.DATA_END, self.m[body:nxt]).data_section_crc
        except _Damaged as e:
            self.damaged(f'byte {pos}: {e}', lost=False)
            return
        if crc and _crc(self.m, 0, pos) != crc:
            self.damaged(f'bytes 0-{pos}: the data section fails its CRC', lost=False)
        if not self.complete:
            self.r.truncated = (f'cut short at byte {self.size} after the data section, no '
                                'footer (all messages read)')

    def finish(self):
        if self.gap is not None:
            self.r.lost.append(Loss(self.t_last, None, self.gap))
        for cid, (t0, t1) in sorted(self.unknown.items()):
            self.damaged(f'channel {cid} is not defined (its record was lost): its messages '
                         'cannot be read', (t0, t1))
        for topic, (t0, t1, why) in sorted(self.undecodable.items()):
            self.damaged(f'messages on {topic} do not decode ({why})', (t0, t1))
        if self.r.corrupt:
            return
        if self.stats is not None and {c: n for c, n in self.stats.items() if n} != self.counts:
            self.damaged('the summary counts other messages than the chunks hold', lost=False)
        if self.chunk_index is not None and self.chunk_index != self.chunks:
            self.damaged('the chunk index lists other chunks than the file holds', lost=False)


def _name(op):
    if op == SET_ASIDE:
        return 'set-aside chunk'
    try:
        return Op(op).name.lower().replace('_', ' ')
    except ValueError:
        return f'0x{op:02x}'


def read_messages(path, raw=False):
    """
    Yield ``(topic, type_name, log_time_ns, message)`` of a bag in file order (see BagReader).

    Damaged parts are skipped; use :class:`BagReader` to learn what was lost.
    """
    return BagReader(path).messages(raw)
