"""``dogclutch replay BAG``: summary, CSV, plot and live playback of a sim_node recording."""
import bisect
import dataclasses
import json
import math
import os
import sys
import time
from typing import NamedTuple

from . import interface as ifc, report
from .bag import BagError
from .bag_read import BagReader, read_messages
from .interface import GEAR, I_AXIAL, I_GEAR, I_SLEEVE, SLEEVE

READ = ifc.STATE + ifc.CHANGES + (ifc.JOINT_COMMANDS,) + ifc.REPORTS   # a summary's parts
REQUIRED = (ifc.JOINT_STATES, ifc.LOCATION, ifc.GUARD)


def load(path, params=None):
    """
    Read a bag: return (summary, rows, reader); the reader says what damage it found.

    The summary holds the shift-quality figures (``figures``, :mod:`.quality`: those that
    need masses and inertias are None without ``params``, the Params the bag was recorded
    with) and the time [s] of each finished phase of a shift law (``shift_phases_s``, from
    shift_phase; empty without one); ``spans`` (the phases, for the plot) is set on the
    reader.  Raise BagError on bad input, and when damage leaves nothing to summarise.
    """
    from . import quality
    from .core import automaton as ha
    from .core.control import announced, phase_times
    bag = BagReader(path)
    summ = report.StreamSummary()

    def figures_from_start(params):
        """Start the figures' stream at ``params``' initial state (None: no file, l1)."""
        return quality.ShiftQuality(params, None if params is None else
                                    quality.sample_of(ha.initial_state(params), params))
    figures = figures_from_start(params)
    events = []          # (t, kind, args) of the figures, fed before the tick they end in
    rows, seen, wrong = [], {}, None
    pending = None
    inputs = RecordedInputs()
    marks = []           # (t [s], name) of the shift law's phases, by their stamps

    def held(t_start):
        """T_s, T_g [N m] over the tick beginning at t_start [s] (the file's, or 0, unsaid)."""
        T_s, T_g = inputs.over(t_start)
        d_s, d_g = (0.0, 0.0) if params is None else (params.T_s, params.T_g)
        return d_s if T_s is None else T_s, d_g if T_g is None else T_g

    def flush(p):
        js = p['js']
        th = list(js.position) + [0.0] * 3
        w = list(js.velocity) + [0.0] * 3
        F = list(js.effort)[I_AXIAL] if js.effort else 0.0
        x, v = th[I_AXIAL], w[I_AXIAL]
        th_s, w_s, th_g, w_g = th[I_SLEEVE], w[I_SLEEVE], th[I_GEAR], w[I_GEAR]
        rows.append((p['t'], x, v, th_s, w_s, th_g, w_g, p.get(ifc.XI_WRAPPED, 0.0),
                     p.get(ifc.DW, 0.0), F,
                     p.get(ifc.CONTACT_FORCE, 0.0), p.get(ifc.CONTACT_TORQUE, 0.0),
                     state[ifc.LOCATION], state[ifc.GUARD], state[ifc.STAGE],
                     p.get(ifc.CONTACT_FORCE_PEAK, 0.0), p.get(ifc.CONTACT_TORQUE_PEAK, 0.0)))
        # the jumps up to this tick first: the location read so far may be a later one's
        while events and events[0][0] <= p['t']:
            t, kind, args = events.pop(0)
            getattr(figures, kind)(t, *args)
        E = None if params is None else quality.kinetic(params, x, v, th_s, w_s, th_g, w_g)
        t_prev = figures.last_t                # the tick ending at p['t'] began there
        figures.step(quality.Sample(p['t'], x, v, th_s, w_s, th_g, w_g,
                                    p.get(ifc.DW, 0.0), figures.loc, E), F, *held(t_prev))
        if p['t'] > t_prev:
            figures.peak(t_prev, p['t'], p.get(ifc.CONTACT_FORCE_PEAK, 0.0),
                         p.get(ifc.CONTACT_TORQUE_PEAK, 0.0))
    state = {ifc.LOCATION: 1, ifc.GUARD: 0, ifc.STAGE: 1}
    for topic, typ, t_ns, msg in bag.messages():
        key = ifc.recorded(topic)          # recorded in a namespace: by its last part
        if key not in READ:
            continue
        if typ != key.type_name:
            wrong = wrong or f'topic {topic} has type {typ}, expected {key.type_name}'
            continue
        if key == ifc.LOCATION and key not in seen and not rows and msg.data == ha.L4 and \
                not (params is not None and params.start_engaged):
            # the plant announced an engaged start (dogclutch demo's full_shift adds it)
            if params is None:
                figures = quality.ShiftQuality(None, engaged=True)
            else:
                params = start_of(params, msg.data)
                figures = figures_from_start(params)
        seen[key] = True
        t = t_ns * 1e-9
        if key in state:
            if pending is not None and t > pending['t'] + 1e-12:
                # a jump within the next tick: the pending tick's row is still before it
                flush(pending)
                pending = None
            state[key] = msg.data
        if key == ifc.LOCATION:
            summ.location(t, msg.data)
        elif key == ifc.GUARD:
            n = len(summ.trans)
            summ.guard(t, msg.data)
            if len(summ.trans) > n:            # a jump: the figures take it at its time
                tr = summ.trans[-1]
                events.append((tr['t'], 'transition', (tr['from'], tr['to'], tr['guard'])))
        elif key == ifc.STAGE:
            events.append((round(t * 1e9) * 1e-9, 'stage', (msg.data,)))
        elif key in (ifc.APPLIED_INPUTS, ifc.JOINT_COMMANDS):
            inputs.take(key, t, msg)
        elif key == ifc.SHIFT_PHASE:
            marks.append((ifc.seconds(msg.stamp), msg.frame_id))
        elif key == ifc.JOINT_STATES:
            if pending is not None:
                flush(pending)
            elif params is not None and not rows:
                _check_start(msg, t, params, path, *held(0.0))   # its first tick's
            pending = {'t': t, 'js': msg}
            summ.sample(t)
        else:
            if pending is not None and abs(pending['t'] - t) < 1e-12:
                pending[key] = msg.data
            summ.sample(t, F_c=msg.data if key == ifc.CONTACT_FORCE_PEAK else None,
                        T_c=msg.data if key == ifc.CONTACT_TORQUE_PEAK else None,
                        dw=msg.data if key == ifc.DW else None)
    if pending is not None:
        flush(pending)
    for t, kind, args in events:                  # after the last tick (a cut-short bag)
        getattr(figures, kind)(t, *args)
    missing = ['/' + t.name for t in REQUIRED if t not in seen]
    damage = f' ({bag.describe()})' if bag.damage else ''
    if wrong:
        raise BagError(wrong + damage)
    if missing == ['/' + ifc.JOINT_STATES.name] and not bag.damage:
        # sim_node's start (location, guard) but no tick: stopped paused or in start-up;
        # no figures, as the summary.json sim_node wrote says
        return {**summ.result(), 'figures': None, 'shift_phases_s': {}}, rows, bag
    if missing:
        if damage:
            raise BagError(f'{bag.describe()}: no {", ".join(missing)} messages could be read')
        raise BagError(f'{path} has no {", ".join(missing)} messages: not a sim_node '
                       f'recording ({bag.count} messages read)')
    bag.spans = figures.spans
    return {**summ.result(), 'figures': figures.result(),
            'shift_phases_s': phase_times(announced(marks))}, rows, bag


