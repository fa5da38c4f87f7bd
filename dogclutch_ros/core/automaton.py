"""
The hybrid automaton of Aljawabrah & Lovas (2023): locations l1-l4, guards g1-g10.

The continuous state is kept in three channels (SI units):

- axial: sleeve position ``x`` [m] and speed ``v`` [m/s];
- relative: ``xi = theta_g - theta_s`` [rad] (Eq. 3, unwrapped) and ``dw`` [rad/s] (Eq. 6);
- common: ``th_c = (J_s theta_s + J_g theta_g) / (J_s + J_g)`` [rad] and ``w_c`` [rad/s].

The shaft torques ``T_s`` (sleeve side) and ``T_g`` (gear side) [N m] drive the common
channel (``J w_c' = T_s + T_g``) and the relative one; contact torques are internal and
cancel in the common channel.  Contacts (face, end stops, flanks) carry a flag saying
whether their spring-damper is pressing; see ``docs/model.md`` for the geometry and the
decisions.

Dynamics, witnesses and jumps are written once for one state or a batch of them: ``xp`` is
:data:`~dogclutch_ros.core.xp.SCALAR` or :data:`~dogclutch_ros.core.xp.ARRAY`.  Those the
Simulator steps are marked :func:`~dogclutch_ros.core.xp.rule`: on floats (SCALAR) they run
the same source compiled for floats.
"""
import math
from typing import NamedTuple

from . import bevel, taper, teeth
from .xp import rule, SCALAR

L1, L2, L3, L4, L5, L6, L7 = 1, 2, 3, 4, 5, 6, 7
LOCATION_NAMES = {L1: 'free flight', L2: 'face contact', L3: 'side contact', L4: 'engaged',
                  L5: 'bevel contact', L6: 'side contact on a tapered flank',
                  L7: 'held at a tapered flank root'}


class State(NamedTuple):
    """
    Hybrid state: time [s], channels (see module doc), location and contact flags.

    ``ax_on``: the axial spring (face in l2, an end stop in l1/l3) is pressing.
    ``rel_on``: the flank spring of l3 is pressing; ``xi_c0`` [rad] is the flank angle where
    the side contact began (Eq. 21) and ``side`` is +1 (leading flank, g2/g4) or -1 (g3/g5).
    A unilateral spring that let go keeps its surface where it was (``d_y`` [m], ``y_t``
    [rad] deep) until the parts leave the contact zone: pressing again starts from there,
    so no spring energy appears or vanishes at a re-press (docs/model.md, passivity).
    ``sx``: under flank friction, the direction the sleeve slides at ``v = 0`` (+1, -1, or 0:
    stuck); off ``v = 0`` it is sign(v) (:func:`axial_sign`).  On a pressed bevel (l5) with
    ``mu_flank > 0`` it is the slip direction along the bevel, sign(t . q') (0: stuck;
    bevel.slide_or_stick).
    """

    t: float
    x: float
    v: float
    xi: float
    dw: float
    th_c: float
    w_c: float
    loc: int = L1
    ax_on: bool = False
    rel_on: bool = False
    xi_c0: float = 0.0
    side: int = 0
    d_y: float = 0.0
    y_t: float = 0.0
    sx: int = 0


# The continuous part of a State, its first fields in this order (moved below relies on it)
FLOW = ('t', 'x', 'v', 'xi', 'dw', 'th_c', 'w_c')
if State._fields[:len(FLOW)] != FLOW:
    raise ImportError('State must begin with the fields of FLOW')


def moved(s, t, x, v, xi, dw, th_c, w_c):
    """
    Return ``s`` at time t [s] with its channels moved there, its discrete part kept.

    ``s._replace`` of the FLOW fields, in a third of its time (~1.5 us saved a segment: the
    Simulator's every segment ends with one).
    """
    return State(t, x, v, xi, dw, th_c, w_c, *s[len(FLOW):])


class Inputs(NamedTuple):
    """
    Inputs held over a step: actuator force ``F`` [N], shaft torques ``T_s``, ``T_g`` [N m].

    With what they do to the rotation [rad/s^2]: ``a_rel``, the free ``dw'`` (Eq. 23-24),
    and ``a_c``, the common ``w_c'`` (:func:`inputs` makes them).
    """

    F: float
    T_s: float
    T_g: float
    a_rel: float
    a_c: float


def inputs(p, F, T_s=0.0, T_g=0.0):
    """
    Return :class:`Inputs` of force F [N] and torques T_s, T_g [N m].

    With the gear held at constant speed (``p.held``, J_g -> infinity) T_g does nothing:
    ``a_rel = -T_s / J_s`` and the common channel (the gear) does not accelerate.
    """
    if p.held:
        return Inputs(F, T_s, T_g, -T_s / p.J_s, 0.0)
    return Inputs(F, T_s, T_g, T_g / p.J_g - T_s / p.J_s, (T_s + T_g) / (p.J_s + p.J_g))


def initial_state(p, xi0=None, dw0=None):
    """
    State at t = 0 from the parameters' initial conditions (sleeve at x_s,i).

    With ``start_engaged`` the run starts in l4 at x0 + h_t instead, at rest axially, both
    shafts at the momentum-weighted common speed (dw = 0, as g10 leaves them).

    ``xi0`` [rad] and ``dw0`` [rad/s] replace the parameters' (arrays for a batch).
    """
    xi0 = p.xi0 if xi0 is None else xi0
    dw0 = p.dw0 if dw0 is None else dw0
    w_s = p.omega_s0
    w_g = w_s + dw0
    J = p.J_s + p.J_g
    # held gear (J_g -> infinity): th_c and w_c are the gear's
    w_c = w_g if p.held else (p.J_s * w_s + p.J_g * w_g) / J

    def th_c(xi):
        return xi if p.held else (p.J_g * xi) / J
    if p.start_engaged:
        # locked as g10 locks: the common speed keeps the momentum, dw = 0; the sleeve
        # tooth must sit in a gap (arithmetic only, so a batch's arrays pass too)
        w = xi0 % p.phi
        outside = w > p.Phi_b
        xi = xi0 + (0.5 * p.Phi_b - w) * outside
        return State(0.0, p.x_f, 0.0, xi, 0.0 * dw0, th_c(xi), w_c + 0.0 * dw0, L4)
    return State(0.0, p.x_s_i, p.v_s0, xi0, dw0,
                 th_c(xi0),                      # theta_s = 0, theta_g = xi0
                 w_c)


