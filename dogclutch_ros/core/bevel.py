"""
Chamfered tooth tips: the bevel contact l5, its geometry and switches (docs/model.md, decision 11).

In the plane ``q = (x_s, r xi)`` [m] a gear tooth is the obstacle ``x_s > x0``, ``xi'+`` in
``(Phi_b, phi)`` (docs/model.md).  A chamfer cuts both of its corners by a bevel of axial
depth ``c = chamfer_depth`` [m] at the angle ``alpha = chamfer`` [rad] to the face plane
(0: the face, 90 deg: the flank); its tangential width is ``c / tan(alpha)``, ``delta = c /
(r tan(alpha))`` [rad] (:func:`width`).  The bevel of side +1 leads to the flank at the
gap's edge ``Phi_b`` (``edge`` [rad], unwrapped), side -1 to the one at 0.  Its inward unit
normal is ``n = (cos alpha, side sin alpha)``, and its depth [m] (> 0 inside the tooth)::

    d_b = cos(alpha) x_s + side sin(alpha) r xi - (cos(alpha) (x0 + c) + side sin(alpha) r edge)

Pressed (l5), one spring-damper ``N = k d_b + d d_b'`` (the face's k and d: the same tooth)
acts along ``-n`` on the mass matrix ``M = diag(m, J_red / r^2)``, so ``d_b`` is a damped
oscillator with ``w^2 = k n.M^-1 n`` and both channels are a parabola plus a multiple of its
one transient (:func:`channels`), the form of :mod:`~dogclutch_ros.core.channel`.  A witness
on a line is a :class:`Line`: one :class:`~dogclutch_ros.core.channel.Channel` made of the
two (channel.combine), so the one event finder finds it.

With flank friction the force is ``N (n + mu_flank sx t)``, the same form with another
direction: the friction's law (slip direction, stick and slip, the oscillators by mode, the
wedge) is :mod:`~dogclutch_ros.core.bevel_friction`; this module arms its witnesses (the
slip reversing, a :class:`Line` on ``t . q``; stuck, breaking loose, two Lines on ``n . q``)
and sets the slip where a jump or a new step needs it (:func:`slide_or_stick`).

Between the features of a tooth (face, bevel, flank) the contact is with the nearest, in
energy: the sleeve passes from one to the next where ``sqrt(k_f) d_f`` are equal (face and
bevel ``sqrt(k)``, flank ``sqrt(k_t) / r`` per metre of ``r (xi - edge)``), so the spring
energy is continuous there and every switch is passive.  Flat teeth never reach this module.
"""
import math
from typing import NamedTuple

from . import automaton as ha
from . import bevel_friction as fr

L5 = 5
# witness tags of the bevel (automaton.jump hands them here)
(BEV_IN_A, BEV_IN_B, TO_BEVEL_A, TO_BEVEL_B, BEV_RELEASE, BEV_PRESS, BEV_EXIT, TO_FACE,
 TO_FLANK, BEV_STICK, BEV_SLIP_UP, BEV_SLIP_DOWN) = range(30, 42)
G12, G13, G14 = 12, 13, 14    # l1 -> l5 bevel met, l5 -> l1 left, over a tooth corner
X_CORNER = 1e-12              # m: a bevel met this close to x0 + c is met at its corner
V_SLIP = 1e-12                # m/s: the slip reverses once t . q' is this far through 0


class Line(NamedTuple):
    """A witness ``w`` (automaton.Witness) on ``q = cx x_s + cxi xi`` [m] (module doc)."""

    cx: float
    cxi: float
    w: object


def chamfered(p):
    """Return whether the tips are beveled (chamfer_depth > 0; params checks the rest)."""
    return p.chamfer_depth > 0.0


def width(p):
    """Angular width delta = c / (r tan(alpha)) [rad] of one bevel."""
    return p.chamfer_depth / (p.r * math.tan(p.chamfer))


def _n(p, side, inc=None):
    """Coefficients ``(cx, cxi)`` of n . q in (x_s [m], xi [rad]) [-, m]."""
    c, sn = fr._cs(p, inc)
    return c, side * sn * p.r


