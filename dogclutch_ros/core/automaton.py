"""
The hybrid automaton of Aljawabrah & Lovas (2023): locations l1-l4, guards g1-g10.

The continuous state is kept in three channels (SI units):

- axial: sleeve position ``x`` [m] and speed ``v`` [m/s];
- relative: ``xi = theta_g - theta_s`` [rad] (Eq. 3, unwrapped) and ``dw`` [rad/s] (Eq. 6);
- common: ``th_c = (J_s theta_s + J_g theta_g) / (J_s + J_g)`` [rad] and ``w_c`` [rad/s].

No external torque acts in any location, so ``w_c`` never changes: angular momentum
``J_g w_g + J_s w_s`` is conserved exactly.  Contacts (face, end stops, flanks) carry a
flag saying whether their spring-damper is pressing; see ``docs/model.md`` for the decisions.
"""
import math
from typing import NamedTuple

from .channel import Channel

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


def initial_state(p):
    """State at t = 0 from the parameters' initial conditions (sleeve at x_s,i)."""
    w_s = p.omega_s0
    w_g = w_s + p.dw0
    J = p.J_s + p.J_g
    return State(0.0, p.x_s_i, p.v_s0, p.xi0, p.dw0,
                 (p.J_g * p.xi0) / J,            # theta_s = 0, theta_g = xi0
                 (p.J_s * w_s + p.J_g * w_g) / J, x_c0=p.x0)


def sleeve_gear(s, p):
    """``(theta_s, omega_s, theta_g, omega_g)`` [rad, rad/s] of a state."""
    J = p.J_s + p.J_g
    return (s.th_c - p.J_g / J * s.xi, s.w_c - p.J_g / J * s.dw,
            s.th_c + p.J_s / J * s.xi, s.w_c + p.J_s / J * s.dw)


def wrap(xi, phi):
    """``xi'+`` in [0, phi) [rad] (Eq. 4-5)."""
    w = math.fmod(xi, phi)
    if w < 0.0:
        w += phi
    return 0.0 if w >= phi else w


def in_tooth(xi, p):
    """Eq. 17: a gear tooth is under the sleeve tooth, ``Phi_b <= xi'+ <= phi``."""
    return wrap(xi, p.phi) >= p.Phi_b


def stage(s, p):
    """Positional stage 1-4 of the engagement (section 3.1)."""
    if s.loc == L4:
        return 4
    if s.x < p.x0:
        return 1
    return 2 if s.x < p.x0 + p.x_fed else 3


def stop_level(s, p):
    """Level [m] of the axial contact that can press in this state (face or end stop)."""
    if s.loc == L2:
        return s.x_c0
    return p.x_s_i if s.x < p.x0 else p.x_f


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
    sd = float(side)
    return sd * p.k_t, sd * p.d_t, sd * p.k_t * xi_c0


def _pressing(law, on, unilateral, w):
    """Witness of a contact letting go (force to 0, unilateral) or pressing again."""
    ch, (a, b, c) = law
    if on:
        if unilateral:
            w.append((ch, -a, -b, -c, 'rel_release' if ch else 'ax_release', None))
    else:
        w.append((ch, a, b, c, 'rel_contact' if ch else 'ax_contact', None))


def face_force(x, v, x_c0, p):
    """Face contact force F_c = k (x_s - x_c0) + d x_s' [N] (Eq. 14, 19; x_c0 = x0 printed)."""
    return p.k * (x - x_c0) + p.d * v


def _face_entry(s, p):
    """Enter l2 (g1, g9): the face spring starts where the contact begins (sound law)."""
    x_c0 = p.x0 if not p.unilateral else max(p.x0, s.x)
    return s._replace(loc=L2, rel_on=False, x_c0=x_c0,
                      ax_on=face_force(s.x, s.v, x_c0, p) >= 0.0)


def side_torque(xi, dw, xi_c0, p):
    """Side contact torque T_c = k_t (xi - xi'0) + d_t dw [N m] (Eq. 21)."""
    return p.k_t * (xi - xi_c0) + p.d_t * dw


