"""
Model parameters: one table (:data:`SPECS`) for validation, config files and ROS descriptors.

Names follow the paper (Table 3 and the nomenclature).  Files and the command line use
degrees and rpm where the name says so (``Phi_b_deg``, ``dw0_rpm``); :class:`Params` holds SI.
"""
from dataclasses import dataclass, fields, replace
import difflib
from functools import cached_property
import math

from . import bevel, bevel_friction, taper, teeth
from .param_file import node_values, out_of_double, ParameterError

DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class Spec:
    """One parameter: file name, default, unit as written in files, factor to SI, range."""

    name: str
    default: object
    unit: str
    to_si: float
    lo: float | None
    hi: float | None
    lo_open: bool
    description: str
    choices: tuple = ()
    read_only: bool = False

    @property
    def integer(self):
        """Whether the value is a whole number (a count): the table gives an int default."""
        return isinstance(self.default, int) and not isinstance(self.default, bool)

    @property
    def range_text(self):
        if isinstance(self.default, (bool, str)) and not self.choices:
            return 'true or false' if isinstance(self.default, bool) else 'a path or empty'
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        parts = []
        if self.lo is not None:
            parts.append(('> ' if self.lo_open else '>= ') + f'{self.lo:g}')
        if self.hi is not None:
            parts.append(f'<= {self.hi:g}')
        text = ' and '.join(parts) if parts else 'any finite value'
        return 'an integer ' + text if self.integer else text


def _s(name, default, unit, to_si, lo, hi, lo_open, description, choices=(), read_only=False):
    return Spec(name, default, unit, to_si, lo, hi, lo_open, description, choices, read_only)


