"""
The ROS interface of sim_node as plain data: topics, message types, QoS, joint names.

One table for the nodes, replay, the bag writer, lockstep and the tests.  No ROS import at
module level (the bag and the offline tools need none): ``Topic.publisher`` and
``Topic.subscription`` make the rclpy endpoints.

Relative names follow the node's namespace (``-r __ns:=/r1``); ``/clock`` and
``/diagnostics`` are absolute by ROS convention.
"""
from dataclasses import dataclass
import importlib

_FOREVER = {'sec': 9223372036, 'nsec': 854775807}      # rosbag2's "no limit" duration


def load(type_name):
    """Import the Python class of ``pkg/msg/Name`` or ``pkg/srv/Name``."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


@dataclass(frozen=True)
class QoS:
    """The QoS of a topic: keep-last ``depth``, reliable or best effort, latched or not."""

    depth: int = 10
    reliable: bool = True
    transient_local: bool = False

    def profile(self):
        """Return the rclpy QoSProfile."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        return QoSProfile(
            depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE if self.reliable else
            ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if self.transient_local else
            DurabilityPolicy.VOLATILE)

    def rosbag2(self):
        """Return this QoS as an offered profile of rosbag2 metadata, format 9: a dict."""
        return {'history': 'keep_last', 'depth': self.depth,
                'reliability': 'reliable' if self.reliable else 'best_effort',
                'durability': 'transient_local' if self.transient_local else 'volatile',
                'deadline': dict(_FOREVER), 'lifespan': dict(_FOREVER),
                'liveliness': 'automatic', 'liveliness_lease_duration': dict(_FOREVER),
                'avoid_ros_namespace_conventions': False}


SAMPLES = QoS(depth=10)          # a value per tick: the newest matter
LATEST = QoS(depth=1, transient_local=True)   # current state: a late joiner gets exactly it
EVENTS = QoS(depth=100)          # transitions: each delivered in order, none replayed


@dataclass(frozen=True)
class Topic:
    """A topic: its name, message type ``type_name`` (``pkg/msg/Name``) and QoS."""

    name: str
    type_name: str
    qos: QoS = SAMPLES

    def publisher(self, node):
        """
        Create the publisher of ``node`` (an rclpy Node) on this topic.

        Without rclpy's default QoS-event handlers: each is a waitable the executor rebuilds
        its wait set with on every iteration (two per publisher, a third of a 1 kHz tick's
        cost); an incompatible subscriber is still reported on the subscriber's side.
        """
        from rclpy.event_handler import PublisherEventCallbacks
        return node.create_publisher(
            load(self.type_name), self.name, self.qos.profile(),
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))

    def subscription(self, node, callback, qos=None):
        """Create a subscription of ``node``, with this topic's QoS unless ``qos`` is given."""
        return node.create_subscription(load(self.type_name), self.name, callback,
                                        (qos or self.qos).profile())


JOINT_STATES = Topic('joint_states', 'sensor_msgs/msg/JointState')
XI_WRAPPED = Topic('xi_wrapped', 'std_msgs/msg/Float64')
DW = Topic('dw', 'std_msgs/msg/Float64')
CONTACT_FORCE = Topic('contact_force', 'std_msgs/msg/Float64')
CONTACT_TORQUE = Topic('contact_torque', 'std_msgs/msg/Float64')
CONTACT_FORCE_PEAK = Topic('contact_force_peak', 'std_msgs/msg/Float64')
CONTACT_TORQUE_PEAK = Topic('contact_torque_peak', 'std_msgs/msg/Float64')
LOCATION = Topic('location', 'std_msgs/msg/UInt8', LATEST)
STAGE = Topic('stage', 'std_msgs/msg/UInt8', LATEST)
GUARD = Topic('guard', 'std_msgs/msg/UInt8', EVENTS)
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock')
DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
ACTUATOR_FORCE = Topic('actuator_force', 'std_msgs/msg/Float64')
JOINT_COMMANDS = Topic('joint_commands', 'sensor_msgs/msg/JointState')
# A shift law's phases (speed_sync, recover, full_shift), one message per phase entered:
# stamp [s, sim time] when it began, frame_id its name; 'done' once the law has finished.
# sim_node publishes (and records) it from the phases the joint_commands headers carry
# (phase_names), at the tick each answers: one source, in the stream the plant steps on.
SHIFT_PHASE = Topic('shift_phase', 'std_msgs/msg/Header', EVENTS)
# The inputs the plant held over the tick that begins at the stamp, as it applied them (after
# refusals, command_timeout and the idle inputs): names JOINTS, effort [F_act N, T_s N m,
# T_g N m]; one message where they change.  A recording's force history (simulate
# --force-from) is read from it: the commands themselves say what was asked, not what held.
APPLIED_INPUTS = Topic('applied_inputs', 'sensor_msgs/msg/JointState', LATEST)
PHASE_SEP = ','


def phase_frame(names):
    """
    Return a command's header frame_id: the phases its law was in while answering, in order.

    The phase it answers in comes last ('done' once finished); the ones before it were
    entered and left in that same tick, so none is lost to a tick's resolution.
    """
    return PHASE_SEP.join(names)


def phase_names(frame_id):
    """Return the phases a command's header frame_id names (none for a plain controller)."""
    return frame_id.split(PHASE_SEP) if frame_id else []


STATE = (JOINT_STATES, XI_WRAPPED, DW, CONTACT_FORCE, CONTACT_TORQUE, CONTACT_FORCE_PEAK,
         CONTACT_TORQUE_PEAK)                       # published every tick
CHANGES = (LOCATION, GUARD, STAGE)                  # published when they change
COMMANDS = (ACTUATOR_FORCE, JOINT_COMMANDS)         # sim_node's inputs
REPORTS = (SHIFT_PHASE, APPLIED_INPUTS)  # sim_node's, of the commands it took
TOPICS = {t.name: t for t in STATE + CHANGES + COMMANDS + REPORTS + (CLOCK, DIAGNOSTICS)}
LAST = CHANGES + REPORTS + STATE + (CLOCK,)     # whose last message a peer waits for at exit


def recorded(name):
    """Return the entry of a recorded topic (``/ns/joint_states`` by its last part), or None."""
    last = name.rsplit('/', 1)[-1]
    return TOPICS.get(last) or TOPICS.get('/' + last)


@dataclass(frozen=True)
class Service:
    """A private service of sim_node (``~/name``); a peer calls it as ``<plant>/name``."""

    name: str
    type_name: str


RESET = Service('reset', 'std_srvs/srv/Trigger')
PAUSE = Service('pause', 'std_srvs/srv/SetBool')

# joint_states names its joints in this order; joint_commands names the ones it sets.
# position [m, rad, rad], velocity [m/s, rad/s, rad/s]; effort: F_act [N] on the axial
# joint, the side contact torque on sleeve and gear [N m].
AXIAL, SLEEVE, GEAR = 'sleeve_axial', 'sleeve', 'gear'
JOINTS = (AXIAL, SLEEVE, GEAR)
I_AXIAL, I_SLEEVE, I_GEAR = range(len(JOINTS))


def seconds(stamp):
    """Time [s] of a header stamp (builtin_interfaces/Time): a tick's simulated time."""
    return stamp.sec + stamp.nanosec * 1e-9