def sleeve_gear(s, p):
    """``(theta_s, omega_s, theta_g, omega_g)`` [rad, rad/s] of a state."""
    if p.held:                                   # the common channel is the gear
        return s.th_c - s.xi, s.w_c - s.dw, s.th_c, s.w_c
    J = p.J_s + p.J_g
    return (s.th_c - p.J_g / J * s.xi, s.w_c - p.J_g / J * s.dw,
            s.th_c + p.J_s / J * s.xi, s.w_c + p.J_s / J * s.dw)


@rule
def wrap(xi, phi, xp=SCALAR):
    """``xi'+`` in [0, phi) [rad] (Eq. 4-5)."""
    w = xi % phi
    return xp.where(w >= phi, 0.0, w)            # a tiny negative xi rounds up to phi


def stage(s, p):
    """Positional stage 1-4 of the engagement (section 3.1)."""
    if s.loc == L4:
        return 4
    if s.x < p.x0:
        return 1
    return 2 if s.x < p.x0 + p.x_fed else 3


@rule
def stop_level(s, p, xp=SCALAR):
    """Level [m] of the axial contact that can press in this state (face x0 or end stop)."""
    return xp.where(s.loc == L2, p.x0, xp.where(s.x < p.x0, p.x_s_i, p.x_f))


@rule
def stop_sign(s, p, xp=SCALAR):
    """+1 where pressing means x above the level (face, front stop), -1 at the back stop."""
    return xp.where((s.loc == L2) | xp.not_(s.x < p.x0), 1.0, -1.0)


def face_force(x, v, p):
    """Face contact force F_c = k (x_s - x0) + d x_s' [N] (Eq. 14, 19)."""
    return p.k * (x - p.x0) + p.d * v


def side_torque(xi, dw, xi_c0, p):
    """Side contact torque T_c = k_t (xi - xi'0) + d_t dw [N m] (Eq. 21)."""
    return p.k_t * (xi - xi_c0) + p.d_t * dw


def spring_law(p, L, sg=1.0):
    """
    Axial contact force ``sg (k (x - L) + d x')`` as ``(a, b, c)`` of ``a x + b x' - c`` [N].

    The face (Eq. 14, 19; L = x0) and the end stops (L = x0 + h_t, sg = +1; L = x_s,i,
    sg = -1) share this law; witnesses and peaks are written with it.
    """
    return sg * p.k, sg * p.d, sg * p.k * L


def flank_law(p, xi_c0, side):
    """Flank torque ``side * T_c`` of Eq. 21 as ``(a, b, c)`` of ``a xi + b dw - c`` [N m]."""
    return side * p.k_t, side * p.d_t, side * p.k_t * xi_c0


def normal_force(s, p, F):
    """Return the normal force [N] of the face friction (Eq. 26-27); 0 off the face."""
    F_c = face_force(s.x, s.v, p)
    N = F_c if p.face_friction == 'coulomb' else F_c - F
    return N if (s.loc == L2 and s.ax_on) else 0.0


@rule
def holds(s, p, u, xp=SCALAR):
    """Face friction can hold the relative torque J_red a_rel at rest (|.| <= mu r N)."""
    a_rel = u.a_rel
    F_c = face_force(s.x, s.v, p)
    N = F_c if p.face_friction == 'coulomb' else F_c - u.F
    return abs(p.J_red * a_rel) <= p.mu * p.r * xp.maximum(N, 0.0)


@rule
def rest_side(s, p, u, xp=SCALAR):
    """On a pressing face with dw = 0: 0 where the friction holds, else the slip direction."""
    a_rel = u.a_rel
    slip = xp.where(a_rel > 0.0, 1, xp.where(a_rel < 0.0, -1, 0))
    return xp.where(holds(s, p, u, xp), 0, slip)


def settle(s, p, u):
    """
    Return the state as the inputs ``u`` of a new step find it (one state, not a batch).

    Inputs change only between steps; a face at rest (l2, dw = 0) sticks or slips by them,
    and so do a sleeve at rest (v = 0) under flank friction and a bevel stuck under friction
    (bevel.settle); a sleeve sliding on a tapered flank is set onto the flank they load
    (teeth.onto_flank).
    """
    if s.loc == L2 and s.ax_on and s.dw == 0.0:
        return s._replace(side=rest_side(s, p, u))
    if s.loc == L5:                               # a stuck bevel (bevel.settle)
        return bevel.settle(s, p, u)
    if s.loc == L6 or s.loc == L7:                # tapered flanks (taper.settle)
        return taper.settle(s, p, u)
    if s.v == 0.0 and flank_friction(s, p):
        return s._replace(sx=axial_rest(s, p, u))
    if s.loc == L4 and teeth.tapered(p):          # a torque reversal loads the other flank
        return teeth.onto_flank(s, p, u.a_rel)
    return s


@rule
def flank_friction(s, p, xp=SCALAR):
    """
    Where flank friction acts on the sleeve: the flank spring presses (l3) or engaged (l4).

    Only with the unilateral law (a printed flank spring can pull, so ``|T_c|`` would switch
    with its sign); in l3 only with ``mu_flank > 0``.  Engaged it acts with ``mu_flank = 0``
    too, as a limit of 0: frictionless flanks hold no pull, so a pull slides the sleeve out
    (docs/model.md, decision 9).  While an end stop presses it takes the axial load and the
    friction is left out (docs/model.md, flank friction).
    """
    if not sliding(p):
        return False
    l3 = (s.loc == L3) & s.rel_on & xp.not_(s.ax_on) if p.mu_flank > 0.0 else False
    return l3 | (s.loc == L4)


