"""
Shift-quality figures of one engagement, computed in one place from a stream of samples.

:class:`ShiftQuality` takes, in time order, the jumps of the automaton (``transition``), the
positional stage changes (``stage``), the exact contact peaks over a span (``peak``) and the
state at the end of each step with the inputs held over it (``step``).  ``dogclutch
simulate`` feeds it from the exact simulator (every segment between two events, the state
right after every jump: :func:`advance`), ``dogclutch replay`` from a sim_node recording
(the state at each tick, the jumps at their own times without their state).  The figures,
SI units (keys of :data:`FIELDS` and :data:`LISTS`):

- ``t_<phase>_s`` [s], time per phase; the phases split the run by location and stage:
  ``travel`` l1 with x_s < x0 (towards the face, or back from it); ``face`` l2 (the face
  impact and the rest on the face until the gap comes); ``overlap`` l1 with x_s >= x0 before
  any flank is met since the sleeve last passed x0; ``rattle`` l3 (on back-tapered flanks
  also l6 and l7, decision 10), and l1 with x_s >= x0 once a flank was met (the flights
  between side impacts); ``engaged`` l4.
- ``face_impacts``, ``side_impacts``, ``bevel_impacts``: jumps into l2 (g1, printed g9),
  into l3 from l1 or l2 (g2-g5) and onto a bevel from free flight (g12, l1 -> l5, chamfered
  tips), as ``automaton.impacts`` counts them.
- ``face_impulses_Ns`` [N s], one per face impact: the momentum the face takes from the
  sleeve's axial motion during the stay in l2 the impact starts, ``m (v_in - v_out)`` at the
  jumps into and out of l2 (or the run's end).  Only F_act and F_c act axially in l2, so
  this is exactly ``int (F_c - F_act) dt`` over the stay: the contact force's impulse less
  the actuator's (the static F_act of a sleeve resting on the face is no impact).
- ``side_impulses_Nms`` [N m s], one per side impact: ``J_red |dw_in - dw_out|`` over the
  stay in l3 (a tapered flank's: l6, and across its root, g15, l3 and l7), exactly
  ``|int (T_c - J_red a_rel) dt|`` (the flank torque's angular impulse less the shaft
  torques' share, ``J_red dw' = J_red a_rel - T_c``, Eq. 21, 23-24).  The g10 jump that
  ends a stay sets dw to 0: the impulse that locks the teeth is counted.
- ``bevel_impulses_Nms`` [N m s], one per bevel hit: ``J_red |dw_in - dw_out|`` over the
  stay in l5 (to the jump off the bevel, or onto its face or flank, g13, g14): the mismatch
  the bevel's tangential part took out.
- ``face_impulse_sum_Ns``, ``side_impulse_sum_Nms``, ``bevel_impulse_sum_Nms``: their sums.
- ``peak_face_force_later_N`` [N], ``peak_side_torque_later_Nm`` [N m]: the largest F_c
  of the second and later face impacts' stays, the largest |T_c| of the second and later
  side impacts' (0 without a second impact).
- ``energy_dissipated_J`` [J]: the work of F_act, T_s and T_g less the gain of stored
  mechanical energy (``automaton.energy``: kinetic and springs) over the run: what the
  dampers, the face friction, the springs' surfaces left behind at a release and the g10
  jump took.
- ``jerk_peak_rad_s3`` [rad/s^3]: the largest |omega_g''| of the gear (output shaft) speed,
  taken as the second divided difference of omega_g at the ticks (1 kHz, sim_node's
  default rate) before engagement.  The exact jerk of a spring-damper contact is a Dirac
  (the damper force jumps at contact), so only a figure over a stated band is finite.

Exact (simulate) against sampled (replay): phases, counts and peaks are exact in both (the
jumps have their own times; the node records each tick's exact peak), except that a tick
holding the end of one impact and the next gives its peak to both.  An impulse needs the
speed at the jumps: replay carries it from the nearest tick through free flight (l1:
x_s'' = F_act / m, dw' = a_rel), and a bounce off the face (g8 to g1, x0 to x0) gives it
from its flight time, so it is exact unless another contact lies between the nearest tick
and the jump otherwise (side impacts less than a tick apart): then it is None, and so is the
sum.
The energy uses the state at the start and the end only (the works telescope over ticks);
replay knows no spring compression, so it counts springs pressing at the run's end as
dissipated (nothing when the run ends engaged).  Replay takes T_s and T_g from the
parameters and from each recorded ``joint_commands`` that names them (held from its tick),
and gives None for impulses and energy without the parameters (``--params``).
"""
from dataclasses import dataclass
from typing import NamedTuple

