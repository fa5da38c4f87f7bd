"""
controller_node: commands ``actuator_force`` from the plant's measured state.

With ``lockstep`` it answers each joint_states message at once with a ``joint_commands``
message stamped like it, instead of commanding on a timer.

Modes: constant, ramp, profile (table of time and force), synchronized (impact-free push
timed from xi'+ and dw, Eq. 7-13 with the real arrival speed).  The plant geometry is read
from sim_node's own parameters, so there is one source for it.  The plant is ``sim_node``
(a name relative to this node's namespace, or fully qualified); only its own ``location``
switches the law to the hold force.
"""
import math
import sys
import time

from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from std_srvs.srv import SetBool

from . import interface as ifc, ros_args
from .core import automaton as ha
from .core.automaton import wrap
from .core.control import (ForceLaw, MODES, plant_of, shift_config, SHIFT_MODES, SHIFT_SPECS,
                           ShiftLaw)
from .core.params import (check_value, from_values, NODE_SPEC, ParameterError, SPEC as
                          MODEL_SPEC, Spec)
from .interface import AXIAL, I_AXIAL, I_GEAR, I_SLEEVE, SLEEVE
from .throttle import Throttle

F_MAX = 1e5               # [N], as sim_node's F_act range


def _spec(name, default, unit, lo, hi, text, lo_open=False, choices=()):
    return Spec(name, default, unit, 1, lo, hi, lo_open, text, choices)


SPECS = (
    _spec('mode', 'constant', '-', None, None, 'force law', choices=MODES),
    _spec('rate_hz', 1000.0, 'Hz', 0.0, 1e5, 'command rate; unused in lockstep', lo_open=True),
    _spec('F', 150.0, 'N', -F_MAX, F_MAX, 'push force of constant and synchronized'),
    _spec('ramp_rate', 5000.0, 'N/s', -1e8, 1e8, 'ramp slope'),
    _spec('ramp_limit', 150.0, 'N', -F_MAX, F_MAX, 'ramp end value'),
    _spec('profile_t', [0.0], 's', 0.0, 1e3, 'profile times from the first state, rising'),
    _spec('profile_F', [150.0], 'N', -F_MAX, F_MAX,
          'profile forces, one per time, linear in between'),
    _spec('hold_force', 20.0, 'N', -F_MAX, F_MAX, 'force once engaged (0 releases)'),
    _spec('latency', 1e-3, 's', 0.0, 1.0, 'command-to-plant delay the synchronized push '
          'starts early by; unused in lockstep, where a command acts from the state it answers'),
    _spec('sim_node', 'sim_node', '-', None, None,
          'the plant node: relative to this namespace or fully qualified'),
    _spec('start_sim', True, '-', None, None,
          'unpause the plant (<plant>/pause false) once connected'),
    _spec('lockstep', False, '-', None, None, 'answer each joint_states with joint_commands of '
          'its stamp (sim_node lockstep)'),
)
# the shift laws' own settings (F and hold_force are shared with the force laws)
SPECS += tuple(s for s in SHIFT_SPECS if s.name not in {t.name for t in SPECS})
SPEC = {s.name: s for s in SPECS}
# the plant's model (one source) and its tick; sim_node's t_end is its own (0 = no end)
PLANT = tuple(n for n in MODEL_SPEC if n != 't_end') + ('rate_hz',)


def check_one(name, value):
    """Check one value of this node's table; raise ParameterError."""
    s = SPEC[name]
    if isinstance(s.default, list):
        if not isinstance(value, (list, tuple)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and s.lo <= v <= s.hi for v in value):
            raise ParameterError(f"parameter '{name}' = {value!r}: each value must be a finite "
                                 f'number >= {s.lo:g} and <= {s.hi:g} {s.unit}')
    else:
        check_value(name, value, SPEC)


def check(g):
    """Check this node's parameter values ``g``; raise ParameterError naming the first bad."""
    for name, value in g.items():
        check_one(name, list(value) if name.startswith('profile_') else value)
    if len(g['profile_t']) != len(g['profile_F']):
        raise ParameterError(f"profile_t has {len(g['profile_t'])} times and profile_F "
                             f"{len(g['profile_F'])} forces: one force per time")
    if list(g['profile_t']) != sorted(set(g['profile_t'])):
        raise ParameterError(f"profile_t = {list(g['profile_t'])} must rise strictly")


