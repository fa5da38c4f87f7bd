"""
Back-tapered flanks in free flight and side contacts: l6, and l7 at the root (decision 10).

The flank of side ``+1`` (at the gap's edge ``Phi_b``; -1 at 0) recedes into its tooth by
``tan(beta) (x_s - x0) / r`` down to its root at the front stop ``x0 + h_t``; past the
root (the stop pressed) it goes on parallel to the axis.  On the tapered part the side
contact is l6: an inclined spring-damper of the kind of the chamfer's bevel
(bevel_friction.Incline, at ``90 deg + beta`` from the face: inward normal ``(-sin beta,
side cos beta)``), its spring on the horizontal depth ``d_h = side r (xi - edge) - tan(beta)
(x_s - x0)`` with the flank's ``k_t / r^2`` and ``d_t / r^2``, i.e. ``k_t / (r cos beta)^2``
on the normal depth ``cos(beta) d_h``, with flank friction along the surface.  At the root
the depth is the flat flank's ``side r (xi - edge_root)``: crossing it (g15) keeps the
spring's depth and energy (its rate ``side r xi' - tan(beta) x_s'`` loses the taper's part,
so the damper's force steps by ``d_t tan(beta) x_s' / r^2``), and past it, where the front
stop can press, l3 is the flat side contact, so the stop and the flank never press on one
inclined line at once (two springs on one line would need two transients on one channel).

The root is a kink of the flank: pulled out (``F_act < 0``) against a flank that the
torque presses, the sleeve is pushed back into the root from both sides, by the incline
below it and by the pull above it.  It bounces between the two ever shorter, without end
in finite time (Zeno).  Once a bounce would last less than :data:`T_KINK` the sleeve is
held at the root (l7, a sliding mode: ``x_s = x0 + h_t``, ``x_s' = 0``, the relative
rotation on the flat root flank's spring) for as long as both sides push into it
(:func:`pushes`); it leaves down the incline (l6), up into the stop (l3) or with the
flank's release (l3, where g10 is checked as in any side contact).  The velocity it loses
at the hold, ``m v^2 / 2`` with ``|v| < T_KINK |F| / 2 m``, is dissipated.
"""
import math
from typing import NamedTuple

from . import automaton as ha
from . import bevel
from . import bevel_friction as fr
from .channel import zero_band
from .teeth import tapered

L6, L7 = 6, 7
# witness tags of the tapered flank in free flight and side contacts, and of the hold at
# its root (automaton.jump hands them here)
(TAPER_IN_A, TAPER_IN_B, T_RELEASE, T_PRESS, T_EXIT, T_STICK, T_SLIP_UP, T_SLIP_DOWN,
 TO_ROOT, FROM_ROOT, BELOW_ROOT, KINK_DOWN, KINK_UP, KINK_RELEASE, KINK_SLIP) = range(50, 65)
G15 = 15      # l6 <-> l3 <-> l7: the sleeve passes, or is held at, the tapered flank's root
T_KINK = 1e-5         # s: a bounce at the root shorter than this ends there (l7, or on the stop)
PUSH_MARGIN = 1e-9    # the hold lets go once a side pushes out by this much of the forces


class Pushes(NamedTuple):
    """
    Axial forces [N] on a sleeve at rest at the root, from either side of the kink.

    ``down``: on the incline (l6), > 0 pushing it back up into the root; ``up``: past the
    root (l3, the stop at zero compression), < 0 pushing it back down; ``scale`` [N] the
    size of their terms (for :data:`PUSH_MARGIN`).
    """

    down: float
    up: float
    scale: float

    @property
    def hold(self):
        """Whether they hold the sleeve at the root: both sides push it in."""
        return self.down > 0.0 and self.up <= 0.0


def sides(p):
    """
    Return whether the taper acts in free flight and side contacts (l1, l3, l6, l7).

    Tapered flat-tipped teeth only: with chamfered tips (decision 11) the flanks are flat
    there and the taper acts engaged alone, as before.
    """
    return tapered(p) and p.chamfer_depth == 0.0


def incline(p):
    """Return the tapered flank as a bevel_friction.Incline (module doc): corner at x0."""
    sb, cb = math.sin(p.back_taper), math.cos(p.back_taper)
    w = 1.0 / (p.r * p.r * cb * cb)
    return fr.Incline(-sb, cb, p.k_t * w, p.d_t * w, p.x0)


def root(p):
    """Return the recess [rad] of each flank at its root x0 + h_t (teeth.flank_offset)."""
    return math.tan(p.back_taper) * p.h_t / p.r


