"""
Force and torque laws of controller_node, without ROS.

Force laws (actuator force F_act only): constant, ramp, profile, synchronized.  Shift laws
(F_act and the motor torque T_s): speed_sync, recover, full_shift (:class:`ShiftLaw`).

``synchronized`` is the impact-free shift the paper's conclusion asks for: with the sleeve at
rest it plans one constant push so that the sleeve reaches x0 with ``xi'+`` in the middle of
the window of Eq. 12-13, using the real arrival speed and overlap time (MODEL-NOTES,
decision 4) instead of Eq. 11, and starts it ``latency`` seconds early.

The shift laws add the drive motor (docs/model.md, "Shift laws"): a speed loop on ``dw``
through ``T_s`` brings the mismatch to a small target before that push and to zero while
the sleeve tooth slides into the gap; ``recover`` frees a shift blocked on a face with a
torque pulse; ``full_shift`` starts engaged and runs unload, pull out, synchronize, engage
and reload.  Every law is a deterministic function of what controller_node observes
(joint_states positions and velocities, the location) and of its own phase.
"""
import bisect
from dataclasses import dataclass
import math
from typing import NamedTuple

from .automaton import L2, L4, sleeve_gear, wrap
from .params import _s, check_value, ParameterError, RPM

FORCE_MODES = ('constant', 'ramp', 'profile', 'synchronized')
SHIFT_MODES = ('speed_sync', 'recover', 'full_shift')
MODES = FORCE_MODES + SHIFT_MODES


def arrival(F, m, gap, x_fed):
    """
    Time to x0 from rest over ``gap`` [s], speed there [m/s], time to cover x_fed [s].

    A sleeve at or past x0 (``gap`` <= 0: a state the plan did not expect, e.g. a sleeve
    that slid back in or another plant's) is there now: t1 = 0, v1 = 0.
    """
    a = F / m
    t1 = math.sqrt(2.0 * max(gap, 0.0) / a)
    v1 = a * t1
    t21 = (-v1 + math.sqrt(v1 * v1 + 2.0 * a * x_fed)) / a
    return t1, v1, t21


def free_window(dw, t21, Phi_b):
    """Interval of xi'+ at x0 [rad] from which the overlap is covered inside the gap."""
    if dw >= 0.0:
        return 0.0, Phi_b - dw * t21          # Eq. 12
    return -dw * t21, Phi_b                   # Eq. 13


class ForceLaw:
    """Actuator force [N] as a function of time [s] and the measured state (SI)."""

    def __init__(self, mode, F=150.0, ramp_rate=5000.0, ramp_limit=150.0, profile=(),
                 hold_force=20.0, latency=1e-3, plant=None, tick=1e-3):
        if mode not in FORCE_MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(FORCE_MODES)}"
                             + (' (a shift mode: use ShiftLaw)' if mode in SHIFT_MODES
                                else ''))
        if mode == 'synchronized' and plant is None:
            raise ValueError('synchronized needs the plant geometry (x0, x_fed, Phi_b, phi, m)')
        if mode == 'profile' and len(profile) < 1:
            raise ValueError('profile needs at least one (t, F) point')
        self.mode, self.F, self.ramp_rate, self.ramp_limit = mode, F, ramp_rate, ramp_limit
        self.profile = sorted(profile)
        self._profile_t = [pt for pt, _ in self.profile]
        self.hold_force, self.latency, self.plant, self.tick = hold_force, latency, plant, tick
        self.t_push = None
        self.F_push = F
        self.t0 = None

    def done(self, loc):
        """Whether the law has finished: engaged (l4)."""
        return loc == L4

    def force(self, t, x, v, xi_w, dw, loc):
        """Force to command now; ``loc`` 4 (engaged) switches to the hold force."""
        if loc == L4:
            return self.hold_force
        if self.t0 is None:
            self.t0 = t
        tr = t - self.t0
        if self.mode == 'constant':
            return self.F
        if self.mode == 'ramp':
            return math.copysign(min(abs(self.ramp_limit), self.ramp_rate * tr), self.ramp_limit)
        if self.mode == 'profile':
            i = bisect.bisect_right(self._profile_t, tr)
            if i == 0:
                return self.profile[0][1]
            if i == len(self.profile):
                return self.profile[-1][1]
            (ta, fa), (tb, fb) = self.profile[i - 1], self.profile[i]
            return fa + (fb - fa) * (tr - ta) / (tb - ta)
        if self.t_push is None:
            self._plan(t, x, xi_w, dw)
        return self.F_push if t >= self.t_push - self.latency - 1e-12 else 0.0

    def _plan(self, t, x, xi_w, dw):
        """Start the push on a plant tick; a slightly larger force keeps the arrival time."""
        wait = self.wait_time(x, xi_w, dw)
        n = math.ceil(wait / self.tick - 1e-9)
        self.t_push = t + n * self.tick
        gap, m = self.plant['x0'] - x, self.plant['m']
        t1 = arrival(self.F, m, gap, self.plant['x_fed'])[0] - (self.t_push - t - wait)
        self.F_push = 2.0 * gap * m / (t1 * t1)

    def wait_time(self, x, xi_w, dw):
        """Delay [s] before a push from rest at x so that x0 is met mid-window."""
        P = self.plant
        t1, _, t21 = arrival(self.F, P['m'], P['x0'] - x, P['x_fed'])
        lo, hi = free_window(dw, t21, P['Phi_b'])
        if dw == 0.0 or hi <= lo:
            return 0.0                        # no rotation, or no free window at this force
        target = 0.5 * (lo + hi)
        delta = target - (xi_w + dw * t1)
        phi = P['phi']
        return (delta % phi) / dw if dw > 0.0 else ((-delta) % phi) / -dw


