"""
Who gets what sim_node publishes: a volatile topic only while subscribed, the bag always.

sim_node skips the publish of a volatile topic nobody is matched to (recorder.py): these
tests check that a recording does not depend on it and that a subscriber who joins later
gets the topic from then on.
"""
from dogclutch_ros import interface as ifc
from dogclutch_ros.bag_read import read_messages
import rosutil
from rosutil import spin_until

rosutil.isolate()


def test_a_recording_has_every_topic_every_tick_with_nobody_subscribed(procs, tmp_path):
    bag = tmp_path / 'alone'
    proc = procs(real_time_factor=0.0, t_end=0.2, record=str(bag), idle_force=150.0)
    assert proc.wait(60) == 0, proc.output()
    times = {t.name: [] for t in ifc.STATE}
    values = {t.name: [] for t in ifc.STATE}
    for topic, _, t_ns, m in read_messages(str(bag)):
        if topic.lstrip('/') in times:
            times[topic.lstrip('/')].append(t_ns)
            values[topic.lstrip('/')].append(m)
    ticks = [i * 1_000_000 for i in range(1, 201)]
    assert all(ts == ticks for ts in times.values()), {k: len(v) for k, v in times.items()}
    # the samples are the plant's: the sleeve moves, the mismatch is case 2's 500 rpm
    assert values['joint_states'][-1].position[ifc.I_AXIAL] > 0.0
    assert abs(values['dw'][0].data - 500 * 2 * 3.141592653589793 / 60) < 1.0


def test_a_subscriber_that_joins_later_gets_the_topic_from_then_on(ros, procs):
    """Subscribed to joint_states alone first; then to contact_force, xi_wrapped and /clock."""
    proc = procs(idle_force=0.0)                  # real time, until stopped
    import rclpy
    node = rclpy.create_node('late_listener')
    try:
        got = {t.name: [] for t in (ifc.JOINT_STATES, ifc.CONTACT_FORCE, ifc.XI_WRAPPED,
                                    ifc.CLOCK)}
        ifc.JOINT_STATES.subscription(node, got['joint_states'].append)
        spin_until(node, lambda: len(got['joint_states']) > 50, proc=proc)
        assert not any(got[k] for k in got if k != 'joint_states')
        for t in (ifc.CONTACT_FORCE, ifc.XI_WRAPPED, ifc.CLOCK):
            t.subscription(node, got[t.name].append)
        spin_until(node, lambda: all(len(v) > 50 for v in got.values()), proc=proc)
        assert all(m.data == 0.0 for m in got['contact_force'])     # in free flight
        assert all(0.0 <= m.data < 2 * 3.141592653589793 / 10 for m in got['xi_wrapped'])
        # /clock: a tick's simulated time, on the 1 ms grid of the stamps, never back
        clock = [m.clock.sec * 10**9 + m.clock.nanosec for m in got['/clock']]
        assert all(c % 1_000_000 == 0 for c in clock)
        assert all(b > a for a, b in zip(clock, clock[1:]))
    finally:
        node.destroy_node()