def corner(s, p, side):
    """Return the corner angle [rad, unwrapped] at x0 of the flank ``side`` nearest s."""
    base = bevel.gap_base(s.xi, p)
    return base + p.Phi_b if side > 0 else base


def mode(s, p):
    """Return how the l6 flank moves: 0 stuck, else ``side sx`` (bevel.mode)."""
    if p.mu_flank == 0.0 or not s.rel_on:
        return 1
    return s.side * s.sx


def _kept(p):
    """Return the factor [m/rad] from a kept surface y_t (rad of d_h / r) to normal depth."""
    return p.r * math.cos(p.back_taper)


def channels(s, p, u):
    """
    ``(Axial, Relative)`` of an l6 state: the pressed incline's (bevel.pressed_channels).

    Of l7: x_s held at the root, the relative on the flat root flank's spring (l3's).
    """
    if s.loc == L7:
        return (ha.Axial(p.x_f, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                ha.channels(flat(s), p, u)[1])
    if not s.rel_on:
        return bevel.free_channels(s, p, u)
    return bevel.pressed_channels(s, p, u, mode(s, p) == 0, incline(p))


def slots(s, p, u, up, down, upper, second):
    """
    Return the automaton's slots ``(up, down, upper, second)`` as tapered flanks arm them.

    In l1 beyond x0 and short of the root the flanks are :func:`lines` and the root
    ``x0 + h_t`` is a stage boundary; at or past it the flat flanks of the root's recess
    (the automaton's FLANK_IN, moved by :func:`root`) and the root below, where the
    front stop's zone is left with it (the stop's exit, AX_EXIT, at the same x).  In
    l6 the overlap's end (g9 below it) and the root (g15); in l3 (past the root) the root
    below (g15), once the stop has let go.  At rest exactly on the root (where l7 lets go)
    the root only where the forces move the sleeve across it: a channel's velocity there
    is 0 only to its rounding, and that must not take the sleeve back over the root it is
    pushed away from.
    """
    W, x, xfed, xf = ha.Witness, s.x, p.x0 + p.x_fed, p.x_f
    if s.loc == ha.L1 and x >= p.x0:
        if x < xf:
            upper, second = upper._replace(tag=0), second._replace(tag=0)
            if x >= xfed:
                # the root; where the stop's press is armed at its level or below (no
                # kept d_y, or d_y < 0 by rounding) it comes first: the root's nudge could
                # take the sleeve past the press's band
                up = W(1.0, 0.0, xf, ha.BOUNDARY if s.ax_on or s.d_y > 0.0 else 0)
        else:
            base, o = bevel.gap_base(s.xi, p), root(p)
            upper = W(1.0, 0.0, base + p.Phi_b + o, ha.FLANK_IN)
            second = W(-1.0, 0.0, -(base - o), ha.FLANK_IN)
            down = W(-1.0, 0.0, -xf, BELOW_ROOT)
    elif s.loc == L6:
        up = W(1.0, 0.0, xfed, ha.BOUNDARY) if x < min(xfed, xf) else W(1.0, 0.0, xf, TO_ROOT)
        down = W(-1.0, 0.0, -p.x0, ha.G9) if x < xfed else W(-1.0, 0.0, -xfed, ha.BOUNDARY)
        if x == xf and s.v == 0.0 and not (pushes(s, p, u).down if s.rel_on else u.F) > 0.0:
            up = up._replace(tag=0)
    elif s.loc == ha.L3:
        down = W(-1.0, 0.0, -xf, FROM_ROOT)
        # and pressing the stop: it lets go before the sleeve can leave its surface (armed,
        # the root came back from a stop pressed a rounding deep, at every step's start)
        if s.ax_on or (x == xf and s.v == 0.0
                       and not u.F + p.mu_flank * ha.flank_normal(s, p, u) < 0.0):
            down = down._replace(tag=0)
    return up, down, upper, second


def lines(s, p, u):
    """
    Return the tapered flanks' :class:`bevel.Line` witnesses of state s.

    In l1 between x0 and the root the two flanks of the gap (the normal depth reaching 0:
    l1 -> l6, g2 / g3); in l6 the pressed flank letting go (its force N back to 0) and with
    friction its slip reversing or, stuck, breaking loose (bevel.friction_lines), or, let
    go, pressing again at its kept surface or left (the depth back to 0: g7); in l7 the
    hold's ends (:func:`_hold_lines`).
    """
    W, out, inc = ha.Witness, [], incline(p)
    # exactly on x0 (a step ended there) only moving in: the lines go on below x0, where
    # there is no tooth, and a sleeve that leaves from x0 would meet them there
    if s.loc == ha.L1 and p.x0 <= s.x < p.x_f and (s.x > p.x0 or s.v > 0.0):
        for side, tag in ((1, TAPER_IN_A), (-1, TAPER_IN_B)):
            cx, cxi = bevel._n(p, side, inc)
            out.append(bevel.Line(cx, cxi, W(1.0, 0.0, bevel.level(p, side, corner(s, p, side),
                                                                   inc), tag)))
    elif s.loc == L6:
        cx, cxi = bevel._n(p, s.side, inc)
        lv = bevel.level(p, s.side, s.xi_c0, inc)
        if s.rel_on:
            out.append(bevel.Line(cx, cxi, W(-inc.k, -inc.d, -inc.k * lv, T_RELEASE)))
            if p.mu_flank > 0.0:
                out += bevel.friction_lines(s, p, u, cx, cxi, lv, inc,
                                            (T_STICK, T_SLIP_UP, T_SLIP_DOWN))
        else:
            out.append(bevel.Line(cx, cxi, W(1.0, 0.0, lv + s.y_t * _kept(p), T_PRESS)))
            out.append(bevel.Line(cx, cxi, W(-1.0, 0.0, -lv, T_EXIT)))
    elif s.loc == L7:
        out += _hold_lines(s, p, u)
    return out


def _slide(s, p, u):
    """Return the pressed l6 state s with its slip set (bevel.slide; frictionless: as is)."""
    return bevel.slide(s, p, u, incline(p)) if p.mu_flank > 0.0 and s.rel_on else s


def jump(s, tag, p, u):
    """
    Jump of a tapered flank's witness ``tag`` at s (l1, l3 or l6): ``(state, guard or 0)``.

    Met from free flight the flank's spring starts at zero depth (g2, g3: l1 -> l6); it
    lets go at zero force and keeps its surface (``y_t``, rad of ``d_h / r``) until it is
    pressed again or left (g7); g9 leaves it below x0 + x_fed, as a flat flank.  At the root
    (g15) the flank's depth, pressed flag and kept surface carry over between l6 (its
    corner at x0 in ``xi_c0``) and the flat l3 past it (the root's angle in ``xi_c0``); the
    front stop's kept surface is let go on the way up (it is met again at once) and down.
    """
    if tag in (TAPER_IN_A, TAPER_IN_B):
        side = 1 if tag == TAPER_IN_A else -1
        new = s._replace(loc=L6, ax_on=False, rel_on=True, side=side, xi_c0=corner(s, p, side),
                         d_y=0.0, y_t=0.0)
        return _slide(new, p, u), (2 if side > 0 else 3)
    if tag == T_RELEASE:
        dep = bevel.depth(s, p, s.side, s.xi_c0, incline(p))
        return s._replace(rel_on=False, y_t=dep / _kept(p)), 0
    if tag == T_PRESS:
        return _slide(s._replace(rel_on=True), p, u), 0
    if tag == T_EXIT:
        return s._replace(loc=ha.L1, rel_on=False, y_t=0.0), 7
    if tag == T_STICK:                # the slip reversed: stuck, or sliding back
        inc = incline(p)
        back = fr.rest_slip(s, p, u, bevel.normal_force(s, p, inc), inc)
        return (s._replace(sx=back) if back == -s.sx else fr.stick(s, p, inc)), 0
    if tag in (T_SLIP_UP, T_SLIP_DOWN):
        return s._replace(sx=1 if tag == T_SLIP_UP else -1), 0
    if tag == TO_ROOT:                # onto the stop's surface (XF_PRESS takes it at once)
        new = s._replace(loc=ha.L3, x=p.x_f, xi_c0=s.xi_c0 + s.side * root(p), ax_on=False,
                         d_y=0.0)
        if s.rel_on and u.F < 0.0 and 2.0 * p.m * s.v < -u.F * T_KINK and holds(new, p, u):
            return new._replace(loc=L7, v=0.0), G15
        if p.mu_flank > 0.0:
            new = new._replace(sx=ha.axial_rest(new, p, u))
        return new, G15
    if tag == FROM_ROOT:
        if s.rel_on and not s.ax_on:
            # a bounce below the root shorter than T_KINK ends at once: held at the kink
            # where the pull above pushes back, else back up on the stop (out of it at a
            # crawl, the incline and a push as small as 1e-6 N bounced it at 5 kHz)
            at = s._replace(x=p.x_f, d_y=0.0)
            f = pushes(at, p, u)
            if 2.0 * p.m * -s.v < f.down * T_KINK and f.down > 0.0:
                return (at._replace(loc=L7, v=0.0), G15) if f.hold else (_up(at), 0)
        return _down(s._replace(x=p.x_f), p, u), G15
    if s.loc == L7:
        return _hold_jump(s, tag, p, u)
    if tag == BELOW_ROOT:             # l1 out of the front stop's zone: its surface let go
        return (s if s.ax_on else s._replace(d_y=0.0)), 0
    if tag == ha.G9:                  # slid back out of the overlap: the flank let go
        return s._replace(loc=ha.L1, rel_on=False, y_t=0.0), 9
    return s, 0                       # a stage boundary


def settle(s, p, u):
    """
    Return the l6 or l7 state as a new step's inputs find it.

    A stuck flank may slip by them; the hold at the root lets go where they push the sleeve
    out of it, as l3 at rest there: pushed in, on the stop (:func:`_up`), else its next
    events take it down the incline.
    """
    if s.loc == L7:
        f = pushes(s, p, u)
        if f.hold:
            return s
        return ha.settle(_up(s) if f.up > 0.0 else flat(s), p, u)
    if p.mu_flank > 0.0 and s.rel_on and s.sx == 0:
        inc = incline(p)
        return s._replace(sx=fr.rest_slip(s, p, u, bevel.normal_force(s, p, inc), inc))
    return s


def depth(s, p):
    """Return the l6 flank's horizontal depth [rad] ``d_h / r``: pressed, its own; else kept."""
    if s.rel_on:
        return bevel.depth(s, p, s.side, s.xi_c0, incline(p)) / _kept(p)
    return s.y_t


def energy(s, p):
    """Spring energy [J] of an l6 state: ``k_t / 2 (d_h / r)^2``, pressed or kept."""
    return 0.5 * p.k_t * depth(s, p) ** 2


def contact_outputs(s, p, u):
    """``(F_c, T_c, T_s)`` of l6: no face force, the flank's torque [N m] on the relative."""
    if not s.rel_on:
        return 0.0, 0.0, 0.0
    inc = incline(p)
    N = bevel.normal_force(s, p, inc)
    _, _, tq0, tq1 = fr.load(s, p, u, mode(s, p) == 0, inc)
    return 0.0, tq0 + N * tq1, tq0 + N * tq1


def flat(s):
    """Return the l7 state s as the flat side contact at the root it holds (l3)."""
    return s._replace(loc=ha.L3)


def _up(s):
    """
    Return the root state s (l3 or l7) at rest on the front stop, pressing it from zero.

    Pressed at once, not by the press's event: a push into it as small as 1e-12 N moves the
    sleeve less than x's rounding in a step, and the stop's press and release, each within
    the rounding of its witness, took turns without end at the step's end (a ZenoError).
    """
    return flat(s)._replace(v=0.0, ax_on=True, d_y=0.0)


def _down(s, p, u):
    """Return the root state s (l3 or l7, x_s = x0 + h_t) on the incline below it (l6)."""
    return _slide(s._replace(loc=L6, xi_c0=corner(s, p, s.side), ax_on=False, d_y=0.0),
                  p, u)


def _incline_slip(s6, p, u, inc):
    """Return the slip of the pressed l6 state s6 at x_s' = 0: sign(t . q'), else Coulomb's."""
    rate = fr.tangent(p, s6.side, inc)[1] * s6.dw
    if rate != 0.0 or p.mu_flank == 0.0:
        return 1 if rate >= 0.0 else -1
    return fr.rest_slip(s6, p, u, bevel.normal_force(s6, p, inc), inc)


def _load(s, p, u, inc):
    """Return ``(fx0, fx1)`` [N, -] of the incline at the root state s at rest (fr.load)."""
    s6 = s._replace(loc=L6, v=0.0, xi_c0=corner(s, p, s.side))
    sx = _incline_slip(s6, p, u, inc)
    fx0, fx1, _, _ = fr.load(s6._replace(sx=sx), p, u, p.mu_flank > 0.0 and sx == 0, inc)
    return fx0, fx1, s6, sx


def pushes(s, p, u):
    """
    Return the :class:`Pushes` on the pressed root state s (x_s = x0 + h_t, at rest).

    Below, on the incline, the actuator force less the flank's load along the axis
    (bevel_friction.load, with the slip the relative rotation gives it); above, the actuator
    force against the flat flank's friction ``mu_flank N`` (decision 8; the stop, at zero
    compression, adds nothing).
    """
    inc = incline(p)
    fx0, fx1, s6, _ = _load(s, p, u, inc)
    return _pushes(s, p, u, inc, fx0, fx1, s6)


def _pushes(s, p, u, inc, fx0, fx1, s6):
    """Return :func:`pushes` from the incline's load ``fx0, fx1`` at the l6 state s6 (_load)."""
    N = bevel.normal_force(s6, p, inc)
    N_h = ha.flank_normal(flat(s), p, u)
    return Pushes(u.F - fx0 - fx1 * N, u.F - p.mu_flank * N_h,
                  abs(u.F) + abs(fx0) + abs(fx1 * N) + p.mu_flank * abs(N_h))


def holds(s, p, u):
    """Return whether the root holds the pressed sleeve s at rest: both sides push it in."""
    return pushes(s, p, u).hold


def _hold_lines(s, p, u):
    """
    Return the l7 hold's witnesses (bevel.Line on ``xi``; x_s stays).

    The incline's push falling past :data:`PUSH_MARGIN` of the forces to 0 (down the
    incline, KINK_DOWN), with flank friction the flat flank's ``mu_flank N`` falling to
    ``F_act`` (up into the stop, KINK_UP) and the relative rotation reversing (the
    incline's slip with it, KINK_SLIP); the flank's force back to 0 (KINK_RELEASE).
    """
    W, inc, out = ha.Witness, incline(p), []
    fx0, fx1, s6, sx = _load(s, p, u, inc)
    cx, cxi = bevel._n(p, s.side, inc)
    lv = bevel.level(p, s.side, s6.xi_c0, inc) - cx * p.x_f
    dz = PUSH_MARGIN * _pushes(s, p, u, inc, fx0, fx1, s6).scale
    # fx0 + fx1 N - F_act >= dz with N = k (cxi xi - lv) + d cxi xi'
    a, b, c = fx1 * inc.k * cxi, fx1 * inc.d * cxi, fx1 * inc.k * lv - fx0 + u.F
    out.append(bevel.Line(0.0, 1.0, W(a, b, c + _margin(dz, a, b, c, s), KINK_DOWN)))
    fa, fb, fc = ha.flank_law(p, s.xi_c0, s.side)
    out.append(bevel.Line(0.0, 1.0, W(-fa, -fb, -fc, KINK_RELEASE)))
    if p.mu_flank > 0.0:
        m_r = p.mu_flank / p.r                   # F_act - mu_flank N >= dz
        a, b, c = -m_r * fa, -m_r * fb, -m_r * fc - u.F
        out.append(bevel.Line(0.0, 1.0, W(a, b, c + _margin(dz, a, b, c, s), KINK_UP)))
        txi = fr.tangent(p, s.side, inc)[1]      # t . q' = txi xi' at rest axially
        for way in ((sx,) if sx else (1, -1)):   # the rotation reversing
            out.append(bevel.Line(0.0, 1.0, W(0.0, -way * math.copysign(1.0, txi),
                                              bevel.V_SLIP / abs(txi), KINK_SLIP)))
    return out


def _margin(dz, a, b, c, s):
    """
    Return the margin [N] a hold's line keeps: ``dz``, or past its rounding where wider.

    The line's terms are the stiff flank spring's (``k xi``, some 1e4 times the forces its
    difference leaves): within their rounding the start rule takes the line as at zero,
    and a held sleeve would let go by the rounding of its rotation's rate, then be held
    again at once, without end (a pull of exactly the pull-in, review 2026-12-25).
    """
    return max(dz, 4.0 * zero_band(a, b, c, s.xi, s.dw))


def _hold_jump(s, tag, p, u):
    """
    Jump of the l7 hold's witness ``tag``: ``(state, guard or 0)``.

    Down the incline (l6) or, up or the flank let go, the flat side contact at the root
    (l3: the stop's press, g10 on the flank's release as in l3, taken by automaton.jump).
    A reversed rotation keeps the hold where it still holds, else the sleeve leaves it the
    way the forces now push it.
    """
    if tag == KINK_DOWN:
        return _down(s, p, u), G15
    if tag == KINK_UP:
        return flat(s)._replace(sx=1), G15
    if tag == KINK_RELEASE:
        new, guard = ha.jump(flat(s), ha.Witness(0.0, 0.0, 0.0, ha.REL_RELEASE), p, u)
        return new, guard or G15
    if holds(s, p, u):                    # KINK_SLIP
        return s, 0
    if pushes(s, p, u).up > 0.0:          # the reversed slip let the push up win
        return flat(s)._replace(sx=1), G15
    return _down(s, p, u), G15