def _check_start(js, t, p, path, T_s, T_g, name=None):
    """
    Refuse a parameter file (``name``) whose initial conditions are not the recording's.

    The recording's first state is at ``t`` [s]: 0 in lockstep, else after the first tick,
    which the file's initial state is stepped over with the recorded force and the torques
    held then.  The figures that need the file (impulses, energy) would be of another run,
    and a force history replayed from it another engagement.
    """
    from . import quality
    from .core import Simulator
    from .core.params import ParameterError, RPM
    if min(len(js.position), len(js.velocity)) <= max(I_AXIAL, I_SLEEVE, I_GEAR):
        raise BagError(f'{path}: {ifc.JOINT_STATES.name} at {t:g} s lacks the positions or '
                       'velocities of the sleeve and gear: its start cannot be checked '
                       'against the parameter file')
    sim = Simulator(p)
    if t > 0.0:
        sim.advance(t, js.effort[I_AXIAL] if js.effort else p.F_act, T_s=T_s, T_g=T_g)
    s0 = quality.sample_of(sim.state, p)
    x, v = js.position[I_AXIAL], js.velocity[I_AXIAL]
    w_s, w_g = js.velocity[I_SLEEVE], js.velocity[I_GEAR]
    # loose enough for a command's timing in the first tick, far below a wrong file's
    if abs(x - s0.x) > 1e-6 or abs(v - s0.v) > 1e-4 or abs(w_s - s0.omega_s) > 1e-3 or \
            abs(w_g - s0.omega_g) > 1e-3:
        def start(x, w_s, w_g):
            return (f'x_s = {x * 1e3:.4g} mm, sleeve {w_s / RPM:.4g} rpm, gear '
                    f'{w_g / RPM:.4g} rpm')
        given = '--params' if name is None else f'--params {name}'
        raise ParameterError(f'{given} does not match {path}: at {t:g} s it is at '
                             f'{start(x, w_s, w_g)}; the file gives '
                             f'{start(s0.x, s0.omega_s, s0.omega_g)}')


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
    def span(x):                          # an open end: unknown, not a length
        t0, t1 = (None if t is None else f'{t * 1e-9:.4f} s' for t in (x.t_start_ns, x.t_end_ns))
        return (f'{t0} to {t1}' if t0 and t1 else f'after {t0}' if t0 else
                f'before {t1}' if t1 else 'all')
    lost = ', '.join(span(x) for x in bag.lost)
    print(f'dogclutch: warning: {bag.describe()}' + (f'; messages lost: {lost}' if lost else '')
          + '; the summary covers what could be read', file=sys.stderr)


