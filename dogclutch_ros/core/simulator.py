"""
Advances the automaton exactly: every guard crossing is taken at its own time.

:meth:`Simulator.advance` is the one entry point: the node's timer calls it with 1/rate_hz,
the offline run with whatever span it likes; the result does not depend on the span.
"""
from dataclasses import dataclass, field
import math
from typing import NamedTuple

from . import automaton as ha
from . import bevel, bevel_friction, taper
from .automaton import L2, L3, L4, SLOT_CHANNEL
from .channel import Budget, Channel, combine, Fast, unrisen, WORK_BUDGET, ZenoError


def turn(w):
    """
    Return witness ``w`` turned over (``-g``): its event is then g falling through zero.

    A jump that changes nothing leaves the state, and so the witness, as they were; where
    the automaton's orientation of it (REVERSE: by the net force's rate, computed from the
    compression where the channel has its rounding) and the channel's start rule disagree
    at the rounding, it fired again at once, without end (3,000 events in l3 at one
    instant, a knife-edge fuzz).  It has crossed: what is left to watch is its return.
    Only the search sees it turned: where it fires, its jump is given the witness itself.
    """
    return ha.Witness(-w.a, -w.b, -w.c, w.tag)


@dataclass(frozen=True)
class Transition:
    """
    A discrete jump: time [s], source and target location, guard number (Table 2).

    ``state`` is the hybrid state right after the jump.
    """

    t: float
    src: int
    dst: int
    guard: int
    state: object = None


class StageChange(NamedTuple):
    """The positional stage (1-4) changed at time t [s]."""

    t: float
    stage: int


@dataclass
class Tally:
    """What a run did so far: impacts, peaks, time per location (for summaries)."""

    face_impacts: int = 0
    side_impacts: int = 0
    bevel_impacts: int = 0              # bevel hits (g12, chamfered tips)
    peak_face_force: float = 0.0        # N
    peak_side_torque: float = 0.0       # N m
    time_in: dict = field(default_factory=lambda: {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0})


OUTCOMES = ('engaged', 'blocked', 'not_engaged')


def outcome_of(loc, dw):
    """One of OUTCOMES for the location and mismatch dw [rad/s] a run ended with."""
    if loc == L4:
        return OUTCOMES[0]
    return OUTCOMES[1] if ha.blocked(loc, dw) else OUTCOMES[2]


def pressed_through(s, ax, rel, T, p, peak):
    """
    Raise ZenoError if the contact of ``s`` is pressed past what the model builds in [0, T] [s].

    ``ax``, ``rel`` are the segment's Channels (automaton.channels), ``peak`` the contact
    law's peak over it (face force [N], side torque [N m]).  Two contacts have a depth the
    model builds nothing past, each too soft for its load to get there with real stiffness:
    the face of l2 pressed ``h_t`` deep (l2 arms no end stop, decision 5: the teeth would
    pass through each other), and on chamfered tips the flank of l3 pressed ``h_t / rho``
    (bevel.span) deep while the front stop presses (l3's switching lines wait for the
    stop's release, decision 11: the face or the other corner could be nearer there).  The
    step cannot go on.  The deepest point is inside the segment (rate 0) or at its end
    moving in, where the law is at least its spring's, so a peak below the spring's at that
    depth with the start short of it rules the search out.
    """
    face = s.loc == L2 and s.ax_on
    if face:
        ch, q0, a, at, deep, stiff = ax, s.x, 1.0, p.x0, p.h_t, p.k
    elif s.loc == L3 and s.ax_on and s.x >= p.x0 and bevel.chamfered(p):
        ch, q0, a, at, deep, stiff = rel, s.xi, s.side, s.xi_c0, bevel.span(p) / p.r, p.k_t
    else:
        return
    c = a * at + deep
    if peak < stiff * deep and a * q0 < c:       # every pressed segment: no message built
        return
    if ch.max_of(a, 0.0, c, T) < 0.0:
        return
    if face:
        raise ZenoError(f"the face contact is pressed h_t = {p.h_t:g} m deep: 'k' = {p.k:g} "
                        'N/m is too soft for the force (the teeth would pass through each '
                        'other)')
    raise ZenoError(f'the side contact is pressed h_t / rho = {bevel.span(p):g} m deep while '
                    f"the front stop presses: 'k_t' = {p.k_t:g} N m/rad is too soft for the "
                    "torque (its switches to the face and the other corner's features wait "
                    "for the stop's release)")


