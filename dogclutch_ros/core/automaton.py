"""
The hybrid automaton of Aljawabrah & Lovas (2023): locations l1-l4, guards g1-g10.

The continuous state is kept in three channels (SI units):

- axial: sleeve position ``x`` [m] and speed ``v`` [m/s];
- relative: ``xi = theta_g - theta_s`` [rad] (Eq. 3, unwrapped) and ``dw`` [rad/s] (Eq. 6);
- common: ``th_c = (J_s theta_s + J_g theta_g) / (J_s + J_g)`` [rad] and ``w_c`` [rad/s].

No external torque acts in any location, so ``w_c`` never changes: angular momentum
``J_g w_g + J_s w_s`` is conserved exactly.  Contacts (face, end stops, flanks) carry a
flag saying whether their spring-damper is pressing; see ``docs/model.md`` for the decisions.

Dynamics, witnesses and jumps are written once for one state or a batch of them: ``xp`` is
:data:`~dogclutch_ros.core.xp.SCALAR` or :data:`~dogclutch_ros.core.xp.ARRAY`.
"""
import math
from typing import NamedTuple

from .xp import SCALAR

L1, L2, L3, L4 = 1, 2, 3, 4
LOCATION_NAMES = {L1: 'free flight', L2: 'face contact', L3: 'side contact', L4: 'engaged'}


