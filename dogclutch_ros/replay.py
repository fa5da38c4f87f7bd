"""``dogclutch replay BAG``: summary, CSV, plot and live playback of a sim_node recording."""
import json
import os
import sys
import time

from . import report
from .bag import BagError
from .bag_read import BagReader, read_messages

EXPECTED = {'/joint_states': 'sensor_msgs/msg/JointState', '/location': 'std_msgs/msg/UInt8',
            '/guard': 'std_msgs/msg/UInt8', '/xi_wrapped': 'std_msgs/msg/Float64',
            '/dw': 'std_msgs/msg/Float64', '/contact_force': 'std_msgs/msg/Float64',
            '/contact_torque': 'std_msgs/msg/Float64', '/stage': 'std_msgs/msg/UInt8',
            '/contact_force_peak': 'std_msgs/msg/Float64',
            '/contact_torque_peak': 'std_msgs/msg/Float64'}
REQUIRED = ('/joint_states', '/location', '/guard')


def _topic(name):
    """Match topics recorded in a namespace (``/ns/joint_states``) by their last part."""
    return '/' + name.rsplit('/', 1)[-1]


def load(path):
    """
    Read a bag: return (summary, rows, reader); the reader says what damage it found.

    Raise BagError on bad input, and when damage leaves nothing to summarise.
    """
    bag = BagReader(path)
    summ = report.StreamSummary()
    rows, seen, wrong = [], {}, None
    state = {'location': 1, 'guard': 0, 'stage': 1}
    pending = None

    def flush(p):
        js = p['js']
        th = list(js.position) + [0.0] * 3
        w = list(js.velocity) + [0.0] * 3
        rows.append((p['t'], th[0], w[0], th[1], w[1], th[2], w[2], p.get('/xi_wrapped', 0.0),
                     p.get('/dw', 0.0), list(js.effort)[0] if js.effort else 0.0,
                     p.get('/contact_force', 0.0), p.get('/contact_torque', 0.0),
                     state['location'], state['guard'], state['stage'],
                     p.get('/contact_force_peak', 0.0), p.get('/contact_torque_peak', 0.0)))
    for topic, typ, t_ns, msg in bag.messages():
        key = _topic(topic)
        want = EXPECTED.get(key)
        if want is None:
            continue
        if typ != want:
            wrong = wrong or f'topic {topic} has type {typ}, expected {want}'
            continue
        seen[key] = True
        t = t_ns * 1e-9
        if key == '/location':
            summ.location(t, msg.data)
            state['location'] = msg.data
        elif key == '/guard':
            summ.guard(t, msg.data)
            state['guard'] = msg.data
        elif key == '/stage':
            state['stage'] = msg.data
        elif key == '/joint_states':
            if pending is not None:
                flush(pending)
            pending = {'t': t, 'js': msg}
            summ.sample(t)
        else:
            if pending is not None and abs(pending['t'] - t) < 1e-12:
                pending[key] = msg.data
            summ.sample(t, F_c=msg.data if key == '/contact_force_peak' else None,
                        T_c=msg.data if key == '/contact_torque_peak' else None,
                        dw=msg.data if key == '/dw' else None)
    if pending is not None:
        flush(pending)
    missing = [t for t in REQUIRED if t not in seen]
    damage = f' ({bag.describe()})' if bag.damage else ''
    if wrong:
        raise BagError(wrong + damage)
    if missing:
        if damage:
            raise BagError(f'{bag.describe()}: no {", ".join(missing)} messages could be read')
        raise BagError(f'{path} has no {", ".join(missing)} messages: not a sim_node '
                       f'recording ({bag.count} messages read)')
    return summ.result(), rows, bag


def integrity(bag):
    """Return what the JSON summary says of a bag's state: integrity, lost [s], damage."""
    def s(t_ns):
        return None if t_ns is None else t_ns * 1e-9
    return {'integrity': bag.integrity,
            'lost': [{'t_start': s(x.t_start_ns), 't_end': s(x.t_end_ns), 'reason': x.reason}
                     for x in bag.lost],
            'damage': list(bag.damage)}