class Forces(NamedTuple):
    """A recorded input history (:func:`force_history`) and the Params it replays from."""

    ticks: list          # [(t_start [s], t_stop [s], F [N], T_s [N m], T_g [N m])]
    p: object            # Params as the recording started (None: none given)


def start_of(p, location):
    """
    Return Params ``p`` as a recording whose first location is ``location`` started.

    Engaged (``start_engaged``) where its plant announced l4: dogclutch demo's full_shift
    starts a file that does not set it engaged.
    """
    from .core import automaton as ha
    if location == ha.L4 and not p.start_engaged:
        return dataclasses.replace(p, start_engaged=True)
    return p


def force_history(path, p=None, name=None):
    """
    Return the :class:`Forces`: the inputs applied in each recorded tick.

    F as joint_states gives it, the torques as :class:`RecordedInputs` gives them (the ones
    replay's figures take; None: the parameters').  A recording from before applied_inputs
    whose commands name a shaft torque (0 included) is refused: what its plant held is not
    in it.  With the Params ``p`` (of the file ``name``) the history will be replayed from,
    taken as the recording started (:func:`start_of`), a sim_node recording of other
    initial conditions is refused as replay refuses it: the same forces from another start
    are another engagement.  A rig's bag (no location) is measured, not a plant's exact
    state, and replays on the file as given.
    """
    out, t_prev, inputs, first, loc = [], 0.0, RecordedInputs(), None, None
    bag = BagReader(path)
    for topic, _, t_ns, msg in bag.messages():
        t, which = t_ns * 1e-9, ifc.recorded(topic)
        if which == ifc.JOINT_STATES and first is None:
            first = (msg, t)
        elif which == ifc.LOCATION and loc is None and first is None:
            loc = msg.data
        # a lockstep recording starts with the state at t = 0, the end of no tick
        if which == ifc.JOINT_STATES and msg.effort and t > t_prev:
            out.append((t_prev, t, msg.effort[ifc.I_AXIAL]))
            t_prev = t
        else:
            inputs.take(which, t, msg)
    if bag.damage:
        raise BagError(f'{bag.describe()}; a force history must be complete')
    if not out:
        raise BagError(f'{path} has no /joint_states messages with an applied force')
    if inputs.commanded and not inputs.applied:
        raise BagError(f'{path} commands shaft torques ({SLEEVE}/{GEAR} efforts '
                       'in joint_commands) but has no applied_inputs (recorded before sim_node '
                       'published them): what its plant held after max_torque and '
                       'command_timeout is not in it, so its torques cannot be replayed')
    if p is not None and loc is not None:
        p = start_of(p, loc)
        T_s, T_g = inputs.over(0.0)
        _check_start(*first, p, path, p.T_s if T_s is None else T_s,
                     p.T_g if T_g is None else T_g, name)
    return Forces([(t0, t1, F, *inputs.over(t0)) for t0, t1, F in out], p)


STAMP_TOL = 1e-9     # [s] a stamp's and a log time's rounding to whole nanoseconds


def held_index(times, t_start):
    """
    Index into ``times`` [s] (in order) of the input held over the tick from ``t_start`` [s].

    An input recorded at t holds over the ticks that begin at t or later (within
    :data:`STAMP_TOL`): the last one at or before the tick's start; -1 before the first.
    """
    return bisect.bisect_right(times, t_start + STAMP_TOL) - 1


