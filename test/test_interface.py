"""The interface table (dogclutch_ros.interface) is what sim_node offers, on DDS and in a bag."""
from dogclutch_ros import interface as ifc
from dogclutch_ros.bag_read import read_messages
import rosutil
from rosutil import Probe, spin_until
import yaml

rosutil.isolate()


def test_the_graph_and_the_bag_hold_the_table(ros, procs, tmp_path):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    bag = tmp_path / 'rec'
    proc = procs(record=str(bag), start_paused=True)
    probe = Probe()
    n = probe.node
    out = ifc.STATE + ifc.CHANGES + (ifc.CLOCK, ifc.DIAGNOSTICS)
    ends = [(t, n.get_publishers_info_by_topic) for t in out] + \
        [(t, n.get_subscriptions_info_by_topic) for t in ifc.COMMANDS]

    def plant(t, info):
        return [e for e in info(n.resolve_topic_name(t.name)) if e.node_name == 'sim_node']
    try:
        # and a diagnostics message: the node spins (its signal handler is in place)
        spin_until(n, lambda: all(plant(t, info) for t, info in ends) and
                   probe.msgs['diagnostics'], proc=proc)
        for t, info in ends:
            mine = plant(t, info)
            assert len(mine) == 1, t.name
            q = mine[0].qos_profile
            assert mine[0].topic_type == t.type_name, t.name
            assert (q.reliability == ReliabilityPolicy.RELIABLE) == t.qos.reliable, t.name
            assert (q.durability == DurabilityPolicy.TRANSIENT_LOCAL) == \
                t.qos.transient_local, t.name
    finally:
        probe.destroy()
    assert proc.stop() == 0
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    recorded = {m['topic_metadata']['name']: m['topic_metadata']
                for m in meta['topics_with_message_count']}
    for t in ifc.TOPICS.values():
        if t is not ifc.CLOCK:                      # /clock is not recorded (bag play makes it)
            name = t.name if t.name.startswith('/') else '/' + t.name
            assert recorded[name]['type'] == t.type_name
            assert recorded[name]['offered_qos_profiles'] == [t.qos.rosbag2()], name
    assert {topic for topic, _, _, _ in read_messages(str(bag))} >= \
        {'/location', '/guard', '/stage'}


def test_recorded_matches_by_the_last_part_of_a_name():
    assert ifc.recorded('/r1/joint_states') is ifc.JOINT_STATES
    assert ifc.recorded('/diagnostics') is ifc.DIAGNOSTICS
    assert ifc.recorded('/r1/other') is None