class Simulator:
    """Owns a hybrid state and steps it with the actuator force held constant per call."""

    MAX_EVENTS = 100000
    MAX_SAMPLES = WORK_BUDGET    # witness samples one advance may take (a work budget)

    def __init__(self, params, state=None):
        self.p = params
        self._osc = ha.oscillators(params)
        # chamfered tips: the pressed bevel's oscillators (bevel_friction.py), by how it moves,
        # and its line witnesses (bevel.py)
        self._osc_b = bevel_friction.oscillators(params) if bevel.chamfered(params) else None
        # tapered flanks in free flight and side contacts: the l6 incline's (taper.py)
        self._inc_t = taper.incline(params) if taper.sides(params) else None
        self._osc_t = (None if self._inc_t is None else
                       bevel_friction.oscillators(params, self._inc_t))
        self._lines = (bevel.lines if self._osc_b is not None else
                       taper.lines if self._inc_t is not None else None)
        self.state = state if state is not None else ha.initial_state(params)
        self.tally = Tally()
        if self._osc_b is not None:
            self.tally.time_in[bevel.L5] = 0.0
        if self._inc_t is not None:
            self.tally.time_in[taper.L6] = self.tally.time_in[taper.L7] = 0.0
        self._stage = ha.stage(self.state, params)
        # Of the last advance: its Transitions and StageChanges in the order they happened,
        # and the exact peaks of F_c [N] and |T_c| [N m] (contacts last 0.1 ms, so samples
        # at the step ends would miss them).
        self.step_events = []
        self.step_peak_F = self.step_peak_T = 0.0
        self.u = ha.inputs(params, params.F_act, params.T_s, params.T_g)   # the last advance's

    def reset(self, params=None):
        """Restart from the initial conditions (of new params if given)."""
        self.__init__(params or self.p)

    @property
    def blocked(self):
        """Resting on a face (at rest) with the mismatch stuck at zero, no torque to move it."""
        s, u = self.state, self.u
        return bool(ha.blocked(s.loc, s.dw, u.a_rel) and ha.at_rest(s, self.p, u))

    def advance(self, dt, F_act, stop_when_done=False, T_s=0.0, T_g=0.0):
        """
        Advance by ``dt`` [s] with the inputs held.

        ``F_act`` [N] is the actuator force, ``T_s`` (sleeve side) and ``T_g`` (gear side)
        [N m] the shaft torques.  Returns the transitions taken inside the step, each at its
        own time.  With ``stop_when_done`` the step ends early at engagement or when blocked
        for good.  A step that would take more than ``MAX_EVENTS`` events or
        ``MAX_SAMPLES`` witness samples raises :class:`ZenoError` and leaves the state as it
        was.
        """
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f'step dt = {dt!r} s must be finite and >= 0')
        for name, val, unit in (('actuator force F_act', F_act, 'N'),
                                ('sleeve torque T_s', T_s, 'N m'),
                                ('gear torque T_g', T_g, 'N m')):
            if not math.isfinite(val):
                raise ValueError(f'{name} = {val!r} {unit} is not finite')
        u = self.u = ha.inputs(self.p, F_act, T_s, T_g)
        self._budget = Budget(self.MAX_SAMPLES)
        self.step_events = []
        self.step_peak_F = self.step_peak_T = 0.0
        start = ha.settle(self.state, self.p, u)
        ahead = []
        if start.loc != self.state.loc:
            # the step's inputs let the hold at a tapered flank's root go (taper.settle, l7
            # -> l3): a transition like any other, so the location stream and the tallies
            # by transitions see it
            ahead = [Transition(start.t, self.state.loc, start.loc, taper.G15, start)]
            self.step_events.append(ahead[0])
        try:
            s, out = self._events(start, u, self.state.t + dt, stop_when_done)
            out = ahead + out
        except ZenoError as e:               # the step cannot finish: the state stays
            raise ZenoError(f'{e} within one step of {dt:g} s at t = {self.state.t:.9f} s '
                            f'(location l{self.state.loc})') from None
        self.state = s
        return out

    def _events(self, s, u, t_end, stop_when_done):
        """Take every event up to t_end [s]: ``(state at the end, transitions)``."""
        p, tally, events = self.p, self.tally, self.step_events
        a_rel, a_c = u.a_rel, u.a_c
        out = []
        turned = None
        for _ in range(self.MAX_EVENTS):
            T = t_end - s.t
            ax, rel, rides = self._channels(s, u)
            ws = ha.witnesses(s, p, u)
            if turned is not None and ws[turned[0]] == turned[1]:
                k = turned[0]
                ws = ws[:k] + (turn(ws[k]),) + ws[k + 1:]
            else:
                turned = None
            ws_ax = [w for ch, w in zip(SLOT_CHANNEL, ws) if w.tag and ch == 0]
            ws_rel = [w for ch, w in zip(SLOT_CHANNEL, ws) if w.tag and ch == 1]
            if rides:
                # flank friction: the flank's events (its release, the net axial force
                # changing sign) end the span where every axial witness is monotone
                h_rel = rel.first_event(ws_rel, T)
                h_ax = ax.first_event(ws_ax, T if h_rel.t is None else h_rel.t, True)
            else:
                h_ax = ax.first_event(ws_ax, T)
                h_rel = rel.first_event(ws_rel, T if h_ax.t is None else h_ax.t)
            # a tie goes to the axial event, unless that one was searched to the flank's
            # and is unrisen there: nudged to the end of its span still below zero
            first = h_rel if h_rel.t is not None and (
                h_ax.t is None or h_rel.t < h_ax.t
                or (rides and unrisen(h_ax.t, h_rel.t, h_ax.g))) else h_ax
            if self._lines is not None:
                first = self._line_event(s, u, ax, rel, T, first)
            hit = first.w
            t_ev = T if first.t is None else first.t
            if hit is not None and unrisen(t_ev, T, first.g):
                hit = None
            self._account(s, ax, rel, t_ev)
            x, v = ax.at(t_ev)
            xi, dw = rel.at(t_ev)
            s = ha.moved(s, s.t + t_ev if hit is not None else t_end, x, v, xi, dw,
                         s.th_c + t_ev * (s.w_c + 0.5 * a_c * t_ev), s.w_c + a_c * t_ev)
            if hit is None:
                return s, out
            src, before = s.loc, s
            fired = hit
            if turned is not None and hit is ws[turned[0]]:
                hit = turned[1]                      # its jump is the witness's own
            s, guard = ha.jump(s, hit, p, u)
            if not guard and s == before and t_ev == T:
                # at the step's end a jump that changes nothing (a stage boundary met
                # exactly there, its witness at 0) would fire again at once: the next
                # step takes it, past its root (docs/model.md, event rules)
                return s._replace(t=t_end), out
            # inside the step such a jump (REVERSE, the net axial force at 0 under flank
            # friction) has crossed its witness: where the automaton arms it again as it
            # was, it is watched from its other side (turn)
            turned = None
            if not guard and s == before:         # rare: the slot is looked up only here
                k = next((k for k, w in enumerate(ws) if w is fired), None)
                turned = None if k is None else (k, hit)
            if guard:
                out.append(Transition(s.t, src, s.loc, guard, s))
                events.append(out[-1])
                hits = ha.impacts(src, s.loc, guard)
                tally.face_impacts += hits.face
                tally.side_impacts += hits.side
                tally.bevel_impacts += hits.bevel
            st = ha.stage(s, p)
            if st != self._stage:
                self._stage = st
                events.append(StageChange(s.t, st))
            if stop_when_done and (s.loc == L4 or (ha.blocked(s.loc, s.dw, a_rel)
                                                   and ha.at_rest(s, p, u))):
                return s, out
        raise ZenoError(f'more than {self.MAX_EVENTS} events')

    def _line_event(self, s, u, ax, rel, T, first):
        """Return the earliest of ``first`` and the line witnesses (bevel.lines, taper.lines)."""
        for ln in self._lines(s, self.p, u):
            lim = T if first.t is None else first.t
            h = combine(ln.cx, ax, ln.cxi, rel).first_event([ln.w], lim)
            if h.t is not None and (first.t is None or h.t < first.t):
                first = h
        return first

    def _channels(self, s, u):
        """
        Return the automaton's two channels from ``s`` (automaton.channels) as Channels.

        And whether the axial one rides on the flank's transient (flank friction).
        """
        ax, rel = ha.channels(s, self.p, u)
        osc = (self._osc_b[bevel_friction.mode(s, self.p)] if s.loc == bevel.L5 else
               self._osc_t[taper.mode(s, self.p)] if s.loc == taper.L6 else self._osc[0])
        fast = Fast(ax.e0, ax.ed0, *osc) if ax.kappa else None
        flank = Fast(rel.f0, rel.fd0, *self._osc[1]) if rel.kappa_fl else None
        b = self._budget
        if rel.kappa_fl:
            rel_ch = Channel(rel.p0, rel.p1, rel.p2, rel.kappa_fl, flank, b)
        else:
            rel_ch = Channel(rel.p0, rel.p1, rel.p2, rel.kappa_ax,
                             fast if rel.kappa_ax else None, b)
        if ax.kappa_fl:
            return Channel(ax.p0, ax.p1, ax.p2, ax.kappa_fl, flank, b), rel_ch, True
        return Channel(ax.p0, ax.p1, ax.p2, ax.kappa, fast, b), rel_ch, False

    def _account(self, s, ax, rel, T):
        """Time in location and exact peaks of F_c and T_c over a segment of length T."""
        p, tally = self.p, self.tally
        tally.time_in[s.loc] += T
        if s.loc == L2 and s.ax_on:
            f = ax.max_of(*ha.spring_law(p, p.x0), T)
            pressed_through(s, ax, rel, T, p, f)
            tally.peak_face_force = max(tally.peak_face_force, f)
            self.step_peak_F = max(self.step_peak_F, f)
        elif (s.loc == L3 or s.loc == taper.L7) and s.rel_on:
            tq = rel.max_of(*ha.flank_law(p, s.xi_c0, s.side), T)
            pressed_through(s, ax, rel, T, p, tq)
            tally.peak_side_torque = max(tally.peak_side_torque, tq)
            self.step_peak_T = max(self.step_peak_T, tq)
        elif s.loc == bevel.L5 and s.ax_on:
            f, tq = self._incline_peaks(s, ax, rel, T, None, None)
            tally.peak_face_force = max(tally.peak_face_force, f)
            tally.peak_side_torque = max(tally.peak_side_torque, tq)
            self.step_peak_F = max(self.step_peak_F, f)
            self.step_peak_T = max(self.step_peak_T, tq)
        elif s.loc == taper.L6 and s.rel_on:
            _, tq = self._incline_peaks(s, ax, rel, T, self._inc_t, taper.mode(s, p) == 0)
            tally.peak_side_torque = max(tally.peak_side_torque, tq)
            self.step_peak_T = max(self.step_peak_T, tq)

    def _incline_peaks(self, s, ax, rel, T, inc, stuck):
        """
        Exact peaks over [0, T] of a pressed incline's axial force [N] and torque [N m].

        A bevel (``inc`` None) or a tapered flank: both are affine in its normal force N
        (bevel_friction.load), whose largest and, with friction, least value bound them.
        """
        p = self.p
        cx, cxi, law = bevel.force_law(p, s.side, s.xi_c0, inc)
        nq = combine(cx, ax, cxi, rel)
        Ns = [nq.max_of(*law, T)]
        fx0, fx1, tq0, tq1 = bevel_friction.load(s, p, self.u, stuck, inc)
        if p.mu_flank > 0.0:                # affine in N: its least value may be the peak
            Ns.append(-nq.max_of(*(-c for c in law), T))
        return max(fx0 + fx1 * N for N in Ns), max(abs(tq0 + tq1 * N) for N in Ns)

    def outputs(self, F_act, T_s=0.0, T_g=0.0):
        """Return ``(F_c, T_c, T_s)`` acting now (see automaton.contact_outputs)."""
        return ha.contact_outputs(self.state, self.p, ha.inputs(self.p, F_act, T_s, T_g))

    def run(self, t_end, F_act=None, until_done=True):
        """Advance to ``t_end`` [s] in one go with the parameters' F_act, T_s, T_g held."""
        p = self.p
        F = p.F_act if F_act is None else F_act
        return self.advance(max(0.0, t_end - self.state.t), F, stop_when_done=until_done,
                            T_s=p.T_s, T_g=p.T_g)

    def outcome(self):
        """One of OUTCOMES: 'engaged', 'blocked' or 'not_engaged'."""
        return outcome_of(self.state.loc, self.state.dw)