def level(p, side, edge, inc=None):
    """Return ``n . q`` [m] on the bevel (``inc``) of ``side`` ending at the angle ``edge``."""
    inc = fr.incline(p) if inc is None else inc
    cx, cxi = _n(p, side, inc)
    return cx * inc.x_c + cxi * edge


def depth(s, p, side, edge, inc=None):
    """Return the bevel's depth d_b [m] at state s (> 0 inside the tooth)."""
    cx, cxi = _n(p, side, inc)
    return cx * s.x + cxi * s.xi - level(p, side, edge, inc)


def depth_rate(s, p, side, inc=None):
    """Return d_b' [m/s]."""
    cx, cxi = _n(p, side, inc)
    return cx * s.v + cxi * s.dw


def normal_force(s, p, inc=None):
    """Bevel force N = k d_b + d d_b' [N] of the l5 state s (its side and edge)."""
    inc = fr.incline(p) if inc is None else inc
    return inc.k * depth(s, p, s.side, s.xi_c0, inc) + inc.d * depth_rate(s, p, s.side, inc)


def force_law(p, side, edge, inc=None):
    """``(cx, cxi, (a, b, c))``: N as ``a q + b q' - c`` on q = n . q (for peaks)."""
    inc = fr.incline(p) if inc is None else inc
    cx, cxi = _n(p, side, inc)
    return cx, cxi, (inc.k, inc.d, inc.k * level(p, side, edge, inc))


def reach(p):
    """
    Return the largest depth ``x_s - x0`` [m] at which l5 can hold (docs/model.md, decision 11).

    With ``u = x_s - x0`` and ``w = side r (xi - edge)`` [m] from the flank-end corner, l5
    holds where ``0 <= d_b = cos(alpha) (u - c) + sin(alpha) w`` and the bevel is nearer than
    the face (``d_b <= u``) and the flank (``d_b <= rho w``, :func:`_rho`): a triangle on the
    bevel whose apex, where the switching lines meet, is ``u = c cos(alpha) / (sin(alpha) /
    rho - 2 sin(alpha / 2)^2)``; its other corners are the bevel's ends (u = 0 and c).
    Bounded for ``rho < cot(alpha / 2)`` (>= 1.19 up to 80 deg; params keeps rho within
    0.5 % of 1).
    """
    a = p.chamfer
    apex = math.sin(a) / _rho(p) - 2.0 * math.sin(0.5 * a) ** 2    # cos + sin / rho - 1
    return p.chamfer_depth * math.cos(a) / apex


def span(p):
    """
    Return how far [m] across the tooth from its own corner a contact can be held: h_t / rho.

    A corner's switches (:func:`lines`, :func:`_nearest`) see its own face, bevel and flank
    only (the face on l2 sees both corners), so a contact is right only where no feature of
    the other corner is nearer: short of the tooth's middle ``w = W / 2`` (``W = r (phi -
    Phi_b)``; there ``d_bA = d_bB`` and ``d_fA = d_fB``).  Below the front stop the regions
    a corner holds are convex, their corners on its own surfaces, x0 + h_t and the l5 apex
    (:func:`reach`), and the widest is the flank's ``rho w <= u`` at ``u = h_t``: ``w =
    h_t / rho``; the apex, ``u* / rho``, is inside it (``u* < h_t``, refused at load else).
    Past the apex no bevel is nearest, so at x0 + h_t the other corner's nearest feature is
    its flank.  Params refuses ``2 span >= W`` (docs/model.md, decision 11).
    """
    return p.h_t / _rho(p)


def _rho(p):
    """Weight [-] of a flank's depth [m] against a bevel's: sqrt(k_t / k) / r."""
    return math.sqrt(p.k_t / p.k) / p.r


def gap_base(xi, p):
    """Start [rad, unwrapped] of the gap whose bevels are nearest ``xi`` (in the band)."""
    return xi - ha.in_gap(ha.wrap(xi, p.phi), p)


