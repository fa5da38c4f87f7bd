"""
sim_node: steps the dog clutch automaton on a steady-clock timer and publishes its state.

With ``lockstep`` it advances a tick only once the ``joint_commands`` answering the last
state arrived (or ``lockstep_timeout`` passed), so a recording is a function of the
parameters alone (see lockstep.py).

Topics, QoS and units are listed in the README.  All model parameters (core.params.SPECS)
and the node's own settings (NODE_SPECS) are declared ROS parameters.
"""
import gc
import math
import os
import signal
import sys
import time

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header, UInt8
from std_srvs.srv import SetBool, Trigger

from . import diagnostics, interface as ifc, loop, ros_args
from .bag import BagError
from .core import automaton as ha
from .core.params import check_value, from_values, NODE_SPEC, ParameterError, SPECS
from .core.simulator import Simulator, StageChange, ZenoError
from .lockstep import Command, CommandError, force_command, Gate, joint_command
from .pacer import Pacer, Ticker
from .recorder import Recorder
from .report import StreamSummary
from .throttle import Throttle

MODEL = [s for s in SPECS if s.name != 't_end']      # t_end is a node setting here
DECLARED = {s.name: s for s in MODEL + list(NODE_SPEC.values())}
NO_FIGURES = {'figures': None, 'shift_phases_s': {}}     # summary.json without a read-back


