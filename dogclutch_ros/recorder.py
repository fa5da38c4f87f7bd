"""
Recorder: sends each of sim_node's messages to its publisher and, when recording, to the bag.

Messages are recorded at simulated time (the bag's log time), so a recording replays the
engagement as the plant stepped it, however late DDS delivered it.

A message of a volatile topic is published only while a subscriber is matched: DDS gives a
volatile sample only to the readers matched when it is written, so one written to none
reaches no one, however soon a reader joins.  A publish costs 2.5 us in a tight loop and
about 10 us on a 1 kHz tick (cold caches): a plant nobody listens to on its six Float64
topics and /clock saves most of its publishing.  The count (2 us on a tick) is taken again
after ``MATCH_EVERY`` messages of the topic or ``MATCH_PERIOD``, whichever comes first: a
new subscriber may miss that much more of the stream than DDS's own matching makes it
miss.  The bag records every message either way.
"""
import json
import os
import time

from rclpy.duration import Duration
from rclpy.serialization import serialize_message

from .bag import BagError, BagWriter

MATCH_EVERY = 8               # messages of a topic between two counts of its subscribers
MATCH_PERIOD = 0.01           # [wall s] and at most this long
FLUSH_S = 2.0                 # [wall s] the wait at close for readers of the last messages


class Recorder:
    """Publishers of ``topics`` and ``unrecorded``; the bag at ``path`` of topics, inputs."""

    def __init__(self, node, path, topics, inputs=(), unrecorded=()):
        self._node = node
        self.bag = BagWriter(path) if path else None
        # keyed by name: a str hashes once, a frozen dataclass on every lookup (8 a tick);
        # each with whether it is volatile (published only to matched subscribers)
        self._pubs = {t.name: (t.publisher(node), not t.qos.transient_local)
                      for t in (*topics, *unrecorded)}
        self._cids = {} if self.bag is None else {
            t.name: self.bag.add_topic(node.resolve_topic_name(t.name), t.type_name,
                                       t.qos.rosbag2())
            for t in (*topics, *inputs)}                 # inputs: recorded, not published
        self._matched = {}                # name: (messages, wall time to count again, matched)
        self._error_logged = False

    def publisher(self, topic):
        return self._pubs[topic.name][0]

    def listened(self, topic, fresh=False):
        """Whether a subscriber is matched to ``topic``: counted now if ``fresh``."""
        name = topic.name
        now = time.monotonic()
        left, until, matched = self._matched.get(name, (0, 0.0, False))
        if fresh or left <= 0 or now >= until:
            matched = self._pubs[name][0].get_subscription_count() > 0
            left, until = MATCH_EVERY, now + MATCH_PERIOD
        self._matched[name] = (left - 1, until, matched)
        return matched

    def publish(self, topic, msg, t):
        """Publish ``msg`` on ``topic`` (if anyone can get it) and record it at ``t`` [s]."""
        pub, volatile = self._pubs[topic.name]
        if not volatile or self.listened(topic):
            pub.publish(msg)
        if self.bag is not None:
            self.record(topic, msg, t)

    def record(self, topic, msg, t):
        """Record ``msg`` (one the node received, say) at simulated time ``t`` [s]."""
        cid = self._cids.get(topic.name)
        if cid is None:                                  # not recording, or unrecorded
            return
        if not self.bag.write(cid, serialize_message(msg), int(round(t * 1e9))) \
                and not self._error_logged:
            self._error_logged = True               # once: the node simulates on
            self._node.get_logger().error(f'recording stopped: {self.bag.error}; simulating on')

    def close(self, summary, flush=(), more=None):
        """
        Finish the bag and write ``summary`` beside it as summary.json.

        ``more(path)``, if given, adds entries read from the finished bag at ``path``.

        Then wait until reliable subscribers of the topics ``flush`` (those it publishes)
        have the last messages (:func:`wait_acked`).
        """
        if self.bag is not None:
            self.bag.close()
            path = os.path.join(self.bag.path, 'summary.json')
            # at once without ``more``: a second signal while the bag is read loses nothing
            _write_json(path, summary)
            if more is not None:
                _write_json(path, {**summary, **more(self.bag.path)})
        wait_acked([self.publisher(t) for t in flush if t.name in self._pubs])


def wait_acked(pubs, budget=FLUSH_S):
    """
    Wait (``budget`` [wall s] in all) until reliable readers of ``pubs`` have the last messages.

    So a peer gets the final location and state however fast the node exits: what a reader
    has not acknowledged dies with the process.  In the order given: the first matter most.
    """
    end = time.monotonic() + budget
    for pub in pubs:
        left = end - time.monotonic()
        if left <= 0.0:                      # a reader that stopped acknowledging: go
            return
        pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))


def _write_json(path, obj):
    """Write ``obj`` to ``path`` whole or not at all (a new file renamed over the old)."""
    tmp = path + '.part'
    try:
        with open(tmp, 'w') as f:
            json.dump(obj, f)
        os.replace(tmp, path)
    except BaseException as e:           # the disk that filled up, or a second signal
        try:
            os.remove(tmp)                               # no half-written file left behind
        except OSError:
            pass
        if isinstance(e, OSError):
            raise BagError(f'cannot write {path}: {e.strerror}') from None
        raise