def sliding(p):
    """
    Return whether the engaged sleeve can slide back: under the unilateral law it can.

    Friction (mu_flank) or a back-taper only set how hard it holds; frictionless flat
    flanks hold no pull (docs/model.md, decision 9).  The printed law keeps the paper's lock.
    """
    return p.unilateral


def _slides(p, xp, *states):
    """
    Return whether the sliding sleeve's parts (flank friction, g11) apply to ``states``.

    Those of :func:`sliding`; without flank friction only an engaged sleeve slides, so one
    state (floats) that is not and does not become engaged skips them: a 1 kHz step in
    l1-l3 pays nothing for them.  Rows (a batch) take them all.
    """
    if not sliding(p):
        return False
    if p.mu_flank > 0.0 or xp is not SCALAR:
        return True
    for st in states:           # a loop, not any() of a generator: 3 calls a segment
        if st.loc == L4:
            return True
    return False


@rule
def flank_normal(s, p, u, xp=SCALAR):
    """
    Return the normal force N = |T_c| / r [N] between the flanks the sleeve slides along.

    In l3 ``|T_c| = side T_c`` of Eq. 21 while the flank spring presses; engaged (l4) the
    torque the teeth pass between the bodies under T_s, T_g, ``|J_red a_rel|`` (from
    J_s w_s' = T_s - T_c, J_g w_g' = T_g + T_c with w_s' = w_g').  Elsewhere 0.
    """
    fa, fb, fc = flank_law(p, s.xi_c0, s.side)
    return xp.where((s.loc == L3) & s.rel_on, (fa * s.xi + fb * s.dw - fc) / p.r,
                    xp.where(s.loc == L4, abs(p.J_red * u.a_rel) / p.r, 0.0))


@rule
def axial_sign(s, xp=SCALAR):
    """Direction of axial sliding under flank friction: sign(v), at v = 0 the kept ``sx``."""
    return xp.where(s.v != 0.0, xp.copysign(1.0, s.v), 1.0 * s.sx)


@rule
def axial_rest(s, p, u, xp=SCALAR):
    """
    At v = 0 under flank friction: 0 where it holds (|F_act| <= mu_flank N), else sign(F_act).

    Engaged on the front stop (l4, x_s >= x0 + h_t) the stop takes a push: only a pull
    beyond the friction limit moves the sleeve.
    """
    lim = p.mu_flank * flank_normal(s, p, u, xp)
    F = u.F
    slip = xp.where(F > lim, 1, xp.where(F < -lim, -1, 0))
    if teeth.tapered(p):
        slip = xp.where(s.loc == L4, teeth.rest_slip(p, u.a_rel, F, xp), slip)
    return xp.where((s.loc == L4) & (s.x >= p.x_f) & (slip > 0), 0, slip)


@rule
def slip_sign(s, p, u, xp=SCALAR):
    """
    Return the direction of face sliding (+1, -1, or 0: stuck).

    sign(dw); at dw = 0 on a pressing face the slip direction kept in ``side`` (State),
    off it the torque's direction.
    """
    a_rel = u.a_rel
    return xp.where(s.dw != 0.0, xp.copysign(1.0, s.dw),
                    xp.where(s.ax_on, 1.0 * s.side,
                             xp.where(a_rel == 0.0, 0.0, xp.copysign(1.0, a_rel))))


def contact_outputs(s, p, u):
    """
    Return ``(F_c, T_c, T_s)`` acting now: face force [N], flank torque [N m], sleeve torque.

    T_s is the contact torque on the sleeve (the gear gets -T_s): the flank torque in l3,
    the face friction of Eq. 26-27 (by ``face_friction``) in l2, else 0.
    """
    if s.loc == L5:
        return bevel.contact_outputs(s, p, u)
    if s.loc == L6:
        return taper.contact_outputs(s, p, u)
    if s.loc == L7:                                # held at the root: the flat flank's
        return contact_outputs(taper.flat(s), p, u)
    F_c = face_force(s.x, s.v, p) if (s.loc == L2 and s.ax_on) else 0.0
    if s.loc == L3 and s.rel_on:
        T_c = side_torque(s.xi, s.dw, s.xi_c0, p)
        return F_c, T_c, T_c
    if F_c:
        sgn = slip_sign(s, p, u)
        if sgn:
            return F_c, 0.0, p.mu * p.r * normal_force(s, p, u.F) * sgn
        a_rel = u.a_rel
        return F_c, 0.0, p.J_red * a_rel      # sticking: friction holds the relative torque
    return F_c, 0.0, 0.0


def oscillators(p):
    """``(w, zeta)`` [rad/s, -] of the axial contact spring (Eq. 14, 19) and the flank's (21)."""
    return ((math.sqrt(p.k / p.m), p.d / (2.0 * math.sqrt(p.k * p.m))),
            (math.sqrt(p.k_t / p.J_red), p.d_t / (2.0 * math.sqrt(p.k_t * p.J_red))))


class Axial(NamedTuple):
    """
    The axial channel ``x(t) = p0 + p1 t + p2 t^2 + kappa e(t) + kappa_fl f(t)`` [m].

    ``e`` is the axial spring's transient from ``(e0, ed0)`` [m, m/s] (Eq. 14, 19); ``f`` the
    flank spring's (:class:`Relative`), which the sleeve rides on under flank friction.
    """

    p0: float
    p1: float
    p2: float
    kappa: float
    e0: float
    ed0: float
    kappa_fl: float


class Relative(NamedTuple):
    """
    The relative channel ``xi(t) = p0 + p1 t + p2 t^2 + kappa_ax e(t) + kappa_fl f(t)`` [rad].

    ``e`` is the axial transient (:class:`Axial`; face friction, Eq. 26-27), ``f`` the flank
    spring's from ``(f0, fd0)`` [rad, rad/s] (Eq. 21).
    """

    p0: float
    p1: float
    p2: float
    kappa_ax: float
    kappa_fl: float
    f0: float
    fd0: float