from .core import automaton as ha
from .core.automaton import L1, L2, L3, L4, L6, L7
from .core.params import NODE_SPEC
from .core.simulator import Simulator

PHASES = ('travel', 'face', 'overlap', 'rattle', 'engaged')
# side contacts: flat flanks (l3), a tapered flank (l6) and its root (l7, decision 10)
FLANKS = (L3, L6, L7)
G15 = 15       # along a tapered flank and its root (core.taper.G15): no new contact
FIELDS = tuple(f't_{ph}_s' for ph in PHASES) + (
    'face_impacts', 'side_impacts', 'bevel_impacts', 'face_impulse_sum_Ns',
    'side_impulse_sum_Nms', 'bevel_impulse_sum_Nms', 'peak_face_force_later_N',
    'peak_side_torque_later_Nm', 'energy_dissipated_J', 'jerk_peak_rad_s3')
LISTS = ('face_impulses_Ns', 'side_impulses_Nms', 'bevel_impulses_Nms')
TICK = 1.0 / NODE_SPEC['rate_hz'].default      # s: sim_node's tick, the jerk's sampling


class Sample(NamedTuple):
    """The state at time ``t`` [s] as the figures need it (SI, as sim_node publishes it)."""

    t: float
    x: float             # sleeve position x_s [m]
    v: float             # sleeve speed [m/s]
    theta_s: float       # rad
    omega_s: float       # rad/s
    theta_g: float
    omega_g: float
    dw: float            # omega_g - omega_s [rad/s]
    loc: int
    E: float             # stored mechanical energy [J] (None: unknown)


def sample_of(s, p):
    """Exact :class:`Sample` of an automaton state."""
    th_s, w_s, th_g, w_g = ha.sleeve_gear(s, p)
    return Sample(s.t, s.x, s.v, th_s, w_s, th_g, w_g, s.dw, s.loc, ha.energy(s, p))


def kinetic(p, x, v, theta_s, omega_s, theta_g, omega_g):
    """
    Kinetic energy [J] of sleeve and shafts: a recording's state has no spring state.

    A gear held at constant speed (``output: constant_speed``) is left out, as in
    ``automaton.energy``: its energy is infinite and constant.
    """
    gear = 0.0 if p.held else p.J_g * omega_g * omega_g
    return 0.5 * (p.m * v * v + p.J_s * omega_s * omega_s + gear)


@dataclass
class Contact:
    """
    One impact's stay: in l2 (``kind`` 'face'), l3 ('side') or l5 ('bevel').

    q is v [m/s] for a face, dw [rad/s] otherwise.
    """

    kind: str
    t_in: float
    t_out: float = None
    q_in: float = None
    q_out: float = None
    peak: float = 0.0

    @property
    def face(self):
        """Whether this is a face impact's stay (its q is the axial speed)."""
        return self.kind == 'face'


class _Jump(NamedTuple):
    """A jump of the stream, with the speeds (v, dw) [m/s, rad/s] right after it if known."""

    t: float
    dst: int
    guard: int
    v: float
    dw: float