def _stamp(t):
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimNode(Node):
    """The plant: dog clutch engagement in real time (or faster)."""

    def __init__(self, inputs=ros_args.Inputs((), ())):
        super().__init__('sim_node')
        # the files and -p values checked by the table's messages before rcl's range check
        ros_args.check(inputs, self.get_fully_qualified_name(), DECLARED,
                       self.get_logger().warning)
        for s in DECLARED.values():
            self.declare_parameter(s.name, s.default, ros_args.descriptor(s))
        vals = {s.name: self.get_parameter(s.name).value for s in MODEL}
        self.p = from_values(vals)                       # ParameterError ends start-up
        self.cfg = {name: check_value(name, self.get_parameter(name).value, NODE_SPEC)
                    for name in NODE_SPEC}
        self.sim = Simulator(self.p)
        self.sim.MAX_SAMPLES = self.cfg['tick_work_budget']   # 1e5: a stuck tick ends in < 1 s
        self._fault = None
        self.dt = 1.0 / self.cfg['rate_hz']
        self.pacer = Pacer(self.dt, self.cfg['real_time_factor'],
                           self.cfg['lockstep_timeout'] if self.cfg['lockstep'] else None)
        self.done = Future()
        self._stop_requested = False
        self._closing = False                  # close() has begun
        self._cmd = None                                 # the last valid Command
        self._gate = Gate(self.cfg['lockstep_timeout']) if self.cfg['lockstep'] else None
        self._stats = diagnostics.new_stats(time.monotonic())
        self._reject_log = Throttle(1.0)                 # one line a second
        self._guard = 0
        self.summary = StreamSummary()        # what a replay of the recording will say
        # /clock is not recorded: `ros2 bag play --clock` makes it from the log times
        self._publishes_clock = self.cfg['publish_clock']   # not Node._clock
        self.out = Recorder(self, self.cfg['record'], ifc.STATE + ifc.CHANGES + ifc.REPORTS +
                            (ifc.DIAGNOSTICS,), inputs=ifc.COMMANDS,
                            unrecorded=(ifc.CLOCK,) if self._publishes_clock else ())
        self._law_done = None         # a shift law's phase on its commands: t [s] of 'done'
        self._phase = None            # and the phase its last command answered in
        self._applied = None          # (F, T_s, T_g) last published on applied_inputs
        for t, cb in ((ifc.ACTUATOR_FORCE, self._on_command),
                      (ifc.JOINT_COMMANDS, self._on_joint_command)):
            t.subscription(self, cb)
        self.create_service(Trigger, '~/' + ifc.RESET.name, self._on_reset)
        self.create_service(SetBool, '~/' + ifc.PAUSE.name, self._on_pause)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.paused = self.cfg['start_paused']
        self._js = JointState(name=list(ifc.JOINTS))
        self._clock_msg = ClockMsg()
        self._scalars = [(t, Float64()) for t in (ifc.XI_WRAPPED, ifc.DW, ifc.CONTACT_FORCE,
                                                  ifc.CONTACT_TORQUE, ifc.CONTACT_FORCE_PEAK,
                                                  ifc.CONTACT_TORQUE_PEAK)]
        # the tick's timer is the spin loop's (loop.py); the rest is rclpy's
        self._timer = Ticker(self.pacer.period, time.monotonic(), running=not self.paused)
        self.create_timer(1.0, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._publish_start()
        fifo = _realtime(int(self.cfg['realtime_priority']), self.get_logger())
        self.get_logger().info(
            ('paused (~/pause false starts it), then ' if self.paused else '') +
            f'stepping at {self.cfg["rate_hz"]:g} Hz, real-time factor '
            f'{self.cfg["real_time_factor"]:g}' +
            (f', SCHED_FIFO priority {fifo}' if fifo else '') +
            (', in lockstep with joint_commands' if self._gate else '') +
            (f', recording to {self.out.bag.path}' if self.out.bag else ''))

    # --- parameters and services ---------------------------------------------------------
    def _on_set_parameters(self, params):
        model = {s.name: self.get_parameter(s.name).value for s in MODEL}
        node = {}
        try:
            for prm in params:
                if prm.name in NODE_SPEC:
                    node[prm.name] = check_value(prm.name, prm.value, NODE_SPEC)
                elif prm.name in model:
                    model[prm.name] = prm.value
            from_values(model)
        except ParameterError as e:
            return SetParametersResult(successful=False, reason=str(e))
        self.cfg.update(node)
        if self._gate is not None:
            self._gate.timeout = self.pacer.lockstep_timeout = self.cfg['lockstep_timeout']
        if 'real_time_factor' in node or 'lockstep_timeout' in node:
            self.pacer.rtf = self.cfg['real_time_factor']
            self._timer.period = self.pacer.period
            self._anchor()
        if len(node) < len(params):
            self.get_logger().info('model parameters changed: they apply at the next ~/reset')
        return SetParametersResult(successful=True)

    def _on_reset(self, request, response):
        if self.out.bag is not None:
            # a recording (and its summary.json) holds one engagement, so replay agrees
            response.success = False
            response.message = (f'refused while recording to {self.out.bag.path}: a recording '
                                'holds one engagement; start sim_node again to record another')
            return response
        self.p = from_values({s.name: self.get_parameter(s.name).value for s in MODEL})
        # Simulated time runs on: /clock and the stamps never go back for use_sim_time peers.
        # A tick on, so the restarted state's stamp is new: in lockstep an answer to the last
        # state still on its way is not taken for the restart's.
        t = self.sim.state.t + self.dt
        self.sim = Simulator(self.p, ha.initial_state(self.p)._replace(t=t))
        self.sim.MAX_SAMPLES = self.cfg['tick_work_budget']
        self._guard, self._cmd, self._law_done, self._phase = 0, None, None, None
        self._applied = None
        if self._gate is not None:
            self._gate.reset()                # the restarted state goes out first
        if self._fault:                                  # paused by it: run the new one
            self._fault, self.paused = None, False
            self._timer.reset(time.monotonic())
        self.summary = StreamSummary()
        self._anchor()
        self._publish_start()
        response.success, response.message = True, f'engagement restarted at t = {t:.6f} s'
        return response

    def _on_pause(self, request, response):
        self.paused = request.data
        if self.paused:
            self._timer.cancel()                 # a paused plant costs nothing
        else:
            self._timer.reset(time.monotonic())
        self._anchor()
        if self._gate is not None:
            self._gate.restart(time.monotonic())
            self._lockstep()                 # the first state now, not a timer period later
        response.success, response.message = True, 'paused' if self.paused else 'running'
        return response

    def _on_command(self, msg):
        """actuator_force: not stamped, so it never answers a lockstep tick."""
        self.out.record(ifc.ACTUATOR_FORCE, msg, self.sim.state.t)
        self._accept(lambda held, t: force_command(msg.data, held, t, self.cfg['max_force']))

    def _on_joint_command(self, msg):
        """joint_commands: efforts by joint name; in lockstep its stamp names the tick."""
        st = msg.header.stamp
        self._phases(msg.header)         # also a late answer's: entered at its stamp
        answers = self._gate is None or self._gate.answers(st.sec * 1_000_000_000 + st.nanosec)
        if not answers:                  # a late or repeated answer: not this tick's input
            return
        self.out.record(ifc.JOINT_COMMANDS, msg, self.sim.state.t)
        self._accept(lambda held, t: joint_command(
            msg.name, msg.effort, held, t, self.cfg['max_force'], self.cfg['max_torque']))
        if self._gate is not None:
            self._lockstep()

    def _phases(self, header):
        """
        Publish on shift_phase each phase a command's header names anew, at its stamp.

        A shift law's phases (interface.phase_frame): entered at the tick the command
        answers, so the record is as deterministic as the commands themselves.
        """
        frame = header.frame_id
        if not frame or frame == self._phase:            # no shift law, or its phase goes on
            return
        for name in ifc.phase_names(frame):
            self.out.publish(ifc.SHIFT_PHASE, Header(stamp=header.stamp, frame_id=name),
                             self.sim.state.t)
            self._phase = name
        self._law_done = ifc.seconds(header.stamp) if self._phase == 'done' else math.inf

    def _exit_now(self, s, engaged):
        """
        Whether exit_on_engaged ends the run now: at g10 (``engaged`` in this tick).

        While a shift law runs, engaged one tick after its 'done', so that its last command
        (the reload) is stepped and recorded.
        """
        if not self.cfg['exit_on_engaged'] or s.loc != ha.L4:
            return False
        if self._law_done is None:
            return engaged
        return s.t >= self._law_done + self.dt - 1e-9

    def _accept(self, make):
        """Hold the Command ``make(held, t)`` builds; a refused one is counted and logged."""
        try:
            self._cmd = make(self._cmd or self._idle(), self.sim.state.t)
        except CommandError as e:
            self._stats['rejected'] += 1
            if self._reject_log.allows(time.monotonic()):
                self.get_logger().warning(f'rejected {e}; holding the last valid command' +
                                          self._reject_log.since())

    # --- stepping --------------------------------------------------------------------------
    def _anchor(self):
        now = time.monotonic()
        self.pacer.anchor(now, self._stats['ticks'])
        self._timer.align(now)             # its calls on the pacer's deadlines

    def _command_fresh(self):
        return self._cmd is not None and \
            self.sim.state.t - self._cmd.t <= self.cfg['command_timeout']

    def _idle(self):
        """Return the inputs while no command is fresh: idle_force, the parameters' T_s, T_g."""
        return Command(self.cfg['idle_force'], self.p.T_s, self.p.T_g, -math.inf)

    def _inputs(self):
        return self._cmd if self._command_fresh() else self._idle()

    def request_stop(self, signum=None, frame=None):
        """
        SIGINT/SIGTERM handler: stop after the current tick, never inside one.

        A KeyboardInterrupt can land on any line, also inside the MCAP writer; a second
        signal still stops at once, saying in one line what it leaves of the recording.
        """
        if self._stop_requested:
            print(f'sim_node: second signal: stopping at once{self._left()}', file=sys.stderr,
                  flush=True)
            raise KeyboardInterrupt
        self._stop_requested = True

    def _left(self):
        """Return what a stop now leaves of the recording being finished, as a clause."""
        bag = self.out.bag
        if bag is None or not self._closing:     # before close: it still finishes the file
            return ''
        if os.path.exists(os.path.join(bag.path, 'summary.json')):
            return (f'; {bag.path} is complete, its summary.json without the shift-quality '
                    f'figures (dogclutch replay {bag.path} gives them)')
        return (f'; the recording {bag.path} is left incomplete (no summary.json): dogclutch '
                f'replay {bag.path} reads what it holds, dogclutch bag-repair {bag.path} '
                'completes it')

    def _stopping(self):
        if self._stop_requested and not self.done.done():
            self.done.set_result(True)
        return self.done.done()

    def _on_timer(self):
        if self._stopping() or self.paused:
            return
        rtf = self.cfg['real_time_factor']
        start = time.monotonic()
        if not self.pacer.anchored:          # at the first tick, not during start-up
            self._anchor()
        if self._gate is not None:
            self._lockstep()
        elif rtf > 0:
            due = self.pacer.due(start, self._stats['ticks'])
            diagnostics.paced(self._stats, due, self.sim.state.t)
            for _ in range(due.ticks):
                if self.done.done():                     # t_end reached: not one tick more
                    break
                self._tick()
        else:
            while time.monotonic() - start < 0.005 and not self.done.done():
                self._tick()

    def _lockstep(self):
        """
        Advance one tick if its command is in (or the wait timed out) and the pace allows.

        Called by the timer and on each answering command: as fast as possible the plant
        moves on the command's arrival; in real time never earlier than the wall clock.
        """
        if self._stopping() or self.paused or self._fault:
            return
        now = time.monotonic()
        gate = self._gate
        if gate.awaiting is None:         # the state of tick k goes out before it is answered
            if not self.out.listened(ifc.JOINT_STATES, fresh=True):
                return                    # no controller yet: it would miss tick k
            self._publish_state(self.sim.state, self._inputs())
            gate.published(self._js_ns, now)
            return
        rtf = self.cfg['real_time_factor']
        if rtf > 0 and self.pacer.due(now, self._stats['ticks']).ticks < 1:
            return                        # in real time: never before the wall clock
        if gate.may_advance(now):
            self._tick()
            if not self.done.done() and not self._fault:
                gate.published(self._js_ns, time.monotonic())

    def _tick(self):
        t0, c0 = time.perf_counter(), time.thread_time()
        u = self._inputs()
        if (u.F, u.T_s, u.T_g) != self._applied:         # what holds over this tick
            self._applied = (u.F, u.T_s, u.T_g)
            msg = JointState(name=list(ifc.JOINTS), effort=list(self._applied))
            msg.header.stamp = _stamp(self.sim.state.t)
            self.out.publish(ifc.APPLIED_INPUTS, msg, self.sim.state.t)
        try:
            self.sim.advance(self.dt, u.F, T_s=u.T_s, T_g=u.T_g)
        except ZenoError as e:                           # the state is the one before
            self._fault = str(e)
            self.get_logger().error(f'the model cannot step on: {e}; paused until ~/reset')
            self.paused = True
            self._timer.cancel()
            return
        engaged = False                                  # in this tick, by g10
        for ev in self.sim.step_events:                  # in the order they happened
            if isinstance(ev, StageChange):
                self.out.publish(ifc.STAGE, UInt8(data=ev.stage), ev.t)
            else:
                self._guard = ev.guard
                engaged = engaged or ev.dst == ha.L4
                self._publish_events(ev.dst, ev.t)
        s = self.sim.state
        self._publish_state(s, u)
        st = self._stats
        st['ticks'] += 1
        st['window_ticks'] += 1
        work = time.perf_counter() - t0
        cpu = time.thread_time() - c0                    # the part this thread ran
        st['worst'] = max(st['worst'], work)
        st['worst_cpu'] = max(st['worst_cpu'], cpu)
        if work > self.pacer.budget:
            st['overruns'] += 1                          # the tick's work exceeded its period
            if cpu > self.pacer.budget:                  # in CPU time too: not preempted
                st['cpu_overruns'] += 1
        t_end = self.cfg['t_end']
        if (t_end > 0 and s.t >= t_end - 1e-12) or self._exit_now(s, engaged):
            self.done.set_result(True)

    # --- output ----------------------------------------------------------------------------
    def _publish_start(self):
        """Location, guard and stage of a (re)started engagement (latched topics)."""
        s = self.sim.state
        self._publish_events(s.loc)                      # l4 with start_engaged
        self.out.publish(ifc.STAGE, UInt8(data=ha.stage(s, self.p)), s.t)

    def _publish_events(self, loc, t=None):
        t = self.sim.state.t if t is None else t
        self.out.publish(ifc.LOCATION, UInt8(data=loc), t)
        self.out.publish(ifc.GUARD, UInt8(data=self._guard), t)
        self.summary.location(t, loc)
        self.summary.guard(t, self._guard)

    def _publish_state(self, s, u):
        """State after a tick with the Command ``u`` (its stamp kept for the lockstep gate)."""
        p = self.p
        th_s, w_s, th_g, w_g = ha.sleeve_gear(s, p)
        F_c, T_c, T_s = self.sim.outputs(u.F, u.T_s, u.T_g)
        t = s.t
        js = self._js
        js.header.stamp = _stamp(t)
        self._js_ns = int(round(t * 1e9))
        js.position = [s.x, th_s, th_g]                  # in the order of ifc.JOINTS
        js.velocity = [s.v, w_s, w_g]
        js.effort = [u.F, T_s, -T_s]
        out = self.out
        out.publish(ifc.JOINT_STATES, js, t)
        sim = self.sim
        for (topic, msg), value in zip(self._scalars, (
                ha.wrap(s.xi, p.phi), s.dw, F_c, T_c, sim.step_peak_F, sim.step_peak_T)):
            msg.data = value              # published (and recorded) at once: reused
            out.publish(topic, msg, t)
        self.summary.sample(t, sim.step_peak_F, sim.step_peak_T, s.dw)
        if self._publishes_clock:
            self._clock_msg.clock = js.header.stamp
            out.publish(ifc.CLOCK, self._clock_msg, t)

    def _publish_diagnostics(self):
        if self._stopping():                   # a paused plant has no tick timer
            return
        t0 = time.perf_counter()
        arr = diagnostics.status(
            self._stats, time.monotonic(), name=self.get_fully_qualified_name(),
            state=self.sim.state, paused=self.paused, command_stale=not self._command_fresh(),
            fault=self._fault, bag=self.out.bag, gate=self._gate,
            gc_s=diagnostics.collect_garbage(), started=t0)
        arr.header.stamp = _stamp(self.sim.state.t)
        self.out.publish(ifc.DIAGNOSTICS, arr, self.sim.state.t)

    def close(self):
        """Finish the recording, then let reliable subscribers get the last events."""
        # a signal wants out now: no waiting for acknowledgements
        flush = ifc.LAST if self.context.ok() and not self._stop_requested else ()
        self._closing = True
        if self.out.bag is not None:
            # a first signal, during the finishing too, only asks for the stop under way
            # (request_stop): the second interrupts it, after a normal stop as well
            self.get_logger().info(f'finishing the recording {self.out.bag.path} (a second '
                                   'signal now leaves it incomplete)')
        self.out.close(self.summary.result(), flush, self._replayed)

    def _replayed(self, path):
        """Return the figures and shift phases of the recording as replay reads them."""
        ticks, most = self._stats['ticks'], self.cfg['figures_max_ticks']
        if ticks == 0:                           # stopped before its first tick: no figures
            return NO_FIGURES
        if ticks > most:                         # reading it back would hold up the exit
            self.get_logger().info(
                f'no shift-quality figures in summary.json for {ticks} ticks (more than '
                f'figures_max_ticks = {most}): dogclutch replay {path} gives them')
            return NO_FIGURES
        from . import replay
        try:
            summ = replay.load(path, self.p)[0]
        except (BagError, ParameterError) as e:  # damaged, or not this run's start
            self.get_logger().error(f'no shift-quality figures in summary.json: {e}')
            return NO_FIGURES
        return {k: summ[k] for k in ('figures', 'shift_phases_s')}


def _realtime(priority, log):
    """
    Run the calling (tick) thread at SCHED_FIFO ``priority``; return it, or 0 if none.

    Only this thread: DDS's threads and the bag's writer keep the scheduler they started
    with (``chrt -f`` on the process moves them all).  Refused: one warning, and the node
    ticks on at the normal scheduler.
    """
    if priority == 0:
        return 0
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as e:
        log.warning(f'realtime_priority {priority}: cannot set SCHED_FIFO ({e.strerror}); '
                    'ticking at the normal scheduler (it needs root, CAP_SYS_NICE or an '
                    'rtprio limit: ulimit -r)')
        return 0
    return priority


def spin(node):
    """
    Run the node's callbacks until it is done or asked to stop (loop.py).

    Not ``spin_until_future_complete``: without a timeout it adds a done-callback to the
    future on every executor iteration, a leak of about 15 MB/min at 1 kHz (issue 11).
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        # in lockstep a command moves the plant on; else it only matters at the next tick
        loop.spin(node, executor, node._timer, node._on_timer, node._stopping,
                  wake_on_messages=lambda: node._gate is not None or node.paused)
    finally:
        executor.remove_node(node)
        executor.shutdown()


def main(args=None):
    try:
        inputs = ros_args.inputs(sys.argv if args is None else args)
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except (ParameterError, ros_args.RCLError) as e:
        return ros_args.fail('sim_node', e)
    node = None
    code = 0
    # a signal during start-up stops the node once it exists, so its recording is closed
    early = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: early.append(True))
    try:
        node = SimNode(inputs)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, node.request_stop)
        if early:
            node.request_stop()
        # Automatic collections land mid-tick and cost milliseconds (overruns at 1 kHz);
        # start-up objects are frozen and the young generations are collected once a
        # second from the diagnostics timer instead.
        gc.freeze()
        gc.disable()
        spin(node)
    except (ParameterError, BagError, ParameterException, ros_args.RCLError) as e:
        code = ros_args.fail('sim_node', e)
    except KeyboardInterrupt:                  # before the handler, or a second signal
        pass
    finally:
        if node is not None:
            try:
                node.close()
            except BagError as e:
                print(f'sim_node: error: {e}', file=sys.stderr)
                code = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