@rule
def channels(s, p, u, xp=SCALAR):
    """
    Exact trajectories of both channels from ``s`` with the inputs ``u`` held.

    Each is ``q(t) = p0 + p1 t + p2 t^2 + kappa e(t)`` with ``e`` a transient of one of the
    :func:`oscillators` started at ``(e0, e0')``.  Returns ``(Axial, Relative)``; kappa_ax
    multiplies the axial transient, kappa_fl the flank's.

    While pressing, face and both stops obey m x'' + d x' + k (x - L) = F (Eq. 14, 19).  Face
    friction (Eq. 26-27, l2) couples dw to the axial spring: J_red dw' = J_red a_rel -
    mu r N sign(dw) with N = F_c = F - m x'' (coulomb), so int N = F t - m (v - v0) and xi
    is a parabola plus (mu r m / J_red) times the axial transient; 'printed' uses F_c - F,
    without the F t term.  The flank (Eq. 21, 29-30): J_red xi'' + d_t xi' + k_t (xi - xi'0)
    = J_red a_rel.  Flank friction (:func:`flank_friction`) on the sliding sleeve couples x
    to the flank the same way: m x'' = F - mu_flank sx side T_c / r with side T_c = J_red
    (a_rel - xi''), so x is a parabola plus (mu_flank sx side J_red / (r m)) times the
    flank transient; engaged, N is constant and x a parabola; stuck (sx = 0), x stays.
    """
    if xp is SCALAR and s.loc == L5:                # chamfered tips (bevel.py)
        return bevel.channels(s, p, u)
    if xp is SCALAR and (s.loc == L6 or s.loc == L7):   # a tapered flank's side contact
        return taper.channels(s, p, u)
    w, loc, x, v, xi, dw = xp.where, s.loc, s.x, s.v, s.xi, s.dw
    F = u.F
    a_rel = u.a_rel
    l4 = loc == L4
    on = s.ax_on & xp.not_(l4)
    qe = stop_level(s, p, xp) + F / p.k
    still = on | l4
    ax = Axial(w(on, qe, x), w(still, 0.0, v), w(still, 0.0, 0.5 * (F / p.m)),
               w(on, 1.0, 0.0), w(on, x - qe, 0.0), w(on, v, 0.0), 0.0)
    flank = (loc == L3) & s.rel_on
    sgn = slip_sign(s, p, u, xp)
    face = (loc == L2) & on
    friction = face & (sgn != 0.0)
    stuck = face & (sgn == 0.0)
    c_f = p.mu * p.r * sgn / p.J_red
    kappa = c_f * p.m
    p2 = 0.5 * (a_rel - c_f * F) if p.face_friction == 'coulomb' else 0.5 * a_rel + 0.0 * c_f
    xi_eq = s.xi_c0 + p.J_red * a_rel / p.k_t
    rel = Relative(w(flank, xi_eq, w(friction, xi + kappa * (qe - x), xi)),
                   w(flank | l4 | stuck, 0.0, w(friction, dw - kappa * v, dw)),
                   w(friction, p2, w(flank | l4 | stuck, 0.0, 0.5 * a_rel + 0.0 * dw)),
                   w(friction, kappa, 0.0), w(flank, 1.0, 0.0),
                   w(flank, xi - xi_eq, 0.0), w(flank, dw, 0.0))
    if _slides(p, xp, s):
        fr = flank_friction(s, p, xp)
        sx = axial_sign(s, xp)
        slide = fr & (sx != 0.0)
        side3 = slide & (loc == L3)
        c_x = p.mu_flank * sx * s.side * p.J_red / (p.r * p.m)     # m/rad: x per flank xi
        F_fr = p.mu_flank * sx * abs(p.J_red * a_rel) / p.r          # N: engaged (l4)
        ax = Axial(w(side3, x - c_x * (xi - xi_eq), ax.p0),
                   w(slide, w(side3, v - c_x * dw, v), w(fr, 0.0, ax.p1)),
                   w(slide, 0.5 * w(side3, F / p.m - c_x * a_rel, (F - F_fr) / p.m),
                     w(fr, 0.0, ax.p2)),
                   ax.kappa, ax.e0, ax.ed0, w(side3, c_x, 0.0))
    if teeth.tapered(p):
        # engaged on a tapered flank the slide is along it: x and xi are parabolas
        slide4 = (loc == L4) & (axial_sign(s, xp) != 0.0)
        lk = teeth.lock(p, a_rel, F, axial_sign(s, xp), xp)
        ax = ax._replace(p1=w(slide4, v, ax.p1), p2=w(slide4, 0.5 * lk.acc_x, ax.p2))
        rel = rel._replace(p1=w(slide4, dw, rel.p1), p2=w(slide4, 0.5 * lk.acc_xi, rel.p2))
    return ax, rel


# Witness slots: each location arms some of them (Table 2 and the contact flags).  A witness
# is ``g = a q + b q' - c`` on its slot's channel (0 axial, 1 relative); its event is g
# crossing zero upward, and its tag says which jump follows (0: the slot is not armed).
# The first slot (the sleeve sticking under flank friction) bounds the other axial ones.
SLOT_CHANNEL = (0, 0, 0, 0, 0, 1, 1, 1)
(BOUNDARY, X0_UP, G45, G8, G9, XF_PRESS, XI_PRESS, AX_CONTACT, AX_RELEASE, AX_EXIT,
 FLANK_IN, G6, G7, STICK, REL_CONTACT, REL_RELEASE, SLIP, AX_STICK, AX_SLIP, REVERSE,
 L4_STOP, PULL_OUT) = range(1, 23)
G11 = 11           # l4 -> l1: pulled out (not in Table 2; docs/model.md, decision 9)
V_STICK = 1e-12    # m/s: sliding sticks once v has come this far through 0 (docs/model.md)
W_STICK = 1e-12    # rad/s: and a face slipping once dw has (the same rule, decision 3)


class Witness(NamedTuple):
    """``g = a q + b q' - c`` on one channel; an event when it crosses zero upward."""

    a: object
    b: object
    c: object
    tag: object