def _through_flight(jumps, q, prev, s, q_prev, q_next, a):
    """Fill the unknown speeds ``q`` at the jumps by ``q' = a`` across free flight (l1)."""
    if q[0] is None and prev.loc == L1:
        q[0] = q_prev + a * (jumps[0].t - prev.t)
    for i in range(1, len(jumps)):
        if q[i] is None and q[i - 1] is not None and jumps[i - 1].dst == L1:
            q[i] = q[i - 1] + a * (jumps[i].t - jumps[i - 1].t)
    if q[-1] is None and jumps[-1].dst == L1:        # s is in l1 too
        q[-1] = q_next + a * (jumps[-1].t - s.t)
    for i in range(len(jumps) - 2, -1, -1):
        if q[i] is None and q[i + 1] is not None and jumps[i].dst == L1:
            q[i] = q[i + 1] + a * (jumps[i].t - jumps[i + 1].t)


class ShiftQuality:
    """
    The figures of one run (module doc) from its stream; ``p`` None: no masses known.

    ``start`` the state at the run's start (None: the first ``step`` is the baseline);
    ``engaged``: the run starts in l4 where no start state says so (a replay without the
    parameter file of a plant that announced an engaged start).
    """

    def __init__(self, p, start=None, engaged=False):
        self.p = p
        self.contacts = []
        self.spans = []                  # (t_start, t_end, phase), for the plot
        # an engaged start (start_engaged) is l4, stage 4, until its pull-out (g11)
        self.loc = L4 if engaged else L1 if start is None else start.loc
        self.stage_now, self.flank_met = 4 if self.loc == L4 else 1, False
        self._t_phase, self._phase = 0.0, self._phase_now()
        self.time = dict.fromkeys(PHASES, 0.0)
        self._open = None
        self._jumps = []                 # jumps since the last step (replay: speeds unknown)
        self._last = self._first = start
        self._work = 0.0                 # J, of F_act, T_s, T_g since the first sample
        self._ticks = []                 # (t, omega_g) of the last three ticks before l4
        self.jerk = 0.0

    def _gear_work(self, prev, s, T_s, T_g):
        """
        Work [J] on the gear side over a step: T_g dtheta_g, or by a held gear.

        A gear held at omega_g passes the contact torque T_cs = J_s dw_s' - T_s to the sleeve
        and delivers omega_g int T_cs dt = omega_g (J_s (w_s1 - w_s0) - T_s dt).
        """
        if self.p is None or not self.p.held:
            return T_g * (s.theta_g - prev.theta_g)
        return s.omega_g * (self.p.J_s * (s.omega_s - prev.omega_s) - T_s * (s.t - prev.t))

    # --- phases ------------------------------------------------------------------------------
    def _phase_now(self):
        if self.loc == L4:
            return 'engaged'
        if self.loc == L2:
            return 'face'
        if self.loc in FLANKS or (self.stage_now > 1 and self.flank_met):
            return 'rattle'
        return 'travel' if self.stage_now == 1 else 'overlap'

    def _advance_phase(self, t):
        if t > self._t_phase:
            self.time[self._phase] += t - self._t_phase
            if self.spans and self.spans[-1][2] == self._phase and \
                    self.spans[-1][1] == self._t_phase:
                self.spans[-1] = (self.spans[-1][0], t, self._phase)
            else:
                self.spans.append((self._t_phase, t, self._phase))
            self._t_phase = t
        self._phase = self._phase_now()

    def stage(self, t, st):
        """Take a positional stage change (1-4) at time t [s]."""
        self._advance_phase(t)
        if st == 1:
            self.flank_met = False       # back below x0: the next overlap starts afresh
        self.stage_now = st
        self._advance_phase(t)

    # --- jumps and contacts ------------------------------------------------------------------
    def transition(self, t, src, dst, guard, after=None):
        """
        Take a jump (guard 1-10) at t [s]; ``after``: the :class:`Sample` right after it.

        Without ``after`` (a recording) the speeds are found at the next ``step``.  The g10
        jump sets v and dw to 0, so its state is known by construction.
        """
        self._advance_phase(t)
        if after is not None:
            v, dw = after.v, after.dw
        elif dst == L4:
            v = dw = 0.0                 # g10 sets both
        else:
            v = dw = None                # carried from the ticks at the next step
        jump = _Jump(t, dst, guard, v, dw)
        self._jumps.append(jump)
        c = self._open
        # every jump ends the stay in l2 or l3 but g15: along a tapered flank and its root
        # (l6, l3, l7) the contact goes on
        if c is not None and guard != G15:
            c.t_out, c.q_out = t, jump.v if c.face else jump.dw
            self._open = None
        hits = ha.impacts(src, dst, guard)
        if any(hits):
            c = Contact(next(k for k, hit in zip(hits._fields, hits) if hit), t)
            c.q_in = jump.v if c.face else jump.dw
            self.contacts.append(c)
            self._open = c
        if dst in FLANKS:
            self.flank_met = True
        self.loc = dst
        self._advance_phase(t)

    def peak(self, t0, t1, F_c, T_c):
        """Take the exact peaks of F_c [N] and |T_c| [N m] over (t0, t1] [s]."""
        for c in reversed(self.contacts):
            if c.t_out is not None and c.t_out <= t0:
                break
            if c.t_in < t1:
                c.peak = max(c.peak, F_c if c.face else abs(T_c))

    # --- steps ---------------------------------------------------------------------------------
    @property
    def last_t(self):
        """Time [s] of the last step (or of the start; 0 before any)."""
        return 0.0 if self._last is None else self._last.t

    def step(self, s, F, T_s, T_g, tick=True):
        """
        Take the :class:`Sample` ``s`` at the end of a step.

        F_act [N], T_s, T_g [N m] were held over the step; ``tick``: ``s`` is at the end of a
        whole tick (the jerk's sampling).
        """
        prev = self._last
        if prev is not None and s.t <= prev.t:
            return                       # the recorded start (t = 0) again
        self._advance_phase(s.t)
        if prev is None:
            self._first = prev = s
        if self.p is not None and self._jumps:
            self._carry(prev, s, F, T_s, T_g)
        self._jumps = []
        if None not in (prev.x, prev.theta_s, s.x, s.theta_s):
            self._work += F * (s.x - prev.x) + T_s * (s.theta_s - prev.theta_s) + \
                self._gear_work(prev, s, T_s, T_g)
        self._last = s
        if tick and s.loc != L4:
            self._ticks = (self._ticks + [(s.t, s.omega_g)])[-3:]
            if len(self._ticks) == 3:
                (ta, wa), (tb, wb), (tc, wc) = self._ticks
                j = 2.0 * ((wc - wb) / (tc - tb) - (wb - wa) / (tb - ta)) / (tc - ta)
                self.jerk = max(self.jerk, abs(j))

    def _carry(self, prev, s, F, T_s, T_g):
        """
        Speeds at the step's jumps from its two ends, through free flight (l1) only.

        In l1 nothing but F_act acts axially (x_s'' = F_act / m) and the relative rotation
        is free (dw' = a_rel), so a speed carries exactly across l1 and no further.  A
        bounce off the face flies from x0 (g8) back to x0 (g1): its speeds are -+ a tau / 2
        whatever the ticks.
        """
        jumps = self._jumps
        a_x = F / self.p.m
        v, dw = [j.v for j in jumps], [j.dw for j in jumps]
        for i in range(len(jumps) - 1):
            if jumps[i].guard == 8 and jumps[i + 1].guard == 1 and v[i] is None:
                tau = jumps[i + 1].t - jumps[i].t
                v[i], v[i + 1] = -0.5 * a_x * tau, 0.5 * a_x * tau
        _through_flight(jumps, v, prev, s, prev.v, s.v, a_x)
        _through_flight(jumps, dw, prev, s, prev.dw, s.dw, ha.inputs(self.p, F, T_s, T_g).a_rel)
        at = {j.t: i for i, j in enumerate(jumps)}
        for c in self.contacts[-len(jumps) - 1:]:
            q = v if c.face else dw
            if c.q_in is None and c.t_in in at:
                c.q_in = q[at[c.t_in]]
            if c.q_out is None and c.t_out in at:
                c.q_out = q[at[c.t_out]]

    # --- result --------------------------------------------------------------------------------
    def impulse(self, c):
        """Impulse of contact ``c`` (module doc), None while a speed is unknown."""
        end = c.q_out if c.t_out is not None else (
            None if self._last is None else (self._last.v if c.face else self._last.dw))
        if self.p is None or c.q_in is None or end is None:
            return None
        if c.face:
            return self.p.m * (c.q_in - end)
        return self.p.J_red * abs(c.q_in - end)   # never negative, on either flank or bevel

    def result(self):
        """Return the figures: a dict with the keys of FIELDS and LISTS."""
        if self._last is not None:
            self._advance_phase(self._last.t)
        faces, sides, bevels = ([c for c in self.contacts if c.kind == k]
                                for k in ha.Impacts._fields)
        J_face = [self.impulse(c) for c in faces]
        J_side = [self.impulse(c) for c in sides]
        J_bevel = [self.impulse(c) for c in bevels]
        first, last = self._first, self._last
        energy = None
        if self.p is not None and last is not None and None not in (first.E, last.E):
            energy = self._work - (last.E - first.E)
        out = {f't_{ph}_s': self.time[ph] for ph in PHASES}
        out.update({
            'face_impacts': len(faces), 'side_impacts': len(sides),
            'bevel_impacts': len(bevels),
            'face_impulse_sum_Ns': None if None in J_face else sum(J_face, 0.0),
            'side_impulse_sum_Nms': None if None in J_side else sum(J_side, 0.0),
            'bevel_impulse_sum_Nms': None if None in J_bevel else sum(J_bevel, 0.0),
            'peak_face_force_later_N': max([c.peak for c in faces[1:]], default=0.0),
            'peak_side_torque_later_Nm': max([c.peak for c in sides[1:]], default=0.0),
            'energy_dissipated_J': energy,
            'jerk_peak_rad_s3': self.jerk,
            'face_impulses_Ns': J_face, 'side_impulses_Nms': J_side,
            'bevel_impulses_Nms': J_bevel,
        })
        return out