class State(NamedTuple):
    """
    Hybrid state: time [s], channels (see module doc), location and contact flags.

    ``ax_on``: the axial spring (face in l2, an end stop in l1/l3) is pressing.
    ``rel_on``: the flank spring of l3 is pressing; ``xi_c0`` [rad] is the flank angle where
    the side contact began (Eq. 21) and ``side`` is +1 (leading flank, g2/g4) or -1 (g3/g5).
    ``x_c0`` [m] is where the face contact began: x0, or the sleeve position when a flank is
    met inside the overlap (docs/model.md, decision 2).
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
    x_c0: float = 0.0


def initial_state(p, xi0=None, dw0=None):
    """
    State at t = 0 from the parameters' initial conditions (sleeve at x_s,i).

    ``xi0`` [rad] and ``dw0`` [rad/s] replace the parameters' (arrays for a batch).
    """
    xi0 = p.xi0 if xi0 is None else xi0
    dw0 = p.dw0 if dw0 is None else dw0
    w_s = p.omega_s0
    w_g = w_s + dw0
    J = p.J_s + p.J_g
    return State(0.0, p.x_s_i, p.v_s0, xi0, dw0,
                 (p.J_g * xi0) / J,              # theta_s = 0, theta_g = xi0
                 (p.J_s * w_s + p.J_g * w_g) / J, x_c0=p.x0)


def sleeve_gear(s, p):
    """``(theta_s, omega_s, theta_g, omega_g)`` [rad, rad/s] of a state."""
    J = p.J_s + p.J_g
    return (s.th_c - p.J_g / J * s.xi, s.w_c - p.J_g / J * s.dw,
            s.th_c + p.J_s / J * s.xi, s.w_c + p.J_s / J * s.dw)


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


def stop_level(s, p, xp=SCALAR):
    """Level [m] of the axial contact that can press in this state (face or end stop)."""
    return xp.where(s.loc == L2, s.x_c0, xp.where(s.x < p.x0, p.x_s_i, p.x_f))


def contact_outputs(s, p, F):
    """
    Return ``(F_c, T_c, T_s)`` acting now: face force [N], flank torque [N m], sleeve torque.

    T_s is the torque on the sleeve (the gear gets -T_s): the flank torque in l3, the face
    friction of Eq. 26-27 (by ``face_friction``) in l2, else 0.
    """
    F_c = face_force(s.x, s.v, s.x_c0, p) if (s.loc == L2 and s.ax_on) else 0.0
    if s.loc == L3 and s.rel_on:
        T_c = side_torque(s.xi, s.dw, s.xi_c0, p)
        return F_c, T_c, T_c
    if F_c and s.dw != 0.0:
        N = F_c if p.face_friction == 'coulomb' else F_c - F
        return F_c, 0.0, p.mu * p.r * N * math.copysign(1.0, s.dw)
    return F_c, 0.0, 0.0


def spring_law(p, L, sg=1.0):
    """
    Axial contact force ``sg (k (x - L) + d x')`` as ``(a, b, c)`` of ``a x + b x' - c`` [N].

    The face (Eq. 14, 19; L = x_c0) and the end stops (L = x0 + h_t, sg = +1; L = x_s,i,
    sg = -1) share this law; witnesses and peaks are written with it.
    """
    return sg * p.k, sg * p.d, sg * p.k * L


def flank_law(p, xi_c0, side):
    """Flank torque ``side * T_c`` of Eq. 21 as ``(a, b, c)`` of ``a xi + b dw - c`` [N m]."""
    return side * p.k_t, side * p.d_t, side * p.k_t * xi_c0


def face_force(x, v, x_c0, p):
    """Face contact force F_c = k (x_s - x_c0) + d x_s' [N] (Eq. 14, 19; x_c0 = x0 printed)."""
    return p.k * (x - x_c0) + p.d * v


def side_torque(xi, dw, xi_c0, p):
    """Side contact torque T_c = k_t (xi - xi'0) + d_t dw [N m] (Eq. 21)."""
    return p.k_t * (xi - xi_c0) + p.d_t * dw


def oscillators(p):
    """``(w, zeta)`` [rad/s, -] of the axial contact spring (Eq. 14, 19) and the flank's (21)."""
    return ((math.sqrt(p.k / p.m), p.d / (2.0 * math.sqrt(p.k * p.m))),
            (math.sqrt(p.k_t / p.J_red), p.d_t / (2.0 * math.sqrt(p.k_t * p.J_red))))


def channels(s, p, F, xp=SCALAR):
    """
    Exact trajectories of both channels from ``s`` with the actuator force F [N] held.

    Each is ``q(t) = p0 + p1 t + p2 t^2 + kappa e(t)`` with ``e`` a transient of one of the
    :func:`oscillators` started at ``(e0, e0')``.  Returns ``(p0, p1, p2, kappa, e0, e0')``
    of the axial channel (its own oscillator) and ``(p0, p1, p2, kappa_ax, kappa_fl, e0,
    e0')`` of the relative one (kappa_ax on the axial transient, kappa_fl on the flank's).

    While pressing, face and both stops obey m x'' + d x' + k (x - L) = F (Eq. 14, 19).  Face
    friction (Eq. 26-27, l2) couples dw to the axial spring: J_red dw' = -mu r N sign(dw)
    with N = F_c = F - m x'' (coulomb), so int N = F t - m (v - v0) and xi is a parabola plus
    (mu r m / J_red) times the axial transient; 'printed' uses F_c - F, without the F t term.
    """
    w, loc, x, v, xi, dw = xp.where, s.loc, s.x, s.v, s.xi, s.dw
    l4 = loc == L4
    on = s.ax_on & xp.not_(l4)
    qe = stop_level(s, p, xp) + F / p.k
    still = on | l4
    ax = (w(on, qe, x), w(still, 0.0, v), w(still, 0.0, 0.5 * (F / p.m)), w(on, 1.0, 0.0),
          w(on, x - qe, 0.0), w(on, v, 0.0))
    flank = (loc == L3) & s.rel_on
    friction = (loc == L2) & on & (dw != 0.0)
    c_f = p.mu * p.r * xp.copysign(1.0, dw) / p.J_red
    kappa = c_f * p.m
    p2 = -0.5 * c_f * F if p.face_friction == 'coulomb' else 0.0 * c_f
    rel = (w(flank, s.xi_c0, w(friction, xi + kappa * (qe - x), xi)),
           w(flank | l4, 0.0, w(friction, dw - kappa * v, dw)),
           w(friction, p2, 0.0), w(friction, kappa, 0.0), w(flank, 1.0, 0.0),
           w(flank, xi - s.xi_c0, 0.0), w(flank, dw, 0.0))
    return ax, rel


# Witness slots: each location arms some of them (Table 2 and the contact flags).  A witness
# is ``g = a q + b q' - c`` on its slot's channel (0 axial, 1 relative); its event is g
# crossing zero upward, and its tag says which jump follows (0: the slot is not armed).
SLOT_CHANNEL = (0, 0, 0, 0, 1, 1)
(BOUNDARY, X0_UP, G45, G8, G9, XF_ARRIVE, XI_ARRIVE, AX_CONTACT, AX_RELEASE, AX_EXIT,
 FLANK_IN, G6, G7, STICK, REL_CONTACT, REL_RELEASE) = range(1, 17)


def witnesses(s, p, xp=SCALAR):
    """
    Armed witnesses of ``s``: six ``(a, b, c, tag)``, one per slot (``SLOT_CHANNEL``).

    Slots: x rising through a boundary (x0 in stage 1, x0 + x_fed in stage 2 or l2: g45);
    x falling through one (g8, g9); the axial spring (face in l2, end stops in l1 and l3:
    arriving, pressing, letting go); leaving an end stop's overlap; the flank or gap edge
    xi reaches (g1-g3, g6) or g7; face sticking (dw to 0) or the flank spring of l3.
    A unilateral spring lets go when its force comes to 0; a printed one never does.
    """
    w, x, dw, loc, on = xp.where, s.x, s.dw, s.loc, s.ax_on
    l1, l2, l3 = loc == L1, loc == L2, loc == L3
    xfed = p.x0 + p.x_fed
    below = x < p.x0
    inside = xp.not_(below) & (x < xfed)
    moving = dw != 0.0
    uni = p.unilateral
    up = (1.0, 0.0, w(l1 & below, p.x0, xfed),
          w(l1, w(below, X0_UP, w(inside, BOUNDARY, 0)), w(l2, G45, 0)))
    down = (-1.0, 0.0, w(l1 & inside | l2, -p.x0, -xfed),
            w(l1, w(below, 0, BOUNDARY), w(l2, G8, w(l3, G9, 0))))
    # axial spring: the face (level x_c0) in l2, else the end stop on this side of x0
    L = stop_level(s, p, xp)
    stops = l1 | l3
    sg = w(l2 | xp.not_(below), 1.0, -1.0)       # penetration is sg (x - L)
    arrive = stops & xp.not_(on) & (sg * (x - L) < 0.0)
    ka, kb, kc = spring_law(p, L, sg)
    rs = w(on, -1.0, 1.0)                        # pressing: armed for letting go
    spring = (w(arrive, sg, rs * ka), w(arrive, 0.0, rs * kb), w(arrive, sg * L, rs * kc),
              w(arrive, w(sg > 0.0, XF_ARRIVE, XI_ARRIVE),
                w(stops | l2, w(on, AX_RELEASE if uni else 0, AX_CONTACT), 0)))
    exits = stops & xp.not_(arrive) & xp.not_(on & uni)
    leave = (-sg, 0.0, -sg * L, w(exits, AX_EXIT, 0))
    # relative: the edge xi reaches (l1 beyond x0: a flank; l2: the gap), or g7 in l3
    xw = wrap(s.xi, p.phi, xp)
    pos = dw > 0.0
    sgn = w(pos, 1.0, -1.0)
    edge = w(l1, w(pos, w(xw < p.Phi_b, p.Phi_b, p.phi), w(xw > p.Phi_b, p.Phi_b, 0.0)),
             w(pos, p.phi, p.Phi_b))
    entering = w(pos, xw < p.Phi_b, xw <= p.Phi_b)   # from the gap onto a gear tooth
    sd = 1.0 * s.side
    edges = (w(l3, -sd, sgn), 0.0, w(l3, -sd * s.xi_c0, sgn * (s.xi - xw + edge)),
             w(l1 & xp.not_(below) & moving, w(entering, FLANK_IN, BOUNDARY),
               w(l2 & moving, G6, w(l3, G7, 0))))
    fa, fb, fc = flank_law(p, s.xi_c0, sd)
    rf = w(s.rel_on, -1.0, 1.0)
    fric = l2 & on & moving
    second = (w(fric, 0.0, rf * fa), w(fric, -sgn, rf * fb), w(fric, 0.0, rf * fc),
              w(fric, STICK, w(l3, w(s.rel_on, REL_RELEASE if uni else 0, REL_CONTACT), 0)))
    return up, down, spring, leave, edges, second


def blocked(loc, dw):
    """Resting on a face (l2) with the mismatch dw [rad/s] stuck at zero: nothing moves it."""
    return (loc == L2) & (dw == 0.0)


def impacts(src, dst, guard):
    """``(face, side)``: whether a jump is a face impact (into l2) or a side impact (into l3)."""
    hit = guard != 0
    return hit & (dst == L2), hit & (dst == L3) & (src != L3)


def engaged_now(s, p):
    """g10 (Table 2): x_s >= x0 + h_t and |dw| <= omega_tol."""
    return (s.x >= p.x_f) & (abs(s.dw) <= p.omega_tol)


def jump(s, tag, a, c, p, xp=SCALAR):
    """
    Jump of the witness ``(a, ., c, tag)`` that fired at ``s``: ``(state, guard or 0)``.

    g1 enters l2 (x0 reached over a tooth, or a flank met before the overlap ends), g2/g3 l3
    (a flank met inside the overlap), g4/g5 l3 from l2, g6/g8 leave l2 for l1, g7 leaves l3,
    g9 falls back from l3 onto the face, g10 engages (Table 2).  In l2 the face spring starts
    where the contact begins (unilateral, docs/model.md decision 2) or at x0 (printed).
    """
    w, x, dw, loc = xp.where, s.x, s.dw, s.loc
    xfed = p.x0 + p.x_fed
    uni = p.unilateral
    engaged = engaged_now(s, p)
    flank = (tag == FLANK_IN) & (x >= p.x0)
    xw = wrap(s.xi, p.phi, xp)
    tooth = xw >= p.Phi_b                        # Eq. 17: a gear tooth under the sleeve's
    face = ((tag == X0_UP) & tooth) | (flank & (x <= xfed)) | (tag == G9)
    side = flank & (x > xfed)
    g45 = tag == G45
    leave_face = (tag == G8) | (tag == G6)
    g7 = tag == G7
    xf = tag == XF_ARRIVE
    rel_release = tag == REL_RELEASE
    eng = ((g7 & (not uni) & engaged) | (rel_release & engaged)
           | (xf & ((loc == L1) | xp.not_(s.rel_on)) & engaged))
    g7 = g7 & xp.not_(eng)
    x_c0 = xp.maximum(p.x0, x) if uni else p.x0 + 0.0 * x
    lead = dw >= 0.0
    ax_on = w(eng | leave_face | g45 | (tag == AX_RELEASE) | (tag == AX_EXIT), False,
              w(face, face_force(x, s.v, x_c0, p) >= 0.0,
                w((tag == XI_ARRIVE) | (tag == AX_CONTACT) | xf, True, s.ax_on)))
    new = State(s.t, w(eng, p.x_f, x), w(eng, 0.0, s.v), s.xi,
                w(eng | (tag == STICK), 0.0, dw), s.th_c, s.w_c,
                w(eng, L4, w(face, L2, w(side | g45, L3, w(leave_face | g7, L1, loc)))),
                ax_on,
                w(eng | face | g7 | rel_release, False,
                  w(side | g45 | (tag == REL_CONTACT), True, s.rel_on)),
                w(side, a * c, w(g45, s.xi - xw + w(lead, p.Phi_b, p.phi), s.xi_c0)),
                w(side, w(dw > 0.0, 1, -1), w(g45, w(lead, 1, -1), s.side)),
                w(face, x_c0, s.x_c0))
    guard = w(eng, 10, w(face, w(tag == G9, 9, 1), w(side, w(dw > 0.0, 2, 3),
              w(g45, w(lead, 4, 5), w(tag == G8, 8, w(tag == G6, 6, w(g7, 7, 0)))))))
    return new, guard