def channels(s, p, F):
    """Exact trajectories of the axial and relative channels from ``s`` with force F [N]."""
    if s.loc == L4:
        return Channel(s.x, 0.0, 0.0), Channel(s.xi, 0.0, 0.0)
    if s.ax_on:
        # Face and both stops obey m x'' + d x' + k (x - L) = F while pressing.
        ax = Channel.spring(s.x, s.v, p.m, p.d, p.k, stop_level(s, p), F)
    else:
        ax = Channel.free(s.x, s.v, F / p.m)
    if s.loc == L3 and s.rel_on:
        rel = Channel.spring(s.xi, s.dw, p.J_red, p.d_t, p.k_t, s.xi_c0, 0.0)
    elif s.loc == L2 and s.ax_on and s.dw != 0.0:
        rel = _face_friction(s, p, F, ax)
    else:
        rel = Channel.free(s.xi, s.dw, 0.0)
    return ax, rel


def _face_friction(s, p, F, ax):
    """
    Relative channel under face friction (Eq. 26-27), exact via the axial channel.

    Coulomb: J_red dw' = -mu r F_c sign(dw) with F_c = F - m x'', so int F_c = F t - m (v - v0)
    and xi is a parabola plus (mu r m / J_red) times the axial transient.  'printed' uses
    (F_c - F_act) instead of F_c, which removes the F t term.
    """
    c_f = p.mu * p.r * math.copysign(1.0, s.dw) / p.J_red
    kappa = c_f * p.m
    p2 = -0.5 * c_f * F if p.face_friction == 'coulomb' else 0.0
    return Channel(s.xi + kappa * (ax.p0 - s.x), s.dw - kappa * s.v, p2, kappa, ax.fast)


# A witness is (channel 0=axial 1=relative, a, b, c, tag, arg): the event is a q + b q' - c
# crossing zero upward; arg is what the jump needs (the flank edge for 'flank').
def witnesses(s, p):
    """Armed witness functions of the current location (Table 2 and the contact flags)."""
    w = []
    x, xfed = s.x, p.x0 + p.x_fed
    if s.loc == L1:
        if x < p.x0:
            w.append((0, 1.0, 0.0, p.x0, 'x0_up', None))
        elif x < xfed:
            w.append((0, 1.0, 0.0, xfed, 'stage', None))
            w.append((0, -1.0, 0.0, -p.x0, 'stage', None))
        else:
            w.append((0, -1.0, 0.0, -xfed, 'stage', None))
        if x >= p.x0 and s.dw != 0.0:
            w.append(_next_flank(s, p))
        _stop_witnesses(s, p, w)
    elif s.loc == L2:
        w.append((0, -1.0, 0.0, -p.x0, 'g8', None))
        w.append((0, 1.0, 0.0, xfed, 'g45', None))
        if s.dw != 0.0:
            w.append(_gap_edge(s, p))
        _pressing((0, spring_law(p, s.x_c0)), s.ax_on, p.unilateral, w)
        if s.ax_on and s.dw != 0.0:
            w.append((1, 0.0, -math.copysign(1.0, s.dw), 0.0, 'stick', None))
    elif s.loc == L3:
        sd = float(s.side)
        w.append((1, -sd, 0.0, -sd * s.xi_c0, 'g7', None))
        _pressing((1, flank_law(p, s.xi_c0, s.side)), s.rel_on, p.unilateral, w)
        w.append((0, -1.0, 0.0, -xfed, 'g9', None))
        _stop_witnesses(s, p, w)
    return w


def _next_flank(s, p):
    """Next edge of the backlash window xi'+ in [0, Phi_b] that xi reaches (l1)."""
    xw = wrap(s.xi, p.phi)
    base = s.xi - xw
    if s.dw > 0.0:
        edge = p.Phi_b if xw < p.Phi_b else p.phi
        return (1, 1.0, 0.0, base + edge, 'flank', (base + edge, edge == p.Phi_b))
    edge = p.Phi_b if xw > p.Phi_b else 0.0
    return (1, -1.0, 0.0, -(base + edge), 'flank', (base + edge, edge == 0.0))