class ControllerNode(Node):
    """A gearshift controller for sim_node."""

    def __init__(self, inputs=ros_args.Inputs((), ())):
        super().__init__('controller_node')
        for name, value in inputs.overrides:      # the table's message before rcl's
            if name in SPEC:
                check_one(name, value)
            else:
                ros_args.unknown_override(name, self.get_fully_qualified_name(), SPEC,
                                          self.get_logger().warning)
        for s in SPECS:
            self.declare_parameter(s.name, s.default, ros_args.descriptor(
                s, 'a node name' if s.name == 'sim_node' else None))
        g = {s.name: self.get_parameter(s.name).value for s in SPECS}
        check(g)                               # all of it before the wait for the plant
        self.plant_name = self._resolve_plant(g['sim_node'])
        self.lockstep = g['lockstep']
        if self.lockstep:
            g['latency'] = 0.0
        plant = self._plant()
        self.shift = g['mode'] in SHIFT_MODES
        if self.shift:                  # force and motor torque: joint_commands carries both
            self.law = ShiftLaw(g['mode'], plant, shift_config(
                {s.name: g[s.name] for s in SHIFT_SPECS}), latency=g['latency'])
            self._reported = False
            self._named = 0                  # phases named on a command so far
        else:
            self.law = ForceLaw(g['mode'], F=g['F'], ramp_rate=g['ramp_rate'],
                                ramp_limit=g['ramp_limit'],
                                profile=list(zip(g['profile_t'], g['profile_F'])),
                                hold_force=g['hold_force'], latency=g['latency'], plant=plant,
                                tick=plant['tick'])
        self.state = None
        self.loc = ha.L4 if plant['start_engaged'] else ha.L1
        self.phi = plant['phi']
        cmd = ifc.JOINT_COMMANDS if self.lockstep or self.shift else ifc.ACTUATOR_FORCE
        on_state = self._answer if self.lockstep else self._on_state
        self.pub = cmd.publisher(self)
        ifc.JOINT_STATES.subscription(self, on_state)
        if not self.lockstep:
            self.create_timer(1.0 / g['rate_hz'], self._on_timer)    # ROS time (use_sim_time)
        self._others_log = Throttle(5.0)
        self._location = ifc.LOCATION.subscription(self, self._on_location)
        self._refused = False
        self._start = g['start_sim']
        # A paused plant publishes no /clock, so the start handshake runs on the wall clock.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._start_timer = self.create_timer(0.05, self._start_plant, clock=steady)
        self.create_timer(0.2, self._resubscribe, clock=steady)
        self.get_logger().info(f'mode {g["mode"]}, ' + (
            'in lockstep' if self.lockstep else f'commanding at {g["rate_hz"]:g} Hz') +
            f', plant {self.plant_name}')

    def _resolve_plant(self, name):
        """Fully qualified name of the plant ``name`` (resolved like a topic name)."""
        try:
            fqn = expand_topic_name(name, self.get_name(), self.get_namespace())
            ns, _, base = fqn.rpartition('/')
            validate_namespace(ns or '/')
            validate_node_name(base)
        except (NameValidationException, ValueError) as e:    # rcl raises the latter
            raise ParameterError(f"parameter 'sim_node' = {name!r} is not a node name: "
                                 f"{' '.join(str(e).split())}") from None
        return fqn

    def _call(self, srv, service, req):
        name = f'{self.plant_name}/{service}'
        cli = self.create_client(srv, name)
        if not cli.wait_for_service(timeout_sec=30.0):
            raise RuntimeError(f'{name} is not available: is {self.plant_name} running?')
        fut = cli.call_async(req)
        rclpy.spin_until_future_complete(self, fut, timeout_sec=30.0)
        if fut.result() is None:
            raise RuntimeError(f'{name} did not answer')
        return fut.result()

    def _plant(self):
        res = self._call(GetParameters, 'get_parameters', GetParameters.Request(
            names=list(PLANT))).values
        vals = {}
        for n, pv in zip(PLANT, res):
            # by the value's own type: sim_node takes -p m:=6 (an integer) for a double
            vals[n] = parameter_value_to_python(pv)
            if vals[n] is None:
                raise RuntimeError(f'{self.plant_name} has no parameter {n!r}: not a sim_node?')
        tick = 1.0 / check_value('rate_hz', vals.pop('rate_hz'), NODE_SPEC)
        return plant_of(from_values(vals), tick)          # the plant's own Params, in SI

    def _from_plant_only(self):
        """
        Whether every publisher matched on ``location`` is the plant's.

        A message does not say who sent it (rclpy's MessageInfo has no publisher gid), so
        while another node publishes there no location can be trusted.
        """
        ends = self.get_publishers_info_by_topic(self._location.topic_name)
        others = [n for n in (f'{e.node_namespace.rstrip("/")}/{e.node_name}' for e in ends)
                  if n != self.plant_name]
        known = [n for n in others if '_NODE_NAME_UNKNOWN_' not in n]   # not yet discovered
        if known and self._others_log.allows(time.monotonic()):
            self.get_logger().warning(
                f'location is also published by {", ".join(known)}, not only by '
                f'{self.plant_name}: ignored until only {self.plant_name} publishes it')
        # the matched count also covers a publisher the graph does not show yet
        return not others and len(ends) == self._location.get_publisher_count() == 1

    def _on_location(self, msg):
        if self._from_plant_only():
            self.loc = msg.data
        else:
            self._refused = True

    def _resubscribe(self):
        """After a refused location: once only the plant publishes, take its latched value."""
        if self._refused and self._from_plant_only():
            self._refused = False
            self.destroy_subscription(self._location)
            self._location = ifc.LOCATION.subscription(self, self._on_location)

    def _on_state(self, msg):
        self.state = msg

    def _start_plant(self):
        # in lockstep the plant's first state must reach us: it is not sent twice
        if not self._start:
            self._start_timer.cancel()
        elif self.pub.get_subscription_count() > 0 and (
                not self.lockstep or self.count_publishers(ifc.JOINT_STATES.name) > 0):
            self._start = False
            cli = self.create_client(SetBool, f'{self.plant_name}/{ifc.PAUSE.name}')
            cli.call_async(SetBool.Request(data=False))

    def _command(self, s):
        """``(names, efforts, phase)`` the law gives for the joint_states message ``s``."""
        # xi and dw from the same message as x and v (Eq. 3, 6): one consistent sample
        t = ifc.seconds(s.header.stamp)
        xi_w = wrap(s.position[I_GEAR] - s.position[I_SLEEVE], self.phi)
        dw = s.velocity[I_GEAR] - s.velocity[I_SLEEVE]
        obs = (t, s.position[I_AXIAL], s.velocity[I_AXIAL], xi_w, dw, self.loc)
        if not self.shift:
            return [AXIAL], [float(self.law.force(*obs))], ''
        out = self.law.command(*obs)      # gear left out: the plant's load T_g holds
        names = self._entered()
        if self.law.done(self.loc) and not self._reported:
            self._reported = True
            names.append('done')
            self.get_logger().info('shift phases [s]: ' + ', '.join(
                f'{k} {v:.4f}' for k, v in self.law.phase_times().items()))
        if not names:                                 # the phase it was in goes on
            names = [self.law.phase or 'done']
        return [AXIAL, SLEEVE], [float(out.F_act), float(out.T_s)], ifc.phase_frame(names)

    def _entered(self):
        """Return the names of the phases the law entered since the last command."""
        new = self.law.phases[self._named:]
        self._named = len(self.law.phases)
        return [ph.name for ph in new]

    def _on_timer(self):
        if self.state is not None:
            self._send(self.state)

    def _answer(self, s):
        """Lockstep: the command answering the tick of ``s`` carries its stamp."""
        self._send(s)

    def _send(self, s):
        """
        Command for the state ``s``: a JointState stamped like ``s``, its phases as frame_id.

        The phases ride on the command itself (interface.phase_frame): sim_node publishes and
        records them on shift_phase and decides when the run ends from the stream it steps
        on; a second topic would not be ordered with it.
        """
        names, efforts, phase = self._command(s)
        if self.shift or self.lockstep:
            self.pub.publish(JointState(header=Header(stamp=s.header.stamp, frame_id=phase),
                                        name=names, effort=efforts))
        else:
            self.pub.publish(Float64(data=efforts[0]))


def main(args=None):
    try:
        inputs = ros_args.inputs(sys.argv if args is None else args)   # files rcl chokes on
        rclpy.init(args=args)
    except (ValueError, ros_args.RCLError) as e:
        return ros_args.fail('controller_node', e)
    node = None
    code = 0
    try:
        node = ControllerNode(inputs)
        rclpy.spin(node)
    except (ValueError, RuntimeError, ParameterException, ros_args.RCLError) as e:
        # a signal shuts the context down under whatever was running: a stop, not an error
        code = ros_args.fail('controller_node', e) if rclpy.ok() else 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
