"""
controller_node: commands ``actuator_force`` from the plant's measured state.

With ``lockstep`` it answers each joint_states message at once with a ``joint_commands``
message stamped like it, instead of commanding on a timer.

Modes: constant, ramp, profile (table of time and force), synchronized (impact-free push
timed from xi'+ and dw, Eq. 7-13 with the real arrival speed).  The plant geometry is read
from sim_node's own parameters, so there is one source for it.
"""
import sys

from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

from . import interface as ifc, ros_args
from .core.automaton import wrap
from .core.control import ForceLaw, MODES
from .core.params import check_value, NODE_SPEC, pitch
from .interface import AXIAL, I_AXIAL, I_GEAR, I_SLEEVE

PARAMS = (
    ('mode', 'constant', f'force law: {", ".join(MODES)}'),
    ('rate_hz', 1000.0, 'command rate [Hz]'),
    ('F', 150.0, 'push force of constant and synchronized [N]'),
    ('ramp_rate', 5000.0, 'ramp slope [N/s]'),
    ('ramp_limit', 150.0, 'ramp end value [N]'),
    ('profile_t', [0.0], 'profile times from the first state [s]'),
    ('profile_F', [150.0], 'profile forces [N], linear in between'),
    ('hold_force', 20.0, 'force once engaged [N] (0 releases)'),
    ('latency', 1e-3, 'command-to-plant delay the synchronized push starts early by [s]; '
     'unused in lockstep, where a command acts from the state it answers'),
    ('sim_node', 'sim_node', 'name of the plant node (its parameters give the geometry)'),
    ('start_sim', True, 'unpause the plant (~/pause false) once connected'),
    ('lockstep', False, 'answer each joint_states with joint_commands of its stamp '
     '(sim_node lockstep); rate_hz is then unused'),
)


class ControllerNode(Node):
    """A gearshift controller for sim_node."""

    def __init__(self):
        super().__init__('controller_node')
        for name, default, text in PARAMS:
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        g = {n: self.get_parameter(n).value for n, _, _ in PARAMS}
        if g['lockstep']:
            g['latency'] = 0.0
        plant = self._plant(g['sim_node'])
        self.law = ForceLaw(g['mode'], F=g['F'], ramp_rate=g['ramp_rate'],
                            ramp_limit=g['ramp_limit'],
                            profile=list(zip(g['profile_t'], g['profile_F'])),
                            hold_force=g['hold_force'], latency=g['latency'], plant=plant,
                            tick=plant['tick'])
        self.state = None
        self.loc = 1
        self.phi = plant['phi']
        self.lockstep = g['lockstep']
        cmd, on_state = (ifc.JOINT_COMMANDS, self._answer) if self.lockstep else \
            (ifc.ACTUATOR_FORCE, self._on_state)
        self.pub = cmd.publisher(self)
        ifc.JOINT_STATES.subscription(self, on_state)
        if not self.lockstep:
            self.create_timer(1.0 / g['rate_hz'], self._on_timer)    # ROS time (use_sim_time)
        ifc.LOCATION.subscription(self, lambda m: setattr(self, 'loc', m.data))
        self._start = g['start_sim']
        # A paused plant publishes no /clock, so the start handshake runs on the wall clock.
        self._start_timer = self.create_timer(
            0.05, self._start_plant, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'mode {g["mode"]}, ' + (
            'in lockstep' if self.lockstep else f'commanding at {g["rate_hz"]:g} Hz'))

    def _call(self, srv, name, req):
        cli = self.create_client(srv, name)
        if not cli.wait_for_service(timeout_sec=30.0):
            raise RuntimeError(f'{name} is not available: is {name.split("/")[1]} running?')
        fut = cli.call_async(req)
        rclpy.spin_until_future_complete(self, fut, timeout_sec=30.0)
        if fut.result() is None:
            raise RuntimeError(f'{name} did not answer')
        return fut.result()

    def _plant(self, sim):
        names = ['x0', 'x_fed', 'Phi_b_deg', 'z', 'm', 'rate_hz']
        res = self._call(GetParameters, f'/{sim}/get_parameters', GetParameters.Request(
            names=names)).values
        si = {n: check_value(n, pv.integer_value if n == 'z' else pv.double_value,
                             NODE_SPEC if n == 'rate_hz' else None)    # file units to SI
              for n, pv in zip(names, res)}
        return {'x0': si['x0'], 'x_fed': si['x_fed'], 'Phi_b': si['Phi_b_deg'],
                'phi': pitch(si['z']), 'm': si['m'], 'tick': 1.0 / si['rate_hz']}

    def _on_state(self, msg):
        self.state = msg

    def _start_plant(self):
        # in lockstep the plant's first state must reach us: it is not sent twice
        if not self._start:
            self._start_timer.cancel()
        elif self.pub.get_subscription_count() > 0 and (
                not self.lockstep or self.count_publishers('joint_states') > 0):
            self._start = False
            self._call_async_unpause()

    def _force(self, s):
        """Force [N] the law gives for the joint_states message ``s``."""
        # xi and dw from the same message as x and v (Eq. 3, 6): one consistent sample
        t = s.header.stamp.sec + s.header.stamp.nanosec * 1e-9
        xi_w = wrap(s.position[I_GEAR] - s.position[I_SLEEVE], self.phi)
        dw = s.velocity[I_GEAR] - s.velocity[I_SLEEVE]
        return float(self.law.force(t, s.position[I_AXIAL], s.velocity[I_AXIAL], xi_w, dw,
                                    self.loc))

    def _on_timer(self):
        if self.state is not None:
            self.pub.publish(Float64(data=self._force(self.state)))

    def _answer(self, s):
        """Lockstep: the command answering the tick of ``s`` carries its stamp."""
        self.pub.publish(JointState(header=s.header, name=[AXIAL], effort=[self._force(s)]))

    def _call_async_unpause(self):
        cli = self.create_client(SetBool,
                                 f'/{self.get_parameter("sim_node").value}/{ifc.PAUSE.name}')
        cli.call_async(SetBool.Request(data=False))


def main(args=None):
    try:
        ros_args.inputs(sys.argv if args is None else args)    # files rcl would choke on
        rclpy.init(args=args)
    except (ValueError, ros_args.RCLError) as e:
        return ros_args.fail('controller_node', e)
    node = None
    code = 0
    try:
        node = ControllerNode()
        rclpy.spin(node)
    except (ValueError, RuntimeError, ParameterException, ros_args.RCLError) as e:
        code = ros_args.fail('controller_node', e)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