# Ranges cover every real dog clutch, from lab rigs (r 5 mm, m 10 g) to truck and marine
# transmissions (r 0.3 m, J 1e3 kg m^2); docs/model.md ("Parameter ranges") gives the reasoning.
# Bounds are closed unless lo_open.  _cross_checks bounds the contact frequencies, so that the
# stepping of any accepted set is finite (it scans stiff transients at ~12 samples a period).
# s: the longest t_end an offline run (dogclutch simulate, sweep) steps to.  Its work is
# bounded by about 2 omega t_end witness samples a location (docs/model.md, "Numerics"), so it
# needs a time to stop at, and a bounded one; sim_node's t_end is only a stop time (0: none).
OFFLINE_T_END = 10.0
SPECS = (
    _s('z', 10, '-', 1, 1, 1000, False, 'teeth number z (Eq. 1), integer'),
    _s('Phi_b_deg', 5.0, 'deg', DEG, 0.0, 360.0, True,
       'angular backlash Phi_b (Eq. 2); must be below the pitch 360/z'),
    _s('x0', 0.010, 'm', 1, -1.0, 1.0, False, 'face position x0 = x_s,0 (axial gap end)'),
    _s('x_fed', 0.0005, 'm', 1, 1e-6, 0.1, False, 'overlap distance x_fed; must be below h_t'),
    _s('h_t', 0.005, 'm', 1, 1e-6, 0.1, False, 'tooth height h_t; final position x0 + h_t'),
    _s('r', 0.0473, 'm', 1, 1e-3, 1.0, False, 'mean radius r of the dog clutch'),
    _s('k', 3e9, 'N/m', 1, 1e3, 1e11, False,
       'contact stiffness k (Eq. 14, 19), face, end stops'),
    _s('d', 3e5, 'N s/m', 1, 0.0, 1e8, False, 'contact damping d (Eq. 14, 19)'),
    _s('m', 6.0, 'kg', 1, 1e-3, 1e3, False, 'mass m of sleeve and shift mechanism (Eq. 22)'),
    _s('J_g', 0.2, 'kg m^2', 1, 1e-7, 1e4, False, 'gear inertia J_g (Eq. 24)'),
    _s('J_s', 2.0, 'kg m^2', 1, 1e-7, 1e4, False,
       'sleeve-side inertia J_s (Eq. 23); not in Table 3, "much heavier than the gear"'),
    _s('k_t', 6.711927e6, 'N m/rad', 1, 1e-3, 1e11, False,
       'side contact stiffness k_t (Eq. 21); default k r^2'),
    _s('d_t', 671.1927, 'N m s/rad', 1, 0.0, 1e8, False,
       'side contact damping d_t (Eq. 21); default d r^2'),
    _s('mu', 0.1, '-', 1, 0.0, 2.0, False, 'face friction coefficient mu (Eq. 26-27)'),
    _s('mu_flank', 0.0, '-', 1, 0.0, 1.0, False,
       'flank friction coefficient: Coulomb friction mu_flank abs(T_c) / r on the sliding '
       'sleeve in side contact and engaged, with sticking (0: the paper; engaged, a push '
       'is held at x0 + h_t and any pull slides the sleeve out); on chamfered tips also '
       'mu_flank N along the bevel, with sticking (decision 11; refused where it wedges)'),
    _s('back_taper_deg', 0.0, 'deg', DEG, 0.0, 30.0, False,
       'flank back-taper angle beta (docs/model.md, decision 10): engaged, the torque T '
       'through the teeth pulls the sleeve in with T / r tan(beta), a pull-out takes '
       'T / r tan(beta + atan(mu_flank)); flat tips: in free flight a flank met is the '
       'inclined contact l6, and a pull below the pull-in is held at the root (l7); 0: '
       'flat flanks (the paper); unilateral law only'),
    _s('chamfer_deg', 0.0, 'deg', DEG, 0.0, 80.0, False,
       'tip bevel angle alpha to the face plane (docs/model.md, decision 11): a sleeve tooth '
       'meeting the bevel is an inclined contact (l5) that turns an axial hit partly into '
       'rotation and pushes a sleeve back out at high mismatch; > 0 with chamfer_depth > 0, '
       '0 with chamfer_depth = 0 (flat tips, the paper); unilateral law only'),
    _s('chamfer_depth', 0.0, 'm', 1, 0.0, 0.1, False,
       'axial depth c of the tip bevel (decision 11); its tangential width is c / tan(alpha); '
       'must be below h_t, leave a face, 2 c / (r tan(alpha)) < pitch - Phi_b, and keep the '
       'bevel contact off the front stop, c cos(alpha) / (cos(alpha) + sin(alpha) - 1) < h_t '
       'at k_t = k r^2 (0.30 h_t at 20 deg, 0.59 h_t at 45); needs k_t = k r^2 (one tooth, '
       'within 1 %), a mu_flank that does not wedge the bevel and teeth wider than twice '
       'their height, r (pitch - Phi_b) > 2 h_t at k_t = k r^2; 0: flat'),
    _s('F_act', 150.0, 'N', 1, -1e5, 1e5, False, 'actuator force F_act held constant'),
    _s('T_s', 0.0, 'N m', 1, -1e5, 1e5, False,
       'sleeve-side shaft torque T_s (drive motor) held constant'),
    _s('T_g', 0.0, 'N m', 1, -1e5, 1e5, False,
       'gear-side shaft torque T_g (drag or load) held constant'),
    _s('x_s_i', 0.0, 'm', 1, -1.0, 1.0, False,
       'start position x_s,i = back-end stop; must be below x0'),
    _s('v_s0', 0.0, 'm/s', 1, -10.0, 10.0, False, 'initial sleeve speed'),
    _s('xi0_deg', 0.0, 'deg', DEG, -360.0, 360.0, False, 'initial relative angle xi0 (Eq. 3)'),
    _s('dw0_rpm', 50.0, 'rpm', RPM, -1e5, 1e5, False, 'initial mismatch speed dw0 (Eq. 6)'),
    _s('omega_s0_rpm', 0.0, 'rpm', RPM, -1e5, 1e5, False, 'initial sleeve speed omega_s'),
    _s('start_engaged', False, '-', 1, None, None, False,
       'start in l4 at x0 + h_t (a shift out of this gear): both shafts at the common speed '
       'of omega_s0_rpm and dw0_rpm (momentum kept), the sleeve tooth in its gap (xi0 if '
       'xi0 mod the pitch is in [0, Phi_b], else the middle of that gap), v_s0 unused'),
    _s('omega_tol_rpm', 5.0, 'rpm', RPM, 0.0, 1000.0, True,
       'engagement tolerance on |dw| for g10 (Table 2 reads dw = 0)'),
    _s('contact', 'unilateral', '-', 1, None, None, False,
       'contact law: unilateral (the tooth as geometry: a flank met beyond x0 is a flank '
       'contact; springs never pull; passive) or printed (Eq. 19, 21 and Table 2 as '
       'printed: bilateral, face spring from x0, face impact until x_fed is covered)',
       ('unilateral', 'printed')),
    _s('output', 'drag', '-', 1, None, None, False,
       'gear side: drag (the gear of inertia J_g under T_g) or constant_speed (infinite load '
       'inertia: omega_g stays at omega_s0_rpm + dw0_rpm, an input; J_g and T_g unused)',
       ('drag', 'constant_speed')),
    _s('face_friction', 'coulomb', '-', 1, None, None, False,
       'face friction: coulomb mu r F_c sign(dw), or printed mu r (F_c - F_act) sign(dw)',
       ('coulomb', 'printed')),
    _s('t_end', 0.5, 's', 1, 0.0, 1e9, False,
       'simulated time to stop at; sim_node: 0 = run until stopped (its default); an offline '
       f'run (dogclutch simulate, sweep) needs 0 < t_end <= {OFFLINE_T_END:g} s'),
)
SPEC = {s.name: s for s in SPECS}