@rule
def witnesses(s, p, u, xp=SCALAR):
    """
    Armed witnesses of ``s``: eight :class:`Witness`, one per slot (``SLOT_CHANNEL``).

    Slots: the sliding sleeve sticking under flank friction (v through 0); x rising through
    a boundary (x0 in stage 1, x0 + x_fed for the stage; engaged under flank friction, back
    on the front stop); x falling through one (g8, g9; engaged, out of the gear at x0); the
    axial spring (face in l2, end stops in l1 and l3: pressing, letting go); leaving an end
    stop's zone, or slipping after the face stuck; the upper flank or gap edge xi reaches
    (g1-g3, g6) or g7; the lower flank edge in l1, face sticking (dw to 0) or the flank
    spring of l3; in l3 under flank friction a stuck sleeve slipping (mu_flank N falls to
    |F_act|) or a sliding one's net force changing sign.  A unilateral spring lets go when
    its force comes to 0; a printed one never does.  Without flank friction the first and
    last slots are not armed.
    """
    w, x, dw, loc, on = xp.where, s.x, s.dw, s.loc, s.ax_on
    l1, l2, l3 = loc == L1, loc == L2, loc == L3
    xfed = p.x0 + p.x_fed
    below = x < p.x0
    inside = xp.not_(below) & (x < xfed)
    uni = p.unilateral
    # stage boundaries, and leaving the overlap (g8 face, g9 flank) or the face edge (g45).
    # Exactly on x0 in l1 (a step ended as the sleeve reached it, its event a rounding
    # later) x0 is still to be met: moving in, the start rule takes it now (g1 over a
    # tooth); moving out, the boundary below does
    to_x0 = below | (l1 & (x == p.x0))
    up = Witness(1.0, 0.0, w(to_x0, p.x0, xfed),
                 w(l1, w(to_x0, X0_UP, w(inside, BOUNDARY, 0)),
                   w(l2, 0 if uni else G45, w(l3 & inside, BOUNDARY, 0))))
    down = Witness(-1.0, 0.0, w(l1 & inside | l2 | (l3 & inside & uni), -p.x0, -xfed),
                   w(l1, w(below, 0, BOUNDARY), w(l2, G8, w(l3, w(inside | (not uni), G9,
                                                                  BOUNDARY), 0))))
    # axial spring: the face in l2, else the end stop on this side of x0
    L = stop_level(s, p, xp)
    sg = stop_sign(s, p, xp)
    stops = l1 | l3
    ka, kb, kc = spring_law(p, L, sg)
    zone = sg * (x - L) > 0.0                    # inside the contact zone
    press = xp.not_(on) & (l2 | stops)
    # not pressing: press where x meets the surface, kept d_y deep after a release
    printed_face = l2 & (not uni)
    # pressed for good (under F_act alone), a spring's release is no event: on a stop at
    # x0 + h_t a push below ~1e-4 N is within the rounding of its witness's k x_s
    held = on & (l1 | l2 | (l3 & (p.mu_flank == 0.0))) & pressed_for_good(s, p, u, L, sg, xp)
    spring = Witness(w(on, -ka, w(printed_face, ka, sg)), w(on, -kb, w(printed_face, kb, 0.0)),
                     w(on, -kc, w(printed_face, kc, sg * L + s.d_y)),
                     w(on, w(held, 0, AX_RELEASE) if uni else 0,
                       w(press, w(l2, AX_CONTACT, w(sg > 0.0, XF_PRESS, XI_PRESS)), 0)))
    exits = stops & zone & xp.not_(on)
    # l2 while stuck: slip when the friction limit mu r N falls below the relative torque
    a_rel = u.a_rel
    T_rel = abs(p.J_red * a_rel)
    sticking = l2 & on & (dw == 0.0) & (T_rel != 0.0) & (s.side == 0)
    fr = p.mu * p.r
    Ncoef = (fr * p.k, fr * p.d, fr * (p.k * p.x0 + (0.0 if p.face_friction == 'coulomb'
                                                     else u.F)))
    leave = Witness(w(sticking, -Ncoef[0], -sg), w(sticking, -Ncoef[1], 0.0),
                    w(sticking, -Ncoef[2] - T_rel, -sg * L),
                    w(exits, AX_EXIT, w(sticking, SLIP, 0)))
    # relative: in l1 beyond x0 both flanks of the gap; in l2 the gap; in l3 g7
    xw = wrap(s.xi, p.phi, xp)
    sgn = slip_sign(s, p, u, xp)
    pos = sgn > 0.0
    zone_l1 = l1 & xp.not_(below)
    xt = w(xw <= 0.5 * p.Phi_b, xw + p.phi, xw)      # on a tooth: xi'+ in [Phi_b, phi]
    base = s.xi - w(l2, xt, in_gap(xw, p, xp))
    sd = 1.0 * s.side
    moving2 = l2 & (sgn != 0.0)
    upper = Witness(w(l3, -sd, w(l2, sgn, 1.0)), 0.0,
                    w(l3, -sd * s.xi_c0, w(l2, sgn * (base + w(pos, p.phi, p.Phi_b)),
                                           base + p.Phi_b)),
                    w(zone_l1, FLANK_IN, w(moving2, G6, w(l3, G7, 0))))
    fa, fb, fc = flank_law(p, s.xi_c0, sd)
    rf = w(s.rel_on, -1.0, 1.0)
    fric = l2 & on & (sgn != 0.0)
    press_t = l3 & xp.not_(s.rel_on) & uni
    c_t = sd * s.xi_c0 + s.y_t
    second = Witness(w(zone_l1, -1.0, w(fric, 0.0, w(press_t, sd, rf * fa))),
                     w(zone_l1 | press_t, 0.0, w(fric, -sgn, rf * fb)),
                     w(zone_l1, -base, w(fric, W_STICK, w(press_t, c_t, rf * fc))),
                     w(zone_l1, FLANK_IN, w(fric, STICK, w(
                         l3, w(s.rel_on, REL_RELEASE if uni else 0, REL_CONTACT), 0))))
    if bevel.chamfered(p):                          # the band, the face's edges, l5
        up, down, upper, second = bevel.slots(s, p, up, down, upper, second)
        if s.loc == L5:
            spring, leave = _NONE, _NONE
    if taper.sides(p):                              # tapered flanks in l1, l3, l6, l7
        up, down, upper, second = taper.slots(s, p, u, up, down, upper, second)
        if s.loc == L7:                             # the hold's are lines (taper.lines)
            return _NONE, _NONE, _NONE, _NONE, _NONE, _NONE, _NONE, _NONE
        if s.loc == L6:
            return _NONE, up, down, _NONE, _NONE, _NONE, _NONE, _NONE
    if not _slides(p, xp, s):
        return _NONE, up, down, spring, leave, upper, second, _NONE
    fr = flank_friction(s, p, xp)
    l4f = fr & (loc == L4)
    up = Witness(up.a, up.b, w(l4f, p.x_f, up.c), w(l4f, L4_STOP, up.tag))
    down = Witness(down.a, down.b, w(l4f, -p.x0, down.c), w(l4f, PULL_OUT, down.tag))
    # v through 0, a hair past it: a sleeve just set sliding from rest is not stuck at once
    # by the rounding of its (zero) acceleration
    sx = axial_sign(s, xp)
    stick = Witness(0.0, -sx, V_STICK, w(fr & (sx != 0.0), AX_STICK, 0))
    # l3: a stuck sleeve slips when mu_flank N falls to |F_act|; a sliding one has its net
    # force sx F_act - mu_flank N change sign (REVERSE), so between events v keeps its sign
    # and its rate of change, and every axial witness is monotone (Channel.first_event)
    fl3 = fr & l3
    m_r = p.mu_flank / p.r
    held = fl3 & (sx == 0.0) & (u.F != 0.0)
    ga, gb, gc = m_r * fa, m_r * fb, m_r * fc + sx * u.F      # mu_flank N - sx F_act
    g_now = ga * s.xi + gb * s.dw - gc
    T_c = sd * (fa * s.xi + fb * s.dw - fc)
    g_rate = ga * s.dw + gb * (a_rel - T_c / p.J_red)
    near = abs(g_now) <= 1e-12 * (abs(ga * s.xi) + abs(gb * s.dw) + abs(gc))
    o = w(held, -1.0, w(w(near, g_rate > 0.0, g_now > 0.0), -1.0, 1.0))
    fric = Witness(o * ga, o * gb, w(held, -m_r * fc - abs(u.F), o * gc),
                   w(held, AX_SLIP, w(fl3 & (sx != 0.0), REVERSE, 0)))
    return stick, up, down, spring, leave, upper, second, fric