def tooth_base(xi, p):
    """Start [rad, unwrapped] of the gap below the tooth ``xi`` is on (l2, as automaton)."""
    xw = ha.wrap(xi, p.phi)
    return xi - (xw + p.phi if xw <= 0.5 * p.Phi_b else xw)


def at_x0(s, p):
    """
    Tell what the sleeve reaching x0 meets: ``'face'``, a bevel (its BEV_IN tag) or None (free).

    Between the bevels it is the face (g1), over them the band (free: the bevel's own line
    is met later).  Within automaton.CORNER of a face-bevel corner, where no step size can
    tell the two apart, the directions decide: moving off the bevel's line it is free, else
    the feature whose depth grows slower (nearer in energy: both have k) takes it.
    """
    xw = ha.wrap(s.xi, p.phi)
    dl = width(p)
    for side, corner, tag in ((1, p.Phi_b + dl, BEV_IN_A), (-1, p.phi - dl, BEV_IN_B)):
        if abs(xw - corner) <= ha.CORNER:
            rate = depth_rate(s, p, side)
            return None if rate <= 0.0 else ('face' if s.v <= rate else tag)
    return 'face' if p.Phi_b + dl < xw < p.phi - dl else None


def lines(s, p, u):
    """
    Armed :class:`Line` witnesses of state s (module doc); the channels' slots are the rest.

    l1 in the band ``x0 <= x_s < x0 + c``: both bevels of the gap (entering, l1 -> l5); l2:
    the tooth's two bevels becoming nearer than the face, and its two flanks deeper than the
    apex of the bevels' regions (:func:`reach`, a stage boundary of :func:`slots`), where
    the bevel is no longer between them; l3 (front stop not pressing): the flank's bevel or
    the face becoming nearer; l5: the release or the re-press of its spring, leaving the
    bevel (its depth back to 0, not pressing) and the face or flank becoming nearer, and
    with friction its slip reversing or, stuck, breaking loose (:func:`friction_lines`).
    """
    W, loc, out = ha.Witness, s.loc, []
    if loc == ha.L1 and p.x0 <= s.x < p.x0 + p.chamfer_depth:
        base = gap_base(s.xi, p)
        for side, edge, tag in ((1, base + p.Phi_b, BEV_IN_A), (-1, base, BEV_IN_B)):
            cx, cxi = _n(p, side)
            out.append(Line(cx, cxi, W(1.0, 0.0, level(p, side, edge), tag)))
    elif loc == ha.L2:
        base = tooth_base(s.xi, p)
        deep = s.x >= p.x0 + reach(p)
        for side, edge, tag in ((1, base + p.Phi_b, TO_BEVEL_A), (-1, base + p.phi, TO_BEVEL_B)):
            cx, cxi = _n(p, side)                   # d_x - d_b
            out.append(Line(1.0 - cx, -cxi, W(1.0, 0.0, p.x0 - level(p, side, edge), tag)))
            if deep:                                # d_x - rho d_f
                rr = side * _rho(p) * p.r
                out.append(Line(1.0, -rr, W(1.0, 0.0, p.x0 - rr * edge, TO_FLANK)))
    elif loc == ha.L3 and not s.ax_on:
        side, edge, rho = s.side, s.xi_c0, _rho(p)
        cx, cxi = _n(p, side)                       # rho d_f - d_b, d_f = side r (xi - edge)
        out.append(Line(-cx, side * rho * p.r - cxi,
                        W(1.0, 0.0, side * rho * p.r * edge - level(p, side, edge),
                          TO_BEVEL_A if side > 0 else TO_BEVEL_B)))
        # past the apex of the bevel's region (reach) the face is nearer: rho d_f - d_x
        out.append(Line(-1.0, side * rho * p.r, W(1.0, 0.0, side * rho * p.r * edge - p.x0,
                                                  TO_FACE)))
    elif loc == L5:
        side, edge, rho = s.side, s.xi_c0, _rho(p)
        cx, cxi = _n(p, side)
        lv = level(p, side, edge)
        if s.ax_on:
            out.append(Line(cx, cxi, W(-p.k, -p.d, -p.k * lv, BEV_RELEASE)))
            if p.mu_flank > 0.0:
                out += friction_lines(s, p, u, cx, cxi, lv)
        else:
            out.append(Line(cx, cxi, W(1.0, 0.0, lv + s.d_y, BEV_PRESS)))
            out.append(Line(cx, cxi, W(-1.0, 0.0, -lv, BEV_EXIT)))
        out.append(Line(cx - 1.0, cxi, W(1.0, 0.0, lv - p.x0, TO_FACE)))          # d_b - d_x
        out.append(Line(cx, cxi - side * rho * p.r,                               # d_b - rho d_f
                        W(1.0, 0.0, lv - side * rho * p.r * edge, TO_FLANK)))
    return out