def offline_t_end(t_end, source):
    """
    Return ``t_end`` [s] if an offline run can go to it; else raise one line saying why.

    ``source`` says where it came from: ``'in FILE'`` (then the fix is to pass ``--t-end``),
    or the name it was given by (``'--t-end'``).
    """
    if 0.0 < t_end <= OFFLINE_T_END:
        return t_end
    if not math.isfinite(t_end):
        check_value('t_end', t_end)              # its one line for a value not finite
    in_file = source.startswith('in ')
    what = f'parameter t_end = {t_end:g} s {source}' if in_file else f'{source} {t_end:g} s'
    limit = f'0 < t_end <= {OFFLINE_T_END:g} s'
    why = (f'means run until stopped (sim_node); an offline run needs a time to stop at, {limit}'
           if t_end == 0.0 else
           f'is longer than an offline run goes: it needs {limit} (its work grows with t_end; '
           'docs/model.md, "Numerics")' if t_end > 0.0 else
           f'is not a time to stop at: an offline run needs {limit}')
    fix = ': pass --t-end S (e.g. --t-end 0.5)' if in_file else ''
    raise ParameterError(f'{what} {why}{fix}')


# Settings of sim_node itself (not of the model).  t_end here: 0 = run until stopped.
NODE_SPECS = (
    _s('rate_hz', 1000.0, 'Hz', 1, 10.0, 100000.0, False,
       'timer rate; each tick advances 1/rate_hz', read_only=True),
    _s('real_time_factor', 1.0, '-', 1, 0.0, 1000.0, False,
       '1 = wall clock, 10 = ten times faster, 0 = as fast as possible'),
    _s('idle_force', 0.0, 'N', 1, -1e5, 1e5, False,
       'actuator force while no valid command is fresh'),
    _s('command_timeout', 0.1, 's', 1, 0.0, 3600.0, True,
       'simulated time after which the last command no longer counts'),
    _s('max_force', 5000.0, 'N', 1, 0.0, 1e5, True, 'commands with |F| above this are rejected'),
    _s('max_torque', 10000.0, 'N m', 1, 0.0, 1e5, True,
       'joint_commands torques (sleeve, gear) with |T| above this are rejected'),
    _s('lockstep', False, '-', 1, None, None, False,
       'advance a tick only once the joint_commands answering the last state arrived',
       read_only=True),
    _s('lockstep_timeout', 1.0, 's', 1, 0.0, 3600.0, True,
       'wall time a lockstep tick waits for its command; then the last one holds (a miss)'),
    _s('tick_work_budget', 100000, '-', 1, 10, 100000000, False,
       'witness samples one tick may take; a tick that needs more pauses the plant (ERROR '
       'diagnostic) until ~/reset, so the node stays responsive'),
    # the model's t_end (one range), with the node's default: run until stopped
    replace(SPEC['t_end'], default=0.0,
            description='simulated time to stop at; 0 = run until stopped'),
    _s('exit_on_engaged', False, '-', 1, None, None, False,
       'stop the node once it engages (g10 into l4; not an engaged start); while a shift '
       "law's commands carry its phases (joint_commands frame_id), engaged one tick after "
       "its 'done'"),
    _s('start_paused', False, '-', 1, None, None, False,
       'start paused; ~/pause false starts the engagement (lets peers connect first)',
       read_only=True),
    _s('record', '', '-', 1, None, None, False,
       'directory of an MCAP bag to record to (must not exist); empty = no recording',
       read_only=True),
    _s('publish_clock', True, '-', 1, None, None, False, 'publish /clock with simulated time',
       read_only=True),
    _s('figures_max_ticks', 20000, '-', 1, 0, 100000000, False,
       "summary.json's shift-quality figures (read back from the finished bag, about 0.13 ms "
       'a tick) only for a recording of at most this many ticks; longer: dogclutch replay',
       read_only=True),
    _s('realtime_priority', 0, '-', 1, 0, 99, False,
       'SCHED_FIFO priority 1-99 of the tick thread (preemption by normal processes ends); '
       '0 = the normal scheduler', read_only=True),
)
NODE_SPEC = {s.name: s for s in NODE_SPECS}