_NONE = Witness(0.0, 0.0, 0.0, 0)


def blocked(loc, dw, a_rel=0.0):
    """
    Resting on a face (l2) with the mismatch dw [rad/s] stuck at zero, for good.

    ``a_rel`` [rad/s^2] is the relative acceleration the shaft torques give (Inputs): with
    one the face may still slip (stick/slip, Eq. 26-27), so a run is not ended there; at
    the end of a run (default 0) a face stick is the outcome 'blocked' whatever the torque.
    A run ends there only once the face is :func:`at_rest`.
    """
    return (loc == L2) & (dw == 0.0) & (a_rel == 0.0)


def at_rest(s, p, u, xp=SCALAR):
    """
    Tell whether the face holds the sleeve for good: its force can no longer come to 0.

    Below F_act the face neither lets go nor is left (g8, :func:`pressed_for_good`).  While
    an impact still bounces or compresses it is not at rest (docs/model.md, decision 3).
    """
    return (s.loc == L2) & pressed_for_good(s, p, u, p.x0, 1.0, xp)


@rule
def pressed_for_good(s, p, u, L, sg, xp=SCALAR):
    """
    Tell whether the pressed axial spring at ``L`` [m] (sign ``sg``) can no longer let go.

    Pushed by F_act alone (the face, an end stop; not under flank friction), its force
    ``sg (F_act + k e + d e')`` [N] has ``e`` [m] the axial transient about ``L + F_act /
    k`` (Eq. 14, 19, spring_law).  Its energy ``(e'^2 + w^2 e^2) / 2`` does not grow, so
    ``|k e + d e'| <= (k / w + d) sqrt(e'^2 + w^2 e^2)``: below ``sg F_act`` the force
    never comes to 0, and its release is no event, even where the witness's terms (``k
    x_s`` against ``k L``) round by more than the push.  ``x_s`` is no nearer its rest than
    its rounding (``ulp``): within it the sleeve is there (a push below ``k ulp(x_s)``, 5e-9
    N on the front stop, has a static deflection x_s cannot show).
    """
    w = math.sqrt(p.k / p.m)
    e = xp.maximum(abs(s.x - L - u.F / p.k) - xp.ulp(abs(s.x)), 0.0)
    bound = (p.k / w + p.d) * (s.v * s.v + w * w * e * e) ** 0.5
    return s.ax_on & (bound < sg * u.F)


class Impacts(NamedTuple):
    """What a jump starts: a face impact, a side impact or a bevel hit (bools or arrays)."""

    face: object
    side: object
    bevel: object


def impacts(src, dst, guard):
    """
    Return the :class:`Impacts` a jump starts: into l2 (face), into l3 or l6 (side), into l5.

    A face impact is a jump into l2 (g1, printed g9), a side impact one into l3 or l6 (a
    tapered flank) from l1 or l2 (g2-g5), a bevel hit one from free flight onto a bevel
    (g12, l1 -> l5, chamfered tips: the hit that throws the sleeve back).  Passing between
    a tooth's face, bevel and flank (to or from l5, g14), or along a tapered flank and its
    root (l3, l6, l7, g15), is not a new impact.
    """
    hit = (guard != 0) & (src != L5)
    flank = ((dst == L3) | (dst == L6)) & (src != L3) & (src != L6) & (src != L7)
    return Impacts(hit & (dst == L2), hit & flank, hit & (dst == L5) & (src == L1))