def slots(s, p, up, down, upper, second):
    """
    Return the automaton's slots as chamfered teeth arm them: ``(up, down, upper, second)``.

    In l1 the band's ends x0 + c (and x0 + x_fed) are stage boundaries (exactly on x0, x0 is
    still to be met: :func:`at_x0` decides it), and inside the band the bevels
    (:func:`lines`) take the flanks' place; on the face (l2) the bevels take g6's
    and the apex x0 + reach is a stage boundary (deeper, the flanks are armed); in l5 only
    the stage boundary x0 + x_fed is armed besides the lines.
    """
    W, x = ha.Witness, s.x
    xfed = p.x0 + p.x_fed
    if s.loc == ha.L1 and x >= p.x0:
        lo, hi = sorted((p.x0 + p.chamfer_depth, xfed))
        above = lo if x < lo else (hi if x < hi else None)
        below = hi if x >= hi else (lo if x >= lo else p.x0)
        if x > p.x0:      # exactly on x0, x0 is still to be met (automaton.witnesses): at_x0
            up = W(1.0, 0.0, above, ha.BOUNDARY) if above is not None else W(1.0, 0.0, 0.0, 0)
        down = W(-1.0, 0.0, -below, ha.BOUNDARY)
        if x < p.x0 + p.chamfer_depth:
            upper, second = upper._replace(tag=0), second._replace(tag=0)
    elif s.loc == ha.L2:
        upper = upper._replace(tag=0)
        apex = p.x0 + reach(p)
        up = W(1.0, 0.0, apex, ha.BOUNDARY if x < apex else 0)
    elif s.loc == L5:
        up = W(1.0, 0.0, xfed, ha.BOUNDARY if x < xfed else 0)
        down = W(-1.0, 0.0, -xfed, ha.BOUNDARY if x >= xfed else 0)
        upper, second = upper._replace(tag=0), second._replace(tag=0)
    return up, down, upper, second


def channels(s, p, u):
    """
    ``(Axial, Relative)`` of an l5 state: pressed, a parabola plus kappa e(t) each.

    Sliding (slip ``sx``), with ``g = d_b``, ``v = n + mu_flank sx t``, ``mob = n.M^-1 v``
    and ``b = n.M^-1 f`` (``f`` the actuator force and the shaft torques): ``g'' + mob d g'
    + mob k g = b``, ``g = g_eq + e(t)`` with ``g_eq = b / (mob k)``, and ``q = q0 + q0' t +
    M^-1 f t^2 / 2 - M^-1 v / mob (b t^2 / 2 - g + g0 + g0' t)``: x_s's kappa is ``vx / (m
    mob)``, xi's ``vy r / (J_red mob)`` (bevel_friction.direction).  Stuck, q moves along n alone:
    ``q = q0 + n (g - g0)`` with ``n.M n g'' = n.f - N``, so ``g_eq = n.f / k`` and the
    kappas are n's.  Not pressed, both are free parabolas (Eq. 22-24).
    """
    if not s.ax_on:
        return free_channels(s, p, u)
    return pressed_channels(s, p, u, fr.mode(s, p) == 0)