class SegmentSimulator(Simulator):
    """
    The exact :class:`Simulator`, telling each segment (between two events) to the figures.

    A segment is where the automaton's channels are one closed form; its exact peaks are the
    ones the simulator's tally takes (``_account``), here also kept per segment as
    ``(t0, t1, peak F_c, peak |T_c|, events before it in the step)``.
    """

    def __init__(self, params, state=None):
        super().__init__(params, state)
        self.segments = []

    def _account(self, s, ax, rel, T):
        keep = self.step_peak_F, self.step_peak_T
        self.step_peak_F = self.step_peak_T = 0.0
        super()._account(s, ax, rel, T)
        self.segments.append((s.t, s.t + T, self.step_peak_F, self.step_peak_T,
                              len(self.step_events)))
        self.step_peak_F = max(keep[0], self.step_peak_F)
        self.step_peak_T = max(keep[1], self.step_peak_T)


def advance(sim, figures, dt, F, T_s, T_g, tick, stop_when_done=True):
    """
    Advance a :class:`SegmentSimulator` by ``dt`` [s] and feed the figures in time order.

    Returns the transitions of the step.  ``tick``: the step ends on a tick (if it is not
    cut short by the outcome).
    """
    from .core.simulator import StageChange
    p = sim.p
    sim.segments = []
    t_stop = sim.state.t + dt
    trans = sim.advance(dt, F, stop_when_done=stop_when_done, T_s=T_s, T_g=T_g)
    segs = iter(sim.segments)
    seg = next(segs, None)
    for i, ev in enumerate(sim.step_events + [None]):
        while seg is not None and seg[4] <= i:
            figures.peak(seg[0], seg[1], seg[2], seg[3])
            seg = next(segs, None)
        if isinstance(ev, StageChange):
            figures.stage(ev.t, ev.stage)
        elif ev is not None:
            figures.transition(ev.t, ev.src, ev.dst, ev.guard, sample_of(ev.state, p))
    figures.step(sample_of(sim.state, p), F, T_s, T_g,
                 tick=tick and sim.state.t >= t_stop - 1e-12)
    return trans