def engaged_now(s, p):
    """g10 (Table 2): x_s >= x0 + h_t and |dw| <= omega_tol."""
    return (s.x >= p.x_f) & (abs(s.dw) <= p.omega_tol)


CORNER = 1e-11     # rad: xi'+ this close to a tooth corner is at the corner


@rule
def in_gap(xw, p, xp=SCALAR):
    """
    ``xi'+`` [rad] from the start of the gap nearest it: beyond the middle of a tooth, < 0.

    In the overlap (l1 beyond x0) the sleeve's tooth is in a gap; past the gap's lower
    edge by a rounding (the start rule's band: an event nudged past it) ``wrap`` puts it at
    the top of the tooth below, where neither of the gap's flank witnesses is armed, and
    it flew through the flank (4.7 mm inside the tooth in a draw of the knife-edge fuzz).
    """
    return xp.where(xw > p.Phi_b + 0.5 * (p.phi - p.Phi_b), xw - p.phi, xw)


@rule
def on_tooth(xw, dw, p, xp=SCALAR):
    """
    Eq. 17: a gear tooth under the sleeve's at ``xi'+`` [rad].

    At a corner (within CORNER, below which no step size can tell the two apart) the
    direction of dw decides: onto the tooth is the tooth, into the gap is the gap.
    """
    at_lo = abs(xw - p.Phi_b) <= CORNER
    at_hi = (xw <= CORNER) | (p.phi - xw <= CORNER)
    return ((at_lo & (dw >= 0.0)) | (at_hi & (dw < 0.0))
            | (xp.not_(at_lo | at_hi) & (xw > p.Phi_b)))


@rule
def jump(s, w_hit, p, u, xp=SCALAR):
    """
    Jump of the witness ``w_hit`` that fired at ``s``: ``(state, guard or 0)``.

    g1 enters l2 (x0 reached over a tooth), g2/g3 l3 (a flank met beyond x0: with the
    unilateral law also inside the overlap, where the printed reading goes to l2), g4/g5 l3
    from l2 (printed only), g6/g8 leave l2 for l1, g7 leaves l3, g9 leaves the flank when
    the sleeve slides back (to l1 below x0; printed: to l2 below x0 + x_fed), g10 engages
    (Table 2).  Every unilateral contact starts at zero compression.  On the face ``side``
    keeps the slip direction while dw = 0 (0: stuck): set where the face is met, where dw
    comes to 0 (STICK) and where the torque overcomes the friction (SLIP).  Flank friction
    (:func:`_axial_jump`) does the same for the sleeve's ``sx``.
    """
    w, x, dw, loc = xp.where, s.x, s.dw, s.loc
    tag, a, c = w_hit.tag, w_hit.a, w_hit.c
    if xp is SCALAR and bevel.chamfered(p):        # chamfered tips (bevel.py)
        meets = bevel.at_x0(s, p) if tag == X0_UP else None
        if tag >= bevel.BEV_IN_A or (meets is not None and meets != 'face'):
            return bevel.jump(s, meets if tag == X0_UP else tag, p, u)
    if xp is SCALAR and taper.sides(p) and (loc == L6 or loc == L7
                                            or tag >= taper.TAPER_IN_A):
        return taper.jump(s, tag, p, u)                # tapered flanks (taper.py)
    xfed = p.x0 + p.x_fed
    uni = p.unilateral
    engaged = engaged_now(s, p)
    flank = (tag == FLANK_IN) & (x >= p.x0)
    xw = wrap(s.xi, p.phi, xp)
    # chamfered: at x0 only the face between the bevels is a face impact (bevel.py)
    tooth = (bevel.at_x0(s, p) == 'face') if bevel.chamfered(p) else on_tooth(xw, dw, p, xp)
    g9 = tag == G9
    face = ((tag == X0_UP) & tooth) | (((flank & (x <= xfed)) | g9) & (not uni))
    side = flank & ((x > xfed) | uni)
    g45 = tag == G45
    leave_face = (tag == G8) | (tag == G6)
    leave_flank = g9 & uni
    g7 = tag == G7
    xf = tag == XF_PRESS
    rel_release = tag == REL_RELEASE
    # pressing the front stop the sleeve is at its surface: x0 + h_t, or d_y < 0 outside it
    # by rounding where an undamped stop let go at zero compression
    at_f = engaged | ((s.d_y < 0.0) & (abs(dw) <= p.omega_tol))
    # g7 with the flank still pressing (unilateral) is its release too: an undamped flank
    # (d_t = 0) lets go at zero compression, where the sleeve leaves the flank
    eng = ((g7 & ((not uni) | s.rel_on) & engaged) | (rel_release & engaged)
           | (xf & ((loc == L1) | xp.not_(s.rel_on)) & at_f))
    g7 = g7 & xp.not_(eng)
    lead = dw >= 0.0
    ax_release = tag == AX_RELEASE
    # a stop's kept surface is its own: crossing x0 or x0 + x_fed the sleeve has left it (an
    # undamped stop lets go at zero compression, d_y < 0 by rounding, and no exit is armed
    # outside its zone; the other stop would press from it, pulling).  A stop's d_y > 0
    # never gets there (its exit comes first); a chamfer's bevel keeps its own across x0
    cross = ((tag == BOUNDARY) | (tag == X0_UP)) & xp.not_(s.ax_on) & (s.d_y < 0.0)
    ax_off = eng | leave_face | leave_flank | g45 | ax_release | (tag == AX_EXIT)
    ax_on = w(ax_off, False,
              w(face, face_force(x, s.v, p) >= 0.0,
                w((tag == XI_PRESS) | (tag == AX_CONTACT) | xf, True, s.ax_on)))
    sg = stop_sign(s, p, xp)
    rel_off = eng | face | g7 | rel_release | leave_flank
    a_rel = u.a_rel
    slip = w(a_rel > 0.0, 1, w(a_rel < 0.0, -1, 0))
    face_side = rest_side(s, p, u, xp)               # at dw = 0 on the face
    l2_side = w(face, w(dw != 0.0, 0, face_side), w(tag == STICK, face_side,
                                                    w(tag == SLIP, slip, s.side)))
    new = State(s.t, w(eng, p.x_f, x), w(eng, 0.0, s.v), s.xi,
                w(eng | (tag == STICK), 0.0, dw), s.th_c, s.w_c,
                w(eng, L4, w(face, L2, w(side | g45, L3, w(leave_face | g7 | leave_flank, L1,
                                                           loc)))),
                ax_on,
                w(rel_off, False, w(side | g45 | (tag == REL_CONTACT), True, s.rel_on)),
                w(side, a * c, w(g45, s.xi - xw + w(lead, p.Phi_b, p.phi), s.xi_c0)),
                w(side, w(a > 0.0, 1, -1), w(g45, w(lead, 1, -1), l2_side)),
                w(ax_release, sg * (x - stop_level(s, p, xp)),
                  w(ax_off | face | cross, 0.0, s.d_y)),
                w(rel_release, s.side * (s.xi - s.xi_c0), w(rel_off | side, 0.0, s.y_t)),
                s.sx)
    guard = w(eng, 10, w(face, w(g9, 9, 1), w(side, w(a > 0.0, 2, 3),
              w(g45, w(lead, 4, 5), w(tag == G8, 8, w(tag == G6, 6, w(
                  g7, 7, w(leave_flank, 9, 0))))))))
    if _slides(p, xp, s, new):
        # without flank friction only the lock (g10) starts the engaged sleeve's friction
        starts = eng | ((side | g45 | (tag == REL_CONTACT) | ax_release) & (p.mu_flank > 0.0))
        return _axial_jump(s, new, guard, tag, starts, p, u, xp)
    return new, guard