def warn(bag):
    """Print the one warning line of a damaged bag to stderr."""
    def s(t_ns, end):
        return end if t_ns is None else f'{t_ns * 1e-9:.4f} s'
    lost = ', '.join(f'{s(x.t_start_ns, "start")} to {s(x.t_end_ns, "end")}' for x in bag.lost)
    print(f'dogclutch: warning: {bag.describe()}' + (f'; messages lost: {lost}' if lost else '')
          + '; the summary covers what could be read', file=sys.stderr)


def force_history(path):
    """Return the force applied in each recorded tick: ``[(t_start, t_stop, F)]`` [s, s, N]."""
    out, t_prev = [], 0.0
    bag = BagReader(path)
    for topic, _, t_ns, msg in bag.messages():
        t = t_ns * 1e-9
        # a lockstep recording starts with the state at t = 0, the end of no tick
        if _topic(topic) == '/joint_states' and msg.effort and t > t_prev:
            out.append((t_prev, t, msg.effort[0]))
            t_prev = t
    if bag.damage:
        raise BagError(f'--force-from: {bag.describe()}; a force history must be complete')
    if not out:
        raise BagError(f'{path} has no /joint_states messages with an applied force')
    return out


def publish(path, rate, delay=2.0):
    """
    Play the recorded topics back on ROS with their recorded timing, and /clock.

    All publishers exist before playback starts, which waits (up to ``delay`` seconds) for a
    first subscriber and until all subscribers seen on the graph are matched, so listeners
    started first get everything; with nobody listening it starts after ``delay``.
    """
    import importlib

    import rclpy
    from rclpy.duration import Duration
    from rosgraph_msgs.msg import Clock

    from .sim_node import _stamp, EVENT_QOS, LATEST_QOS
    msgs = sorted(read_messages(path, raw=True), key=lambda m: m[2])
    rclpy.init()
    node = rclpy.create_node('dogclutch_replay')
    pubs = {}
    clock = node.create_publisher(Clock, '/clock', 100)
    t_clock = None
    for topic, typ, _, _ in msgs:
        if topic not in pubs:
            pkg, _, name = typ.split('/')
            cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
            qos = {'/location': LATEST_QOS, '/stage': LATEST_QOS,
                   '/guard': EVENT_QOS}.get(_topic(topic), 10)
            pubs[topic] = node.create_publisher(cls, topic, qos)
    everyone = list(pubs.items()) + [('/clock', clock)]
    end = time.monotonic() + delay

    def matched():
        counts = [(p.get_subscription_count(), node.count_subscribers(t)) for t, p in everyone]
        return any(m for m, _ in counts) and all(m >= g for m, g in counts)

    while time.monotonic() < end and not matched():
        rclpy.spin_once(node, timeout_sec=0.02)
    try:
        t0w, t0s = time.monotonic(), msgs[0][2] * 1e-9 if msgs else 0.0
        for topic, typ, t_ns, data in msgs:
            delay = (t_ns * 1e-9 - t0s) / rate - (time.monotonic() - t0w)
            if delay > 0:
                time.sleep(delay)
            if t_ns != t_clock:
                clock.publish(Clock(clock=_stamp(t_ns * 1e-9)))
                t_clock = t_ns
            pubs[topic].publish(data)
        for topic, pub in everyone:                  # let the last messages arrive
            if _topic(topic) in ('/location', '/guard', '/stage', '/clock'):
                pub.wait_for_all_acked(Duration(seconds=1.0))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(args):
    """Run ``dogclutch replay``; return the exit code (1: the bag is damaged, see README)."""
    summ, rows, bag = load(args.bag)
    if args.csv:
        report.write_csv(args.csv, rows)
    if args.plot:
        from .core.params import from_values
        report.write_plot(args.plot, rows, from_values({}), title=os.path.basename(args.bag))
    if args.json:
        print(json.dumps({**summ, **integrity(bag)}))
    else:
        print(report.human(summ, os.path.basename(os.path.normpath(args.bag))))
    if bag.damage:
        sys.stdout.flush()
        warn(bag)
    if args.publish:
        publish(args.bag, args.rate, args.delay)
    return 1 if bag.damage else 0