def pitch(z):
    """Angular pitch phi = 2 pi / z [rad] of z teeth (Eq. 1)."""
    return 2.0 * math.pi / z


@dataclass(frozen=True)
class Params:
    """Validated parameters in SI units (rad, rad/s, m, N, kg)."""

    z: int
    Phi_b: float
    x0: float
    x_fed: float
    h_t: float
    r: float
    k: float
    d: float
    m: float
    J_g: float
    J_s: float
    k_t: float
    d_t: float
    mu: float
    mu_flank: float
    back_taper: float
    chamfer: float
    chamfer_depth: float
    F_act: float
    T_s: float
    T_g: float
    x_s_i: float
    v_s0: float
    xi0: float
    dw0: float
    omega_s0: float
    start_engaged: bool
    omega_tol: float
    contact: str
    output: str
    face_friction: str
    t_end: float

    @cached_property
    def phi(self):
        """Angular pitch phi = 2 pi / z [rad] (Eq. 1)."""
        return pitch(self.z)

    @cached_property
    def x_f(self):
        """Return the final position x_s,f = x0 + h_t [m]."""
        return self.x0 + self.h_t

    @cached_property
    def J_red(self):
        """Reduced inertia J_s J_g / (J_s + J_g) [kg m^2] of the relative rotation."""
        return self.J_s if self.held else self.J_s * self.J_g / (self.J_s + self.J_g)

    @cached_property
    def held(self):
        """Whether the gear is held at constant speed (output: constant_speed, J_g -> inf)."""
        return self.output == 'constant_speed'

    @cached_property
    def unilateral(self):
        return self.contact == 'unilateral'

    def replace(self, **si):
        """Return a copy with SI fields changed (validated again)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d.update(si)
        return Params(**d)._checked()

    def _checked(self):
        _cross_checks(self)
        return self


def _si_name(name):
    for suffix in ('_deg', '_rpm'):
        if name.endswith(suffix):
            return name[:-len(suffix)]
    return name


def _unit(spec):
    """`` unit`` after a value in a message; nothing for a unitless one (written '-')."""
    return '' if spec.unit == '-' else f' {spec.unit}'


def check_value(name, value, specs=None):
    """Validate one file-unit value; return it converted to SI. Raise ParameterError."""
    specs = SPEC if specs is None else specs
    spec = specs.get(name)
    if spec is None:
        raise ParameterError(f"unknown parameter '{name}' (known: {', '.join(specs)})")
    if isinstance(spec.default, bool):
        if not isinstance(value, bool):
            raise ParameterError(f"parameter '{name}' = {value!r} must be true or false")
        return value
    if isinstance(spec.default, str) and not spec.choices:
        if not isinstance(value, str):
            raise ParameterError(f"parameter '{name}' = {value!r} must be a string")
        return value
    if spec.choices:
        if value not in spec.choices:
            raise ParameterError(f"parameter '{name}' = {value!r} is not allowed: "
                                 f'must be {spec.range_text}')
        return value
    if isinstance(value, str):
        why = ('a double cannot hold it: ROS keeps a number that underflows or overflows as '
               'text' if out_of_double(value) else 'ROS reads a quoted value as a string')
        raise ParameterError(f"parameter '{name}' = {value!r} is text, not a number ({why})")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"parameter '{name}' = {value!r} is not a number")
    if spec.integer and math.isfinite(value) and value != int(value):
        raise ParameterError(f"parameter '{name}' = {value!r} must be an integer (a whole "
                             'number)')
    if not math.isfinite(value):
        raise ParameterError(f"parameter '{name}' = {value}{_unit(spec)} is not finite")
    bad = ((spec.lo is not None and (value < spec.lo or (spec.lo_open and value == spec.lo)))
           or (spec.hi is not None and value > spec.hi))
    if bad:
        raise ParameterError(f"parameter '{name}' = {value:g}{_unit(spec)} is out of range: "
                             f'must be {spec.range_text}')
    return int(value) if spec.integer else float(value) * spec.to_si


# rad/s: bound on the contact natural frequencies sqrt(k/m) and sqrt(k_t/J_red) (160 kHz).
# Real clutches stay below 3e5 rad/s; the stepping scans a stiff transient in steps of
# 0.5/omega, so this bound (with t_end and rate_hz bounded) makes every step finite.
OMEGA_MAX = 1e6


def _cross_checks(p):
    for w, what in ((math.sqrt(p.k / p.m), f"'k' = {p.k:g} N/m and 'm' = {p.m:g} kg"),
                    (math.sqrt(p.k_t / p.J_red),
                     f"'k_t' = {p.k_t:g} N m/rad, 'J_s' = {p.J_s:g} and 'J_g' = {p.J_g:g} "
                     'kg m^2')):
        if w > OMEGA_MAX:
            raise ParameterError(f'parameters {what} give a contact natural frequency of '
                                 f'{w:.3g} rad/s: must be <= {OMEGA_MAX:g} rad/s')
    if p.Phi_b >= p.phi:
        raise ParameterError(f"parameter 'Phi_b_deg' = {p.Phi_b / DEG:g} deg is out of range: "
                             f'must be < the pitch 360/z = {360.0 / p.z:g} deg (z = {p.z})')
    if p.x_fed >= p.h_t:
        raise ParameterError(f"parameter 'x_fed' = {p.x_fed:g} m is out of range: "
                             f'must be < h_t = {p.h_t:g} m')
    if p.back_taper > 0.0 and not p.unilateral:
        raise ParameterError(f"parameter 'back_taper_deg' = {p.back_taper / DEG:g} deg needs "
                             "'contact' = unilateral: the printed law has flat teeth")
    if p.back_taper > 0.0 and teeth.wedged(p):
        raise ParameterError(f"parameters 'back_taper_deg' = {p.back_taper / DEG:g} deg and "
                             f"'mu_flank' = {p.mu_flank:g} wedge the tapered flank with 'm' = "
                             f'{p.m:g} kg against J_red / r^2 = {p.J_red / p.r ** 2:g} kg: '
                             'friction would lock a slide with an unbounded normal force')
    _taper_checks(p)
    _chamfer_checks(p)
    if p.x_s_i >= p.x0:
        raise ParameterError(f"parameter 'x_s_i' = {p.x_s_i:g} m is out of range: "
                             f'must be < x0 = {p.x0:g} m')


def _taper_checks(p):
    if not taper.sides(p):
        return
    b_deg, o = p.back_taper / DEG, taper.root(p)
    if 2.0 * o >= p.phi - p.Phi_b:
        raise ParameterError(f"parameters 'back_taper_deg' = {b_deg:g} deg, 'h_t' = {p.h_t:g} m "
                             f"and 'r' = {p.r:g} m taper each flank {o / DEG:.4g} deg into a "
                             f'tooth {(p.phi - p.Phi_b) / DEG:.4g} deg wide (pitch - Phi_b): '
                             'must leave a tooth at its root (docs/model.md, decision 10)')
    w = max(o[0] for o in bevel_friction.oscillators(p, taper.incline(p)).values())
    if w > OMEGA_MAX:
        raise ParameterError(f"parameters 'k_t' = {p.k_t:g} N m/rad, 'back_taper_deg' = "
                             f"{b_deg:g} deg, 'm', 'J_s', 'J_g' and 'r' give the tapered "
                             f'flank contact a natural frequency of {w:.3g} rad/s: must be '
                             f'<= {OMEGA_MAX:g} rad/s')


def _chamfer_checks(p):
    """Refuse a tip bevel that is not one (angle without depth), too deep or too wide."""
    a_deg, c = p.chamfer / DEG, p.chamfer_depth
    if (a_deg > 0.0) != (c > 0.0):
        raise ParameterError(f"parameters 'chamfer_deg' = {a_deg:g} deg and 'chamfer_depth' = "
                             f'{c:g} m: a tip bevel needs both > 0 (both 0: flat tips)')
    if c == 0.0:
        return
    if not p.unilateral:
        raise ParameterError(f"parameter 'chamfer_depth' = {c:g} m needs 'contact' = "
                             'unilateral: the printed law has flat teeth')
    if bevel_friction.wedged(p):
        raise ParameterError(f"parameters 'chamfer_deg' = {a_deg:g} deg and 'mu_flank' = "
                             f"{p.mu_flank:g} wedge the bevel with 'm' = {p.m:g} kg against "
                             f'J_red / r^2 = {p.J_red / p.r ** 2:g} kg: friction would drive a '
                             'slide into the tooth against any normal force')
    if c >= p.h_t:
        raise ParameterError(f"parameter 'chamfer_depth' = {c:g} m is out of range: "
                             f'must be < h_t = {p.h_t:g} m')
    if abs(p.k_t - p.k * p.r ** 2) > 0.01 * p.k * p.r ** 2:
        raise ParameterError(f"parameter 'k_t' = {p.k_t:.7g} N m/rad must be k r^2 = "
                             f'{p.k * p.r ** 2:.7g} N m/rad (within 1 %) with chamfered tips: '
                             'face, bevel and flank are one tooth (docs/model.md, decision 11)')
    width = 2.0 * c / (p.r * math.tan(p.chamfer))
    if width >= p.phi - p.Phi_b:
        raise ParameterError(f"parameters 'chamfer_depth' = {c:g} m and 'chamfer_deg' = "
                             f'{a_deg:g} deg bevel {width / DEG:.4g} deg of a tooth '
                             f'{(p.phi - p.Phi_b) / DEG:.4g} deg wide (pitch - Phi_b): '
                             'must leave a face')
    u = bevel.reach(p)
    if u >= p.h_t:
        # l5 arms no end stop: its region must end before the front stop (its other end is
        # x0, above x_s_i, checked below)
        raise ParameterError(f"parameters 'chamfer_depth' = {c:g} m and 'chamfer_deg' = "
                             f'{a_deg:g} deg let the bevel contact, which arms no end stop, '
                             f'reach {u:.4g} m past x0 (until face or flank is nearer), '
                             f"to or past the front stop x0 + h_t, 'h_t' = {p.h_t:g} m: must "
                             f'be chamfer_depth < {c * p.h_t / u:.4g} m at this angle and h_t '
                             '(docs/model.md, decision 11)')
    w_t, w_h = (p.phi - p.Phi_b) * p.r, bevel.span(p)
    if 2.0 * w_h >= w_t:
        # a corner's switches do not see the other corner, nearer past the tooth's middle
        raise ParameterError(f"parameters 'h_t' = {p.h_t:g} m, 'r' = {p.r:g} m, 'z' = {p.z} "
                             f"and 'Phi_b_deg' = {p.Phi_b / DEG:g} deg give teeth chamfered "
                             f"('chamfer_depth' = {c:g} m) {w_t:.4g} m wide at r, but a "
                             "contact switched by one corner's features alone is held up to "
                             f'{w_h:.4g} m across (its flank pressed to the front stop; its '
                             f'bevel to the apex, {u * w_h / p.h_t:.4g} m), past the middle, '
                             'where the other corner is nearer: must be h_t < '
                             f'{p.h_t * w_t / (2.0 * w_h):.4g} m with these teeth '
                             '(docs/model.md, decision 11)')
    w = max(o[0] for o in bevel_friction.oscillators(p).values())
    if w > OMEGA_MAX:
        raise ParameterError(f"parameters 'k' = {p.k:g} N/m, 'chamfer_deg' = {a_deg:g} deg, "
                             f"'m', 'J_s', 'J_g' and 'r' give the bevel contact a natural "
                             f'frequency of {w:.3g} rad/s: must be <= {OMEGA_MAX:g} rad/s')


def defaults():
    """File-unit default values, name -> value."""
    return {s.name: s.default for s in SPECS}


def from_values(values):
    """Params from a mapping of file-unit values (missing ones take defaults)."""
    merged = defaults()
    merged.update(values)
    si = {_si_name(n): check_value(n, v) for n, v in merged.items()}
    return Params(**si)._checked()


def to_values(p):
    """File-unit mapping of Params (inverse of :func:`from_values`)."""
    out = {}
    for s in SPECS:
        v = getattr(p, _si_name(s.name))
        out[s.name] = v if s.choices or s.name == 'z' or isinstance(v, bool) else v / s.to_si
    return out


# Parameters rclpy declares on every node: not unknown in a file.
ROS_NAMES = ('use_sim_time', 'start_type_description_service')


def did_you_mean(name, names):
    """Return the text naming the one of ``names`` closest to an unknown ``name`` (or '')."""
    like = difflib.get_close_matches(name, sorted(names), n=1)
    return f' (did you mean {like[0]!r}?)' if like else ''


def file_values(path, node='/sim_node', warn=None, known=()):
    """
    Known values (file units) a ROS 2 parameter file gives ``node``, read as rcl reads it.

    The sections whose key matches the fully qualified name apply, in file order (see
    :mod:`.param_file`).  Known: the model's and sim_node's tables, rclpy's own and the
    names ``known`` adds (another node's table).  A name none knows (a typo) is an error,
    or, given ``warn``, passed to it (a node, which rcl would let ignore it); a file that
    gives the node nothing, or nothing known, is an error.
    """
    node = node if node.startswith('/') else '/' + node
    vals = node_values(path, node)
    names = {*SPEC, *NODE_SPEC, *ROS_NAMES, *known}
    ok = {n: v for n, v in vals.items() if n in names or n.startswith('qos_overrides.')}
    unknown = [n for n in vals if n not in ok]
    if not ok:
        raise ParameterError(f'parameter file {path} sets no parameter of {node}' +
                             (f" (unknown: {', '.join(unknown)})" if unknown else ''))
    if unknown:
        what = (f'parameter file {path}: {node} has no parameter '
                + ', '.join(repr(n) for n in unknown) + did_you_mean(unknown[0], names))
        if warn is None:
            raise ParameterError(what)
        warn(what + ' (ignored)')
    return ok


def load_file(path, node='/sim_node', warn=None, known=()):
    """
    Model values of a parameter file (:func:`file_values`), for :func:`from_values`.

    Values of sim_node's own settings are checked too, so a file sim_node refuses is refused
    here (``t_end`` is the model's: an offline run has one).
    """
    vals = file_values(path, node, warn, known)
    for n, v in vals.items():
        if n in NODE_SPEC and n not in SPEC:
            check_value(n, v, NODE_SPEC)
    return {n: v for n, v in vals.items() if n in SPEC}