# Parameters of the shift laws, in file units (rpm where the name says so), checked with the
# same rules and one-line messages as the model's table (params.check_value).
SHIFT_SPECS = (
    _s('F', 150.0, 'N', 1, 0.0, 1e5, True, 'nominal push force; the push is sized near it'),
    _s('hold_force', 20.0, 'N', 1, -1e5, 1e5, False, 'force once engaged'),
    _s('max_force', 5000.0, 'N', 1, 0.0, 1e5, True, 'every commanded |F_act| is clipped to it'),
    _s('max_torque', 1000.0, 'N m', 1, 0.0, 1e5, True,
       'motor torque limit: every commanded |T_s| is clipped to it'),
    _s('sync_dw_rpm', 20.0, 'rpm', RPM, 0.0, 1000.0, True,
       'speed_sync: |dw| the motor brings the mismatch to before the push'),
    _s('sync_tol_rpm', 2.0, 'rpm', RPM, 0.0, 100.0, True,
       'speed_sync: |dw - target| at which the target counts as reached'),
    _s('sync_tau', 0.001, 's', 1, 0.0, 1.0, True,
       'time constant of the motor speed loop (at least one tick; one tick = deadbeat)'),
    _s('phase_tol_deg', 0.25, 'deg', math.pi / 180.0, 0.0, 10.0, True,
       'speed_sync: relative angle from the push start that times the push mid-window'),
    _s('recover_dw_rpm', 30.0, 'rpm', RPM, 0.0, 1000.0, True,
       'recover: largest |dw| of the pulse that turns the teeth to the gap'),
    _s('blocked_time', 0.002, 's', 1, 0.0, 1.0, True,
       'recover: how long l2 with dw = 0 counts as blocked before the pulse'),
    _s('pull_force', 150.0, 'N', 1, 0.0, 1e5, True, 'full_shift: force pulling the sleeve out'),
    _s('unload_rate', 20000.0, 'N m/s', 1, 0.0, 1e7, True,
       'full_shift: rate T_s moves to the tooth-torque-free value before the pull'),
    _s('reload_rate', 20000.0, 'N m/s', 1, 0.0, 1e7, True,
       'full_shift: rate T_s returns to the drive torque once engaged'),
)
SHIFT_SPEC = {s.name: s for s in SHIFT_SPECS}
SHIFT_FIELDS = ('F', 'hold_force', 'max_force', 'max_torque', 'sync_dw', 'sync_tol',
                'sync_tau', 'phase_tol', 'recover_dw', 'blocked_time', 'pull_force',
                'unload_rate', 'reload_rate')


@dataclass(frozen=True)
class ShiftConfig:
    """Parameters of the shift laws in SI (N, N m, rad/s, rad, s, N m/s); see SHIFT_SPECS."""

    F: float
    hold_force: float
    max_force: float
    max_torque: float
    sync_dw: float
    sync_tol: float
    sync_tau: float
    phase_tol: float
    recover_dw: float
    blocked_time: float
    pull_force: float
    unload_rate: float
    reload_rate: float