def _gap_edge(s, p):
    """g6 witness: the gap arrives under the sleeve tooth (l2)."""
    xw = wrap(s.xi, p.phi)
    base = s.xi - xw
    if s.dw > 0.0:
        return (1, 1.0, 0.0, base + p.phi, 'g6', None)
    return (1, -1.0, 0.0, -(base + p.Phi_b), 'g6', None)


def _stop_witnesses(s, p, w):
    """End stops at x_s,i and x0 + h_t: a spring-damper contact in every location (l1, l3)."""
    L = stop_level(s, p)
    front = L == p.x_f
    sg = 1.0 if front else -1.0                  # penetration is sg (x - L)
    pen = sg * (s.x - L)
    if not s.ax_on and pen < 0.0:
        w.append((0, sg, 0.0, sg * L, 'xf_arrive' if front else 'xi_arrive', None))
        return
    _pressing((0, spring_law(p, L, sg)), s.ax_on, p.unilateral, w)
    if not (s.ax_on and p.unilateral):           # leaving the stop's overlap
        w.append((0, -sg, 0.0, -sg * L, 'ax_exit', None))


def engaged_now(s, p):
    """g10 (Table 2): x_s >= x0 + h_t and |dw| <= omega_tol."""
    return s.x >= p.x_f and abs(s.dw) <= p.omega_tol


def _engage(s, p):
    """Enter l4: Inv(l4) x_s = x0 + h_t, omega_s = omega_g (momentum kept in w_c)."""
    return s._replace(loc=L4, x=p.x_f, v=0.0, dw=0.0, ax_on=False, rel_on=False)


def jump(s, tag, arg, p):
    """Apply the jump of witness ``tag`` at state ``s``; return (state, guard number or 0)."""
    if tag == 'x0_up':
        if in_tooth(s.xi, p):
            return _face_entry(s, p), 1
        return s, 0
    if tag == 'flank':
        edge, entering = arg
        if not entering or s.x < p.x0:
            return s, 0
        if s.x <= p.x0 + p.x_fed:                 # flank met before the overlap: g1
            return _face_entry(s, p), 1
        side = 1 if s.dw > 0.0 else -1
        return s._replace(loc=L3, rel_on=True, xi_c0=edge, side=side), 2 if side > 0 else 3
    if tag == 'g8':
        return s._replace(loc=L1, ax_on=False), 8
    if tag == 'g6':
        return s._replace(loc=L1, ax_on=False), 6
    if tag == 'g45':
        xw = wrap(s.xi, p.phi)
        if s.dw >= 0.0:
            return s._replace(loc=L3, ax_on=False, rel_on=True, side=1,
                              xi_c0=s.xi - xw + p.Phi_b), 4
        return s._replace(loc=L3, ax_on=False, rel_on=True, side=-1,
                          xi_c0=s.xi - xw + p.phi), 5
    if tag == 'stick':
        return s._replace(dw=0.0), 0
    if tag == 'g7':
        if not p.unilateral and engaged_now(s, p):
            return _engage(s, p), 10
        return s._replace(loc=L1, rel_on=False), 7
    if tag == 'rel_release':
        if engaged_now(s, p):
            return _engage(s, p), 10
        return s._replace(rel_on=False), 0
    if tag == 'rel_contact':
        return s._replace(rel_on=True), 0
    if tag == 'g9':
        return _face_entry(s, p), 9
    if tag == 'xf_arrive':
        s = s._replace(ax_on=True)
        if (s.loc == L1 or not s.rel_on) and engaged_now(s, p):
            return _engage(s, p), 10
        return s, 0
    if tag in ('xi_arrive', 'ax_contact'):
        return s._replace(ax_on=True), 0
    if tag in ('ax_release', 'ax_exit'):
        return s._replace(ax_on=False), 0
    return s, 0                                   # 'stage': a positional stage boundary