def free_channels(s, p, u):
    """``(Axial, Relative)`` of free flight from s: parabolas (Eq. 22-24)."""
    return (ha.Axial(s.x, s.v, 0.5 * u.F / p.m, 0.0, 0.0, 0.0, 0.0),
            ha.Relative(s.xi, s.dw, 0.5 * u.a_rel, 0.0, 0.0, 0.0, 0.0))


def pressed_channels(s, p, u, stuck, inc=None):
    """``(Axial, Relative)`` of the pressed Incline ``inc`` of s.side, s.xi_c0 (channels)."""
    inc = fr.incline(p) if inc is None else inc
    F, a_rel, k = u.F, u.a_rel, inc.k
    cx, cxi = _n(p, s.side, inc)
    ed0 = depth_rate(s, p, s.side, inc)
    if stuck:
        nf = cx * F + cxi * p.J_red * a_rel / (p.r * p.r)        # n . f [N]
        e0 = depth(s, p, s.side, s.xi_c0, inc) - nf / k
        kx, kxi = cx, cxi / (p.r * p.r)
        return (ha.Axial(s.x - kx * e0, s.v - kx * ed0, 0.0, kx, e0, ed0, 0.0),
                ha.Relative(s.xi - kxi * e0, s.dw - kxi * ed0, 0.0, kxi, 0.0, 0.0, 0.0))
    vx, vy, mob = fr.direction(p, s.side, s.sx if p.mu_flank > 0.0 else 0, inc)
    b = cx * F / p.m + cxi * a_rel            # n.M^-1 f [m/s^2]: r xi'' = r a_rel free
    e0 = depth(s, p, s.side, s.xi_c0, inc) - b / (mob * k)
    kx = vx / (p.m * mob)
    kxi = vy * p.r / (p.J_red * mob)
    return (ha.Axial(s.x - kx * e0, s.v - kx * ed0, 0.5 * (F / p.m - kx * b), kx, e0, ed0, 0.0),
            ha.Relative(s.xi - kxi * e0, s.dw - kxi * ed0, 0.5 * (a_rel - kxi * b), kxi, 0.0,
                        0.0, 0.0))


def friction_lines(s, p, u, cx, cxi, lv, inc=None,
                   tags=(BEV_STICK, BEV_SLIP_UP, BEV_SLIP_DOWN)):
    """
    Return the pressed bevel's (``inc``) friction witnesses (:class:`Line`), tagged ``tags``.

    Sliding, the slip reversing; stuck, the tangential reaction reaching ``mu_flank N``
    either way (linear in N, so witnesses on ``n . q``).
    """
    W = ha.Witness
    if s.sx:
        tx, txi = fr.tangent(p, s.side, inc)
        return [Line(tx, txi, W(0.0, -s.sx, V_SLIP, tags[0]))]
    a0, cn, ct = fr.tangential(s, p, u, inc)
    k, d = (p.k, p.d) if inc is None else (inc.k, inc.d)
    up, down = cn + p.mu_flank * ct, cn - p.mu_flank * ct    # a0 - up N >= 0, down N - a0 >= 0
    return [Line(cx, cxi, W(-up * k, -up * d, -(up * k * lv + a0), tags[1])),
            Line(cx, cxi, W(down * k, down * d, down * k * lv + a0, tags[2]))]


def slide_or_stick(s, p, u):
    """
    Return the pressed l5 state s with its slip direction ``sx`` set (frictionless: as is).

    ``sign(t . q')``, at zero slip rate bevel_friction.rest_slip; stuck (0), its velocity
    loses the tangential part in the metric of M (bevel_friction.stick).
    """
    if p.mu_flank == 0.0 or not s.ax_on:
        return s
    return slide(s, p, u)


def slide(s, p, u, inc=None):
    """Return the pressed state s sliding ``sign(t . q')`` or stuck (slide_or_stick)."""
    tx, txi = fr.tangent(p, s.side, inc)
    rate = tx * s.v + txi * s.dw
    if rate == 0.0:
        sx = fr.rest_slip(s, p, u, normal_force(s, p, inc), inc)
    else:
        sx = 1 if rate > 0.0 else -1
    return s._replace(sx=sx) if sx else fr.stick(s, p, inc)