class RecordedInputs:
    """
    The shaft torques T_s, T_g [N m] a recording's plant held, tick by tick.

    The one reader of them for replay (its figures), ``simulate --force-from`` and
    ``dogclutch fit`` (:func:`.rig.load`), so they never take different torques from one
    bag.  From applied_inputs: what the plant held over the tick that begins at the stamp.
    A recording from before that topic (or a rig's) has only the commands, taken by the rule
    its plant applied them (recorded at the plant's time when taken, so held from the tick
    beginning then; names it did not know ignored, a non-finite torque refused); its
    max_torque refusals and command_timeout are not in the bag: ``commanded`` says whether
    such a recording commands a shaft torque at all.
    """

    def __init__(self):
        self._t = []             # [s] where the held torques change, in order
        self._T = []             # (T_s, T_g) [N m] from there on; None: the parameters'
        self.applied = False     # read from applied_inputs
        self.commanded = False   # joint_commands (before applied_inputs) name T_s or T_g

    def take(self, which, t, msg):
        """Take ``msg`` of topic ``which`` recorded at ``t`` [s]; other topics' are ignored."""
        if which == ifc.APPLIED_INPUTS:
            if not self.applied:         # the plant's own record: the commands give way
                self._t, self._T, self.applied = [], [], True
            self._change(ifc.seconds(msg.header.stamp), msg.effort[I_SLEEVE],
                         msg.effort[I_GEAR])
        elif which == ifc.JOINT_COMMANDS and not self.applied:
            named = dict(zip(msg.name, msg.effort))
            if SLEEVE not in named and GEAR not in named:
                return
            self.commanded = True        # an effort of 0 too: a command, not the parameters'
            T_s, T_g = self._T[-1] if self._T else (None, None)
            T_s, T_g = named.get(SLEEVE, T_s), named.get(GEAR, T_g)
            if all(T is None or math.isfinite(T) for T in (T_s, T_g)):
                self._change(t, T_s, T_g)

    def _change(self, t, T_s, T_g):
        self._t.append(t)
        self._T.append((T_s, T_g))

    def over(self, t_start):
        """Return (T_s, T_g) [N m] held over the tick from ``t_start`` [s] on; None: unsaid."""
        i = held_index(self._t, t_start)
        return self._T[i] if i >= 0 else (None, None)


def publish(path, rate, delay=2.0):
    """
    Play the recorded topics back on ROS with their recorded timing, and /clock.

    All publishers exist before playback starts, which waits (up to ``delay`` seconds) for a
    first subscriber and until all subscribers seen on the graph are matched, so listeners
    started first get everything; with nobody listening it starts after ``delay``.
    """
    import rclpy
    from rosgraph_msgs.msg import Clock

    from .recorder import wait_acked
    from .sim_node import _stamp
    msgs = sorted(read_messages(path, raw=True), key=lambda m: m[2])
    rclpy.init()
    node = rclpy.create_node('dogclutch_replay')
    pubs = {}
    clock = ifc.CLOCK.publisher(node)
    t_clock = None
    for topic, typ, _, _ in msgs:
        if topic not in pubs:
            known = ifc.recorded(topic)
            qos = known.qos if known else ifc.SAMPLES            # as sim_node offered it
            pubs[topic] = ifc.Topic(topic, typ, qos).publisher(node)
    everyone = list(pubs.items()) + [(ifc.CLOCK.name, clock)]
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
        wait_acked([pub for last in ifc.LAST for topic, pub in everyone
                    if ifc.recorded(topic) == last])
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _no_steps_line(args, name):
    """Return the line for a recording with no steps, naming the outputs it cannot make."""
    skipped = [what for what, asked in (('plot', args.plot), ('figures CSV', args.figures_csv),
                                        ('playback', args.publish)) if asked]
    return (f'{name}: a sim_node recording with no '
            'steps (stopped before its first tick: while paused, or in start-up)' +
            (f'; no {", ".join(skipped)}' if skipped else ''))


def _outputs(args, summ, rows, bag, p):
    """
    Write the files asked for and print the summary.

    A recording with no steps writes the CSV's header only, and its summary is the JSON or
    :func:`_no_steps_line`.
    """
    from .core.params import from_values
    if args.csv:
        report.write_csv(args.csv, rows)
    if rows and args.figures_csv:
        report.write_figures_csv(args.figures_csv, summ['figures'])
    if rows and args.plot:
        report.write_plot(args.plot, rows, p or from_values({}),
                          title=os.path.basename(args.bag), spans=bag.spans)
    out = report.summary_stream(args)
    if args.json:
        print(json.dumps({**summ, **integrity(bag)}), file=out)
    else:
        name = os.path.basename(os.path.normpath(args.bag))
        print(report.human(summ, name) if rows else _no_steps_line(args, name), file=out)
        report.print_written(args, out, header_only=not rows)
    sys.stdout.flush()


def main(args):
    """Run ``dogclutch replay``; return the exit code (1: the bag is damaged, see README)."""
    from .core.params import from_values, load_file
    p = from_values(load_file(args.params)) if args.params else None
    summ, rows, bag = load(args.bag, p)
    closed = None        # a reader (| head) gone from stdout: the warning comes first
    try:
        _outputs(args, summ, rows, bag, p)
    except BrokenPipeError as e:     # not another error: that is the one line
        closed = e
    if bag.damage:
        warn(bag)
    if closed is not None:
        raise closed
    if args.publish and rows:
        publish(args.bag, args.rate, args.delay)
    return 1 if bag.damage else 0
