"""
Recorder: sends each of sim_node's messages to its publisher and, when recording, to the bag.

Messages are recorded at simulated time (the bag's log time), so a recording replays the
engagement as the plant stepped it, however late DDS delivered it.
"""
import json
import os

from rclpy.duration import Duration
from rclpy.serialization import serialize_message

from .bag import BagError, BagWriter


class Recorder:
    """Publishers of ``topics`` on ``node``; the bag at ``path`` (none if empty) of them all."""

    def __init__(self, node, path, topics, inputs=()):
        self._node = node
        self.bag = BagWriter(path) if path else None
        # keyed by name: a str hashes once, a frozen dataclass on every lookup (8 a tick)
        self._pubs = {t.name: t.publisher(node) for t in topics}
        self._cids = {} if self.bag is None else {
            t.name: self.bag.add_topic(node.resolve_topic_name(t.name), t.type_name,
                                       t.qos.rosbag2())
            for t in (*topics, *inputs)}                 # inputs: recorded, not published
        self._error_logged = False

    def publisher(self, topic):
        return self._pubs[topic.name]

    def publish(self, topic, msg, t):
        """Publish ``msg`` on ``topic`` and record it at simulated time ``t`` [s]."""
        self._pubs[topic.name].publish(msg)
        if self.bag is not None:
            self.record(topic, msg, t)

    def record(self, topic, msg, t):
        """Record ``msg`` (one the node received, say) at simulated time ``t`` [s]."""
        if self.bag is None:
            return
        if not self.bag.write(self._cids[topic.name], serialize_message(msg),
                              int(round(t * 1e9))) \
                and not self._error_logged:
            self._error_logged = True               # once: the node simulates on
            self._node.get_logger().error(f'recording stopped: {self.bag.error}; simulating on')

    def close(self, summary, flush=(), more=None):
        """
        Finish the bag and write ``summary`` beside it as summary.json.

        ``more(path)``, if given, adds entries read from the finished bag at ``path``.

        Then wait (up to 1 s each) until reliable subscribers of the topics ``flush`` have
        the last messages, so a peer gets the final location however fast the node exits.
        """
        if self.bag is not None:
            self.bag.close()
            path = os.path.join(self.bag.path, 'summary.json')
            # at once without ``more``: a second signal while the bag is read loses nothing
            _write_json(path, summary)
            if more is not None:
                _write_json(path, {**summary, **more(self.bag.path)})
        for t in flush:
            self._pubs[t.name].wait_for_all_acked(Duration(seconds=1.0))


def _write_json(path, obj):
    """Write ``obj`` to ``path`` whole or not at all (a new file renamed over the old)."""
    tmp = path + '.part'
    try:
        with open(tmp, 'w') as f:
            json.dump(obj, f)
        os.replace(tmp, path)
    except OSError as e:                                 # the disk that filled up, say
        try:
            os.remove(tmp)                               # no half-written file left behind
        except OSError:
            pass
        raise BagError(f'cannot write {path}: {e.strerror}') from None