def settle(s, p, u):
    """Return the l5 state as a new step's inputs find it: a stuck bevel may slip by them."""
    if p.mu_flank > 0.0 and s.ax_on and s.sx == 0:
        return s._replace(sx=fr.rest_slip(s, p, u, normal_force(s, p)))
    return s


def jump(s, tag, p, u):
    """
    Jump of a bevel witness ``tag`` at s: ``(state, guard or 0)``.

    A bevel met from free flight starts at zero depth (g12); a switch to the nearer feature
    (g14) keeps the spring's energy: pressed if it was and the new contact's force is >= 0,
    else its surface is kept at the depth the sleeve is at (``d_y``, ``y_t``).
    """
    if tag in (BEV_IN_A, BEV_IN_B):
        side = 1 if tag == BEV_IN_A else -1
        base = gap_base(s.xi, p)
        edge = base + p.Phi_b if side > 0 else base
        if s.x >= p.x0 + p.chamfer_depth - X_CORNER:
            # the flank-end corner, where the line meets the band's end (x0 + c): which of
            # the two events comes first is rounding, so the flank's direction decides, as
            # the band's end would (automaton.jump, FLANK_IN): into it a side contact
            if side * s.dw > 0.0:
                return _onto_flank(s._replace(loc=ha.L3, rel_on=True, side=side, xi_c0=edge,
                                              y_t=0.0), p, u), (2 if side > 0 else 3)
            return s._replace(x=p.x0 + p.chamfer_depth), 0       # past it: the band's end
        return slide_or_stick(s._replace(loc=L5, ax_on=True, rel_on=False, side=side,
                                         xi_c0=edge, d_y=0.0, y_t=0.0), p, u), G12
    if tag == BEV_RELEASE:
        return s._replace(ax_on=False, d_y=depth(s, p, s.side, s.xi_c0)), 0
    if tag == BEV_PRESS:
        return slide_or_stick(s._replace(ax_on=True), p, u), 0
    if tag == BEV_STICK:              # the slip reversed: stuck, or sliding back
        back = fr.rest_slip(s, p, u, normal_force(s, p))
        return (s._replace(sx=back) if back == -s.sx else fr.stick(s, p)), 0
    if tag in (BEV_SLIP_UP, BEV_SLIP_DOWN):
        return s._replace(sx=1 if tag == BEV_SLIP_UP else -1), 0
    if tag == BEV_EXIT:
        return s._replace(loc=ha.L1, ax_on=False, d_y=0.0), G13
    # a switch to the nearer feature of the corner (side, edge)
    if tag in (TO_BEVEL_A, TO_BEVEL_B):
        side = 1 if tag == TO_BEVEL_A else -1
        if s.loc == ha.L2:
            edge = tooth_base(s.xi, p) + (p.Phi_b if side > 0 else p.phi)
            src, pressed = 'face', s.ax_on
        else:
            edge, src, pressed = s.xi_c0, 'flank', s.rel_on
        to = 'bevel'
    elif s.loc == ha.L2:                            # TO_FLANK: the nearer of the two
        base = tooth_base(s.xi, p)
        side = 1 if s.xi - base - p.Phi_b <= base + p.phi - s.xi else -1
        edge = base + (p.Phi_b if side > 0 else p.phi)
        src, pressed, to = 'face', s.ax_on, 'flank'
    else:
        side, edge = s.side, s.xi_c0
        src, pressed = ('flank', s.rel_on) if s.loc == ha.L3 else ('bevel', s.ax_on)
        to = 'face' if tag == TO_FACE else 'flank'
    return _enter(s, p, u, _nearest(s, p, side, edge, to, src), side, edge, pressed), G14