def shift_config(values=None):
    """Return the ShiftConfig of file-unit values (missing ones default); one-line errors."""
    merged = {s.name: s.default for s in SHIFT_SPECS}
    merged.update(values or {})
    si = {}
    for name, v in merged.items():
        si[name.removesuffix('_rpm').removesuffix('_deg')] = check_value(name, v, SHIFT_SPEC)
    if si['sync_tol'] >= si['sync_dw']:
        raise ParameterError(f"parameter 'sync_tol_rpm' = {si['sync_tol'] / RPM:g} rpm is out "
                             f"of range: must be < sync_dw_rpm = {si['sync_dw'] / RPM:g} rpm")
    return ShiftConfig(**si)


PLANT_NAMES = ('x0', 'x_fed', 'h_t', 'x_s_i', 'Phi_b', 'phi', 'm', 'J_s', 'J_g', 'T_s', 'T_g',
               'mu_flank', 'start_engaged', 'contact')


def plant_of(p, tick=1e-3):
    """
    Return the plant a law needs, from Params: geometry, inertias, drive and load torques.

    ``T_s`` [N m] is the motor's drive torque before and after the shift (the plant's own
    parameter), ``T_g`` the load; ``tick`` [s] the plant's step.  controller_node reads the
    same names from sim_node's parameters.
    """
    out = {n: getattr(p, n) for n in PLANT_NAMES}
    if p.held:                   # constant-speed output: infinite load inertia, T_g unused
        out['J_g'], out['T_g'] = math.inf, 0.0
    out['tick'] = tick
    return out


class Output(NamedTuple):
    """What a shift law commands for the next tick: F_act [N], motor torque T_s [N m]."""

    F_act: float
    T_s: float


class Phase(NamedTuple):
    """One phase of a shift: its name and start and end times [s] (end None: running)."""

    name: str
    t0: float
    t1: float | None


def phase_times(phases):
    """Duration [s] of each finished :class:`Phase`, name -> s (entered twice: added up)."""
    out = {}
    for ph in phases:
        if ph.t0 is not None and ph.t1 is not None:
            out[ph.name] = out.get(ph.name, 0.0) + ph.t1 - ph.t0
    return out


def announced(marks):
    """
    Phases of ``(t [s], name)`` announcements in order (shift_phase): each ends at the next.

    The last ('done' once the law has finished) is a mark, not a phase.
    """
    return [Phase(n, t0, t1) for (t0, n), (t1, _) in zip(marks, marks[1:])]


ZERO_DW = 1e-9       # rad/s: a measured dw this small is the face stuck (rounding of w_g - w_s)
REST_V = 1e-3        # m/s: a sleeve this slow counts as at rest for planning the push