@rule
def _axial_jump(s, new, guard, tag, starts, p, u, xp):
    """
    Flank friction's part of a jump: the sleeve sticks (AX_STICK) or slips (AX_SLIP).

    Sticking sets v = 0 and the direction by :func:`axial_rest`, as does every jump that can
    start the friction (``starts``: a flank contact, an end stop letting go, g10).  Engaged,
    a sleeve sliding forward onto the front stop stops there (L4_STOP: the lock of g10),
    and one pulled back to x0 leaves the gear (PULL_OUT, guard 11: l4 -> l1).
    """
    w = xp.where
    stop = tag == L4_STOP
    rest = (tag == AX_STICK) | stop
    out = tag == PULL_OUT
    if teeth.tapered(p):                # on a tapered flank xi' rides on x_s' (teeth.py)
        new = new._replace(dw=w(rest & (new.loc == L4), 0.0, new.dw))
    new = new._replace(x=w(stop, p.x_f, new.x), v=w(rest, 0.0, new.v),
                       loc=w(out, L1, new.loc),        # the lock let the kept surfaces go
                       d_y=w(out, 0.0, new.d_y), y_t=w(out, 0.0, new.y_t))
    sx = w(tag == AX_SLIP, w(u.F > 0.0, 1, -1),
           w(rest | starts, axial_rest(new, p, u, xp), s.sx))
    return new._replace(sx=sx), w(out, G11, guard)


def energy(s, p):
    """
    Mechanical energy [J] stored in a state: kinetic, plus every contact spring's.

    A spring that let go keeps its surface ``d_y`` or ``y_t`` deep (State); that energy is
    stored until the parts leave the contact zone, where it is dissipated.
    """
    _, w_s, _, w_g = sleeve_gear(s, p)
    # a held gear's (infinite, constant) kinetic energy is left out: it is a source
    e = 0.5 * (p.m * s.v ** 2 + p.J_s * w_s ** 2 + (0.0 if p.held else p.J_g * w_g ** 2))
    if s.loc == L4:
        return e
    if s.loc == L5:
        return e + bevel.energy(s, p)
    if s.loc == L6:
        return e + taper.energy(s, p)
    if s.loc == L7:                          # held at the root: the flat flank's spring
        return energy(taper.flat(s), p)
    if s.ax_on:
        e += 0.5 * p.k * (s.x - stop_level(s, p)) ** 2
    else:
        e += 0.5 * p.k * s.d_y ** 2
    if s.loc == L3 and s.rel_on:
        e += 0.5 * p.k_t * (s.xi - s.xi_c0) ** 2
    else:
        e += 0.5 * p.k_t * s.y_t ** 2
    return e


def penetration(s, p):
    """
    How far [m, rad] the sleeve tooth is inside a gear tooth beyond the active contact.

    The tooth region is ``x_s > x0`` with ``xi'+`` in ``(Phi_b + o, phi - o)``, ``o`` the
    back-taper's recess of the flanks at ``x_s`` (teeth.flank_offset; 0 for flat teeth).
    Returns ``(axial, angular)`` excess depths: inside the region the sleeve may be as deep
    as the compression of the contact holding it, the face's axially (l2) or a flank's in
    angle (l3).  It is inside a tooth by more than that only where both are > 0.
    """
    if s.loc == L4:
        return 0.0, 0.0
    xw = wrap(s.xi, p.phi)
    depth_x = s.x - p.x0
    o = teeth.flank_offset(p, s.x)
    depth_a = min(xw - p.Phi_b - o, p.phi - o - xw)
    if depth_x <= 0.0 or depth_a <= 0.0:
        return 0.0, 0.0
    allow_x = allow_a = 0.0
    if s.loc == L2:
        allow_x = (s.x - p.x0) if s.ax_on else s.d_y
    if s.loc == L3 or s.loc == L7:
        allow_a = abs(s.xi - s.xi_c0) if s.rel_on else s.y_t
    if s.loc == L6:                          # the tapered flank's, horizontally as depth_a
        allow_a = taper.depth(s, p)
    if bevel.chamfered(p):                   # the bevels cut the tooth's corners
        return min(depth_x - allow_x, bevel.excess(s, p)), depth_a - allow_a
    return depth_x - allow_x, depth_a - allow_a