def _nearest(s, p, side, edge, to, src):
    """
    Return the feature of the corner (side, edge) to switch to: ``to``, or one nearer still.

    Nearest in energy (module doc) among those the sleeve is inside of, the one it leaves
    (``src``) aside.  A switching line is where ``to`` and ``src`` are equally near, so
    ``to`` is the nearest but at a tie with the third: at the apex of the bevel's region all
    three are equally near, and within ``X_CORNER`` the one whose depth grows slowest is the
    one the sleeve moves into (as :func:`at_x0` decides a corner); nearest by rounding, the
    switches would hand it back and forth at one instant.  A third feature nearer still
    would mean the contact was held wrong before the switch; taking it then is the guard.
    """
    rho = _rho(p)
    D = {'face': s.x - p.x0, 'bevel': depth(s, p, side, edge),
         'flank': rho * side * p.r * (s.xi - edge)}
    rate = {'face': s.v, 'bevel': depth_rate(s, p, side), 'flank': rho * side * p.r * s.dw}
    best = to
    for f in ('face', 'bevel', 'flank'):
        if f in (src, best) or D[f] < 0.0:
            continue
        if D[f] < D[best] - X_CORNER or (D[f] <= D[best] + X_CORNER and rate[f] < rate[best]):
            best = f
    return best


def _enter(s, p, u, feature, side, edge, pressed):
    """
    Return the state in contact with ``feature`` of the corner (side, edge) (g14).

    Pressed if it was and the new contact's force is >= 0, else its surface kept at the
    depth the sleeve is at (``d_y``, ``y_t``): no spring energy appears.
    """
    if feature == 'face':
        on = pressed and ha.face_force(s.x, s.v, p) >= 0.0
        slip = 0 if s.dw != 0.0 else ha.rest_side(s, p, u)
        return s._replace(loc=ha.L2, ax_on=on, side=slip, rel_on=False, y_t=0.0,
                          d_y=0.0 if on else max(0.0, s.x - p.x0))
    if feature == 'bevel':
        new = s._replace(loc=L5, side=side, xi_c0=edge, rel_on=False, y_t=0.0)
        on = pressed and normal_force(new, p) >= 0.0
        return slide_or_stick(new._replace(
            ax_on=on, d_y=0.0 if on else max(0.0, depth(new, p, side, edge))), p, u)
    T = side * ha.side_torque(s.xi, s.dw, edge, p)
    on = pressed and T >= 0.0
    return _onto_flank(s._replace(loc=ha.L3, side=side, xi_c0=edge, ax_on=False, d_y=0.0,
                                  rel_on=on, y_t=0.0 if on else max(0.0, side * (s.xi - edge))),
                       p, u)


def _onto_flank(s, p, u):
    """Return the l3 state s with the flank friction's direction at rest set (automaton)."""
    return s._replace(sx=ha.axial_rest(s, p, u)) if p.mu_flank > 0.0 else s


def energy(s, p):
    """Spring energy [J] of an l5 state: the pressed bevel's, or its kept surface's."""
    d = depth(s, p, s.side, s.xi_c0) if s.ax_on else s.d_y
    return 0.5 * p.k * d * d


def excess(s, p):
    """
    How far [m] the sleeve is inside the tooth's bevels beyond the active contact.

    ``min`` of both bevels' depths less what the l5 contact allows on its own (its depth
    while pressed, its kept surface else); with the face and flank depths of
    automaton.penetration it is inside the tooth only where all are > 0.
    """
    xw = ha.wrap(s.xi, p.phi)
    base = s.xi - xw                              # the tooth is (base + Phi_b, base + phi)
    out = math.inf
    for side, edge in ((1, base + p.Phi_b), (-1, base + p.phi)):
        dep = depth(s, p, side, edge)
        if s.loc == L5 and s.side == side and abs(s.xi_c0 - edge) < 0.5 * p.phi:
            dep -= dep if s.ax_on else s.d_y
        out = min(out, dep)
    return out


def contact_outputs(s, p, u):
    """``(F_c, T_c, T_s)`` of l5: the axial force [N] and torque [N m] (bevel_friction.load)."""
    if not s.ax_on:
        return 0.0, 0.0, 0.0
    N = normal_force(s, p)
    fx0, fx1, tq0, tq1 = fr.load(s, p, u)
    return fx0 + N * fx1, tq0 + N * tq1, tq0 + N * tq1