class ShiftLaw:
    """
    F_act and T_s of speed_sync, recover and full_shift from the observed state (SI).

    ``plant`` as :func:`plant_of` gives it, ``cfg`` a :class:`ShiftConfig`; ``latency`` [s]
    the command-to-plant delay (0 in lockstep).  :meth:`command` is called once a tick with
    the observation; :attr:`phases` records each phase as it is entered.
    """

    def __init__(self, mode, plant, cfg=None, latency=0.0):
        if mode not in SHIFT_MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(SHIFT_MODES)}")
        missing = [n for n in PLANT_NAMES + ('tick',) if n not in plant]
        if missing:
            raise ValueError(f"{mode} needs the plant's {', '.join(missing)}")
        self.mode, self.P, self.cfg = mode, dict(plant), cfg or shift_config()
        self.latency = latency
        c, P = self.cfg, self.P
        if c.sync_tau < P['tick']:
            raise ParameterError(f"parameter 'sync_tau' = {c.sync_tau:g} s is out of range: "
                                 f"must be >= the tick {P['tick']:g} s")
        if mode == 'full_shift' and P['start_engaged'] and P['contact'] != 'unilateral':
            raise ParameterError("full_shift from start_engaged needs 'contact' unilateral: "
                                 "with 'printed' the paper's l4 lock holds whatever the pull "
                                 '(docs/model.md, disengagement)')
        # the motor's authority over dw (a_rel = T_g / J_g - T_s / J_s) less the load's
        # share: 80 % of it plans the approach, the rest is margin for contact torques
        a_max = c.max_torque / P['J_s']
        self.a_plan = max(0.8 * a_max - abs(P['T_g']) / P['J_g'], 0.1 * a_max)
        if self.landable() < 1e-3 * c.sync_dw:
            raise ParameterError(f"parameter 'max_torque' = {c.max_torque:g} N m is too small: "
                                 f"against the load T_g = {P['T_g']:g} N m the motor cannot "
                                 'take dw to 0 while the sleeve slides in')
        self.T_drive = P['T_s']
        self.T_free = P['J_s'] * P['T_g'] / P['J_g']      # a_rel = 0: no torque through teeth
        self.phases = []
        self.phase = None
        self.dw_t = None              # signed speed_sync target [rad/s]
        self.sync_tol = c.sync_tol
        self.T_last = self.T_drive
        self.stuck_since = None
        self.push_F = None
        self.t_engaged = None
        self._done = False
        self._enter('start', None)

    # --- bookkeeping -----------------------------------------------------------------------
    def _enter(self, name, t):
        if self.phases and self.phases[-1].t1 is None:
            self.phases[-1] = self.phases[-1]._replace(t1=t)
        self.phase = name
        if name is not None:
            self.phases.append(Phase(name, t, None))

    def phase_times(self):
        """Duration [s] of each finished phase, name -> s (a phase entered twice adds up)."""
        return phase_times(self.phases)

    def done(self, loc):
        """Whether the sequence has finished (engaged; full_shift: also reloaded)."""
        return self._done

    # --- the two loops ---------------------------------------------------------------------
    def _clip_T(self, T):
        m = self.cfg.max_torque
        return max(-m, min(m, T))

    def _clip_F(self, F):
        m = self.cfg.max_force
        return max(-m, min(m, F))

    def speed_loop(self, dw, dw_ref):
        """Return T_s [N m] bringing dw to dw_ref [rad/s] in sync_tau (free flight: exact)."""
        P = self.P
        a = (dw_ref - dw) / self.cfg.sync_tau        # wanted dw' = T_g / J_g - T_s / J_s
        return self._clip_T(P['J_s'] * (P['T_g'] / P['J_g'] - a))

    def _arrival(self, x, F):
        """Push from rest at x [m] with F [N]: time to x0 [s] and the overlap time t21 [s]."""
        P = self.P
        t1, _, t21 = arrival(F, P['m'], P['x0'] - x, P['x_fed'])
        return t1 + self.latency, t21

    def _target(self, x, dw):
        """xi'+ [rad] the sleeve should meet x0 with: the middle of the window (Eq. 12-13)."""
        lo, hi = free_window(dw, self._arrival(x, self.cfg.F)[1], self.P['Phi_b'])
        return 0.5 * (lo + hi)

    def _to_go(self, x, xi_w, dw_t):
        """
        Relative angle [rad, >= 0] still to turn, in the direction of dw_t, before a push now.

        Pushing with F when the teeth have turned it (then at dw_t) meets x0 mid-window.
        """
        t1 = self._arrival(x, self.cfg.F)[0]
        delta = self._target(x, dw_t) - (xi_w + dw_t * t1)
        phi = self.P['phi']
        return delta % phi if dw_t > 0.0 else (-delta) % phi

    # --- one tick --------------------------------------------------------------------------
    def command(self, t, x, v, xi_w, dw, loc):
        """
        Output (F_act [N], T_s [N m]) for the next tick from the observed state.

        ``x`` [m], ``v`` [m/s] the sleeve, ``xi_w`` = xi'+ [rad], ``dw`` [rad/s] as
        controller_node computes them from joint_states, ``loc`` the location (1-4).  A
        non-finite observation raises ValueError (the law's phase is left as it was).
        """
        for name, val, unit in (('t', t, 's'), ('x', x, 'm'), ('v', v, 'm/s'),
                                ("xi'+", xi_w, 'rad'), ('dw', dw, 'rad/s')):
            if not math.isfinite(val):        # a command from it would be refused anyway
                raise ValueError(f'observation {name} = {val!r} {unit} is not finite')
        out = self._step(t, x, v, xi_w, dw, loc)
        F, T = self._clip_F(out[0]), self._clip_T(out[1])
        self.T_last = T
        return Output(F, T)

    def _step(self, t, x, v, xi_w, dw, loc):
        P, c = self.P, self.cfg
        ph = self.phase
        if ph == 'start':
            # an engaged start shifts out first; otherwise the sequence starts in neutral
            # (the plant's start_engaged too: a location topic may lag its first state)
            self.phases = []
            engaged = loc == L4 or P['start_engaged']
            first = ('unload' if engaged else 'sync') if self.mode == 'full_shift' else \
                'sync' if self.mode == 'speed_sync' else 'push'
            self._enter(first, t)
            return self._step(t, x, v, xi_w, dw, loc)
        if ph == 'unload':
            # the drive torque ramps to the value that passes no torque through the teeth;
            # the pull is on from the start: flank friction holds it until that is low
            step = c.unload_rate * P['tick']
            T = self.T_free if abs(self.T_free - self.T_last) <= step else \
                self.T_last + math.copysign(step, self.T_free - self.T_last)
            if x < P['x0'] + P['h_t'] - 1e-9 or v < 0.0:
                self._enter('pull_out', t)
            return -c.pull_force, T
        if ph == 'pull_out':
            if x < P['x0']:                  # g11 is x_s through x0: out of the gear
                self._enter('neutral', t)
                return self._step(t, x, v, xi_w, dw, loc)
            step = c.unload_rate * P['tick']
            T = self.T_free if abs(self.T_free - self.T_last) <= step else \
                self.T_last + math.copysign(step, self.T_free - self.T_last)
            return -c.pull_force, T
        if ph == 'neutral':
            # back to rest on the back stop, the motor already synchronizing
            if x <= P['x_s_i'] + 1e-6 and abs(v) <= REST_V:
                self._enter('sync', t)
                return self._step(t, x, v, xi_w, dw, loc)
            return -c.pull_force, self._sync_torque(P['x_s_i'], xi_w, dw)
        if ph == 'sync':
            T = self._sync_torque(x, xi_w, dw)
            if abs(dw - self.dw_t) <= self.sync_tol and abs(v) <= REST_V:
                go = self._to_go(x, xi_w, dw)
                if min(go, P['phi'] - go) <= c.phase_tol:
                    self._plan_push(x, xi_w, dw)
                    self._enter('push', t)
                    return self._step(t, x, v, xi_w, dw, loc)
            return 0.0, T
        if ph == 'push':
            if self._locked(x, dw, loc):
                return self._engaged(t)
            if self.mode != 'speed_sync' and loc == L2 and abs(dw) <= ZERO_DW:
                self.stuck_since = t if self.stuck_since is None else self.stuck_since
                if t - self.stuck_since >= c.blocked_time - 1e-12:
                    self._enter('recover', t)
                    return self._step(t, x, v, xi_w, dw, loc)
            else:
                self.stuck_since = None
            F = self.push_F if self.push_F is not None else c.F
            if self.mode == 'recover':
                return F, self.T_drive
            if x > P['x0'] and loc != L2:
                self._enter('land', t)
                return self._step(t, x, v, xi_w, dw, loc)
            return F, self.T_free            # dw held where the push was timed for it
        if ph == 'recover':
            # a pulse toward the nearer gap edge: turn at most recover_dw, slowing to the gap
            # centre; the push stays on, so the sleeve drops in as the gap arrives (g6)
            if loc != L2:
                self._enter('land', t)
                return self._step(t, x, v, xi_w, dw, loc)
            Pb, phi = P['Phi_b'], P['phi']
            up = phi - xi_w + 0.5 * Pb           # dw > 0 turns xi'+ up, through phi to 0
            down = xi_w - 0.5 * Pb
            d, sg = (up, 1.0) if up <= down else (down, -1.0)
            ref = sg * min(c.recover_dw, math.sqrt(2.0 * self.a_plan * max(d, 0.0)))
            return c.F, self.speed_loop(dw, ref)
        if ph == 'land':
            # in the gap: the motor takes dw to 0 before the final stop, so g10 (|dw| <=
            # omega_tol) holds on arrival instead of after side impacts
            if self._locked(x, dw, loc):
                return self._engaged(t)
            F = self.push_F if self.push_F is not None else c.F
            return F, self.speed_loop(dw, 0.0)
        if ph == 'reload':
            step = c.reload_rate * P['tick']
            if abs(self.T_drive - self.T_last) <= step:
                self._enter(None, t)
                self._done = True
                return c.hold_force, self.T_drive
            return c.hold_force, self.T_last + math.copysign(step, self.T_drive - self.T_last)
        return c.hold_force, self.T_drive              # finished

    def _locked(self, x, dw, loc):
        """
        Engaged: l4, or the lock seen in the state itself (x_s at x0 + h_t, dw exactly 0).

        g10 sets both exactly; over DDS the location topic is not ordered with joint_states,
        so the state tells the engagement in the same tick, as offline.
        """
        return loc == L4 or (x >= self.P['x0'] + self.P['h_t'] and dw == 0.0)

    def _sync_torque(self, x, xi_w, dw):
        """Speed and phase loop: dw to the signed target, arriving when the phase is right."""
        c = self.cfg
        if self.dw_t is None:
            # keep dw's direction (no pass through 0); a locked start (dw ~ 0) turns up
            target = min(c.sync_dw, self.landable())
            self.dw_t = math.copysign(target, dw) if abs(dw) > 1e-6 else target
            self.sync_tol = min(c.sync_tol, 0.5 * target)
        # the speed at which decelerating at a_plan reaches dw_t just as the teeth have
        # turned the angle still to go: no waiting up to a pitch at the small target speed
        go = self._to_go(x, xi_w, self.dw_t)
        if min(go, self.P['phi'] - go) <= c.phase_tol:
            go = 0.0
        ref = math.copysign(math.sqrt(self.dw_t ** 2 + 2.0 * self.a_plan * go), self.dw_t)
        return self.speed_loop(dw, ref)

    def landable(self):
        """
        Largest |dw| [rad/s] the motor can take to 0 while the sleeve runs from x0 to x0 + h_t.

        The push from rest at x_s,i with F reaches x0 at v1; landing starts a tick later at
        the latest and has the motor's full authority less the load's share.  A weaker motor
        so synchronizes closer than sync_dw_rpm, and g10 still holds on arrival.
        """
        P, c = self.P, self.cfg
        a = c.F / P['m']
        v1 = arrival(c.F, P['m'], P['x0'] - P['x_s_i'], P['x_fed'])[1]
        t_in = (-v1 + math.sqrt(v1 * v1 + 2.0 * a * P['h_t'])) / a
        a_land = c.max_torque / P['J_s'] - abs(P['T_g']) / P['J_g']
        return max(a_land * (t_in - P['tick']), 0.0)

    def _plan_push(self, x, xi_w, dw):
        """Push now, sized so that x0 is met with xi'+ mid-window at the measured dw."""
        P, c = self.P, self.cfg
        t1 = self._arrival(x, c.F)[0]
        err = self._target(x, dw) - (xi_w + dw * t1)
        err = (err + 0.5 * P['phi']) % P['phi'] - 0.5 * P['phi']   # in [-phi/2, phi/2)
        t_arr = t1 + err / dw - self.latency
        self.push_F = 2.0 * (P['x0'] - x) * P['m'] / (t_arr * t_arr)

    def _engaged(self, t):
        if self.t_engaged is None:
            self.t_engaged = t
        if self.mode == 'full_shift':
            self._enter('reload', t)
            return self._step(t, 0.0, 0.0, 0.0, 0.0, L4)
        self._enter(None, t)
        self._done = True
        return self.cfg.hold_force, self.T_drive


