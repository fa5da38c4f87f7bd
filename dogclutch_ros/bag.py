"""
rosbag2-compatible MCAP bags: writer for the node, crash-tolerant reader for the tools.

No rclpy here: messages arrive serialized (CDR, as rclpy's ``serialize_message`` gives
them).  A bag is a directory like ``ros2 bag record -o PATH`` makes: ``PATH/PATH_0.mcap``
and, once closed cleanly, ``PATH/metadata.yaml``.  Chunks are closed and the file flushed
at least once a second, so after SIGKILL or power loss at most the last second is missing.
"""
import os
import re
import struct
import sys
import time

from mcap.exceptions import McapError
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
import yaml

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEP = '=' * 80
_FOREVER = {'sec': 9223372036, 'nsec': 854775807}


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


def qos_profile(reliable=True, transient_local=False, depth=10):
    """Return a rosbag2 (format 9) offered QoS profile as a dict."""
    return {'history': 'keep_last', 'depth': depth,
            'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if transient_local else 'volatile',
            'deadline': dict(_FOREVER), 'lifespan': dict(_FOREVER),
            'liveliness': 'automatic', 'liveliness_lease_duration': dict(_FOREVER),
            'avoid_ros_namespace_conventions': False}


class BagWriter:
    """Write a rosbag2 MCAP bag; never overwrites; survives write errors (reported)."""

    FLUSH_PERIOD = 1.0   # s of wall time between chunk closes

    def __init__(self, path):
        path = os.path.abspath(path)
        if os.path.exists(path):
            raise BagError(f'recording {path} already exists; refusing to overwrite it')
        try:
            os.makedirs(path)
            self.file_name = os.path.basename(path) + '_0.mcap'
            self._f = open(os.path.join(path, self.file_name), 'xb')
        except OSError as e:
            raise BagError(f'cannot create recording {path}: {e.strerror}') from None
        self.path = path
        self._w = Writer(self._f, compression=CompressionType.ZSTD)
        self._w.start(profile='ros2', library='dogclutch_ros')
        self._topics = {}            # channel id -> [topic, type, qos, count]
        self._t0 = self._t1 = None
        self._last_flush = time.monotonic()
        self.error = None
        self.closed = False

    def add_topic(self, topic, type_name, qos):
        """Register a topic; return its channel id."""
        sid = self._w.register_schema(type_name, 'ros2msg', definition(type_name).encode())
        cid = self._w.register_channel(topic, 'cdr', sid, {
            'offered_qos_profiles': yaml.safe_dump([qos], sort_keys=False)})
        self._topics[cid] = [topic, type_name, qos, 0]
        return cid

    def write(self, cid, data, t_ns):
        """Append one serialized message at log time ``t_ns`` [ns]; False after an error."""
        if self.error is not None or self.closed:
            return False
        try:
            self._w.add_message(cid, log_time=t_ns, data=data, publish_time=t_ns)
            now = time.monotonic()
            if now - self._last_flush >= self.FLUSH_PERIOD:
                self._flush(now)
        except (OSError, ValueError) as e:
            self.error = f'write to {self.path} failed: {getattr(e, "strerror", None) or e}'
            return False
        self._topics[cid][3] += 1
        self._t0 = t_ns if self._t0 is None else min(self._t0, t_ns)
        self._t1 = t_ns if self._t1 is None else max(self._t1, t_ns)
        return True

    def _flush(self, now):
        self._w.flush()
        os.fsync(self._f.fileno())
        self._last_flush = now

    def close(self):
        """Finish the file (summary, rosbag2 metadata record) and write metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        try:
            info = self._metadata()
            self._w.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
                info, sort_keys=False)})
            self._w.finish()
            self._f.close()
            tmp = os.path.join(self.path, 'metadata.yaml.tmp')
            with open(tmp, 'w', encoding='utf-8') as f:
                yaml.safe_dump({'rosbag2_bagfile_information': info}, f, sort_keys=False)
            os.replace(tmp, os.path.join(self.path, 'metadata.yaml'))
        except (OSError, ValueError) as e:
            self.error = self.error or f'closing {self.path} failed: {e}'
            raise BagError(self.error) from None

    def _metadata(self):
        t0 = self._t0 or 0
        dur = (self._t1 or 0) - t0
        count = sum(v[3] for v in self._topics.values())
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': dur},
            'starting_time': {'nanoseconds_since_epoch': t0},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t, 'type': ty, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': [q], 'type_description_hash': ''},
                 'message_count': n} for t, ty, q, n in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.file_name],
            'files': [{'path': self.file_name, 'starting_time': {'nanoseconds_since_epoch': t0},
                       'duration': {'nanoseconds': dur}, 'message_count': count}],
            'custom_data': {},
            'ros_distro': 'jazzy',
        }


def mcap_file(path):
    """Return the .mcap file of a bag directory, or the path itself if it is a file."""
    if os.path.isdir(path):
        files = sorted(f for f in os.listdir(path) if f.endswith('.mcap'))
        if not files:
            raise BagError(f'{path} holds no .mcap file')
        return os.path.join(path, files[0])
    if not os.path.isfile(path):
        raise BagError(f'{path}: no such bag')
    return path


def read_messages(path, raw=False):
    """
    Yield ``(topic, type_name, log_time_ns, message)`` in file order, decoding CDR.

    With ``raw`` the message is the CDR bytes as recorded.

    Reads records front to back, so a file cut short by a crash (no summary, a torn last
    chunk) yields everything before the cut and then ends quietly.
    """
    from mcap_ros2.decoder import DecoderFactory
    f = mcap_file(path)
    factory = DecoderFactory()
    schemas, channels, decoders = {}, {}, {}
    with open(f, 'rb') as stream:
        head = stream.read(8)
        if head != b'\x89MCAP0\r\n':
            raise BagError(f'{f} is not an MCAP file')
        stream.seek(0)
        reader = StreamReader(stream, skip_magic=False, emit_chunks=False)
        it = reader.records
        started = False
        while True:
            try:
                rec = next(it)
            except StopIteration:
                return
            except (McapError, EOFError, ValueError, KeyError, struct.error) as e:
                if started:
                    return            # cut short: everything complete so far was yielded
                raise BagError(f'{f} is not a readable MCAP file: {e}') from None
            started = True
            kind = type(rec).__name__
            if kind == 'Schema':
                schemas[rec.id] = rec
            elif kind == 'Channel':
                channels[rec.id] = rec
            elif kind == 'Message':
                ch = channels.get(rec.channel_id)
                if ch is None:
                    continue
                sc = schemas[ch.schema_id]
                if raw:
                    yield ch.topic, sc.name, rec.log_time, bytes(rec.data)
                    continue
                dec = decoders.get(sc.id)
                if dec is None:
                    dec = decoders[sc.id] = factory.decoder_for(ch.message_encoding, sc)
                yield ch.topic, sc.name, rec.log_time, dec(rec.data)