def closed_loop(sim, law, t_end, dt=1e-3, advance=None):
    """
    Run ``law`` against ``sim`` offline with one tick of delay, as the two nodes do.

    A force law (``force``) commands F_act; the torques are the plant's T_s, T_g (sim_node's
    inputs while a command names no torque).  A shift law (``command``, :class:`ShiftLaw`)
    also commands T_s; T_g stays the plant's load.  Stops at ``t_end`` [s] or when the law
    is done.  Returns the transitions.  ``advance(dt, F, T_s, T_g)`` steps the plant
    (default ``sim.advance``; quality.advance also feeds the shift-quality figures).
    """
    step = advance or (lambda dt_, F, T_s, T_g: sim.advance(dt_, F, T_s=T_s, T_g=T_g))
    p = sim.p
    trans = []
    shift = hasattr(law, 'command')
    while sim.state.t < t_end - 1e-12:
        s = sim.state
        # observed as controller_node does, from joint_states' shaft angles and speeds
        th_s, w_s, th_g, w_g = sleeve_gear(s, p)
        obs = (s.t, s.x, s.v, wrap(th_g - th_s, p.phi), w_g - w_s, s.loc)
        if shift:
            F, T_s = law.command(*obs)
        else:
            F, T_s = law.force(*obs), p.T_s
        if law.done(s.loc):
            break
        trans += step(dt, F, T_s, p.T_g)
    return trans
