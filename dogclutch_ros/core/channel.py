"""
Closed-form trajectories of one scalar coordinate and exact location of its witnesses.

Inside every location of the automaton each coordinate obeys a constant-coefficient
second-order ODE ``M q'' + C q' + K (q - L) = F`` (Eq. 14, 19, 21, 22-30 with the actuator
force held), so it is written exactly as::

    q(t) = p0 + p1 t + p2 t^2 + kappa * e(t)

where ``e`` is the homogeneous response of a damped oscillator (:class:`Fast`).  The face
friction of l2 couples the relative angle to the axial spring; that coupling is exactly a
scaled copy of the axial ``e`` (``kappa``), see :mod:`dogclutch_ros.core.automaton`.

Witness functions are linear: ``g(t) = a q + b q' - c``.  An event is the first instant
``g`` crosses from negative to non-negative (or sits at zero at the start, moving up).  On
the polynomial part roots are exact; while the stiff transient matters the witness is cut
at the transient's extrema into pieces where it is monotone, so every crossing is
bracketed, and refined to :data:`T_TOL`.

The rules of that search (the start rule, the polynomial's up-crossing, the horizon,
the refinement of a bracket, the nudge past a root, the monotone path) are the module's
functions, written once with ``xp`` (:func:`~dogclutch_ros.core.xp.rule`):
:mod:`~dogclutch_ros.core.batch_events` runs them on numpy rows, :class:`Channel` on floats.
"""
import functools
import math
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np

from .xp import ARRAY, rule, SCALAR

T_TOL = 1e-14      # s, width of the bracket an event time is refined to (needed: 1e-9)
_REL_ZERO = 1e-12  # a witness this close to zero at t = 0 is on its boundary,
_T_ZERO = 4 * T_TOL   # and so is one that its own rate takes this long [s] to reach
_TINY = 1e-280     # a transient this small next to the polynomial part has decayed away
_DECADES_12 = math.log(1e12)   # time constants until a transient is 1e-12 of itself
_SMALLEST = 5e-324             # a floor that cannot underflow to 0
_FAR = 1e300                   # s, later than any step
_LONG = 1e30                   # s, a grid step longer than any step
_ROOT_BRACKET = 1e-9           # s, each side of a polynomial root re-bracketed on g itself
_REFINE_MOST = 200             # refinement steps at most (some 6 reach T_TOL)
_T_PAST = T_TOL / 64           # s, a Newton sample's push past its root estimate
_NUDGE_REL, _NUDGE_ABS = 1e-15, 1e-18   # first step [-, s] past a root, far below T_TOL,
_NUDGE_MOST = 1100                      # doubled this often at most (past any T)
_PROBE = 1e-3                           # of the grid step: the longest first step of a probe
WORK_BUDGET = 2_000_000                 # witness samples one step may take (Simulator's)

# The event rules (:func:`~dogclutch_ros.core.xp.rule`) are written once with ``xp``; the
# batch evaluates them on numpy rows (EV_ARRAY: xp.ARRAY and the operations more they need),
# the Simulator on Python floats through the same source compiled for floats (``.scalar``).
EV_ARRAY = SimpleNamespace(**vars(ARRAY), sqrt=np.sqrt, minimum=np.minimum, any=np.any)


class ZenoError(RuntimeError):
    """A step cannot finish: too many events, or too much work to find them."""


class Hit(NamedTuple):
    """
    An event found in a segment: time t [s] from its start and its Witness (None: none).

    ``g`` is the witness there as the state will be computed: >= 0 past its root, < 0 where
    the start rule took it on its boundary and the step ended before it rose (within T).
    """

    t: object
    w: object
    g: object = None


NO_HIT = Hit(None, None)


class Budget:
    """Witness samples one advance may still take; past them the step cannot finish."""

    __slots__ = ('left',)

    def __init__(self, samples):
        self.left = samples

    def spend(self, n):
        """Take n samples; raise ZenoError when there are none left."""
        self.left -= n
        if self.left < 0:
            raise ZenoError('the contact transients need more witness samples than one '
                            'step may take (stiffness against mass far out of range?)')


class Fast:
    """
    Homogeneous response ``e'' + 2 zeta w e' + w^2 e = 0`` from ``e(0), e'(0)``.

    ``w`` [rad/s] and ``zeta`` are numbers; ``e0``, ``ed0`` and the times may be arrays of a
    batch (``xp`` ARRAY), except for :meth:`extrema_iter`.
    """

    __slots__ = ('kind', 'A', 'B', 's1', 's2', 'sig', 'wd', 'w', 'decay', 'amp', 'ampd', 'h',
                 'h_const', 'C1', 'C2', 'xp', '_zeta')

    def __init__(self, e0, ed0, w, zeta, xp=SCALAR):
        self.xp = xp
        self.w = w
        self._zeta = zeta
        self.h = 0.5 / w                         # sample step: ~12 samples per period
        self.h_const = _LONG                     # step where the polynomial part is constant
        if zeta < 1.0 - 1e-7:                    # underdamped
            self.kind = 0
            self.sig = zeta * w
            self.wd = w * math.sqrt(1.0 - zeta * zeta)
            half = math.pi / self.wd             # a whole number of steps between extrema
            self.h = half / math.ceil(half / self.h)
            self.h_const = half
            self.A = e0
            self.B = (ed0 + self.sig * e0) / self.wd
            r = xp.hypot(self.A, self.B)
            self.decay, self.amp, self.ampd = self.sig, r, r * w
            self.C1 = self.B * self.wd - self.sig * self.A      # e' = e^{-st}(C1 cos - C2 sin)
            self.C2 = self.A * self.wd + self.sig * self.B
        elif zeta > 1.0 + 1e-7:                  # overdamped; s2 first avoids cancellation
            self.kind = 1
            self.s2 = -w * (zeta + math.sqrt(zeta * zeta - 1.0))
            self.s1 = w * w / self.s2
            self.A = (ed0 - self.s2 * e0) / (self.s1 - self.s2)
            self.B = e0 - self.A
            self.decay = -self.s1
            self.amp = abs(self.A) + abs(self.B)
            self.ampd = abs(self.A * self.s1) + abs(self.B * self.s2)
        else:                                    # critical
            self.kind = 2
            self._zeta = 1.0                     # the form's: at, accel and slope agree
            self.A = e0
            self.B = ed0 + w * e0
            self.decay = 0.5 * w                 # t e^{-wt} <= 2/(e w) e^{-wt/2}
            self.amp = abs(self.A) + abs(self.B) / w
            self.ampd = w * self.amp + abs(self.B)

    def at(self, t):
        """Return ``(e(t), e'(t))``."""
        k, xp = self.kind, self.xp
        if k == 0:
            x = xp.exp(-self.sig * t)
            wt = self.wd * t
            c = xp.cos(wt)
            s = xp.sin(wt)
            return x * (self.A * c + self.B * s), x * (self.C1 * c - self.C2 * s)
        if k == 1:
            e1 = self.A * xp.exp(self.s1 * t)
            e2 = self.B * xp.exp(self.s2 * t)
            return e1 + e2, self.s1 * e1 + self.s2 * e2
        x = xp.exp(-self.w * t)
        return (self.A + self.B * t) * x, (self.B - self.w * (self.A + self.B * t)) * x

    def higher(self, e, ed):
        """Return ``(e'', e''')`` from ``(e, e')`` (the oscillator's own equation)."""
        edd = self.accel(e, ed)
        return edd, self.accel(ed, edd)

    def accel(self, e, ed):
        """Return ``e''`` from ``(e, e')`` (the oscillator's own equation)."""
        return -2.0 * self._zeta * self.w * ed - self.w * self.w * e

    def extrema_iter(self, a, b):
        """
        Yield, in increasing order, the times > 0 where ``a e + b e'`` is stationary.

        Between two of them it is monotone.  The underdamped response has one every half
        damped period; the others have at most one.  The last value yielded is inf.
        """
        k = self.kind
        if k == 0:
            A, B, s, wd = self.A, self.B, self.sig, self.wd
            Ca = a * A + b * (B * wd - s * A)     # f = e^{-st}(Ca cos + Cb sin)
            Cb = a * B - b * (A * wd + s * B)
            P = Cb * wd - s * Ca                  # f' = e^{-st}(P cos + Q sin)
            Q = -Ca * wd - s * Cb
            if P != 0.0 or Q != 0.0:
                half = math.pi / wd
                t0 = math.atan2(P, -Q) / wd       # P cos + Q sin = 0
                t0 -= half * math.floor(t0 / half)
                i = 0 if t0 > 0.0 else 1
                while True:
                    yield t0 + i * half
                    i += 1
        elif k == 1:
            c1 = self.A * (a + b * self.s1) * self.s1
            c2 = self.B * (a + b * self.s2) * self.s2
            if c1 != 0.0 and c2 != 0.0 and (c1 > 0) != (c2 > 0):
                t0 = math.log(-c2 / c1) / (self.s1 - self.s2)
                if t0 > 0.0:
                    yield t0
        else:
            w = self.w
            C = a * self.A + b * (self.B - w * self.A)
            D = a * self.B - b * w * self.B
            if D != 0.0:
                t0 = (D - w * C) / (w * D)
                if t0 > 0.0:
                    yield t0
        yield math.inf

    def grid(self, a, b, const):
        """
        Return ``(t1, h)`` [s]: the witness grid, first sample in (0, h] and step h.

        The grid has every extremum of ``a e + b e'`` on it (:meth:`extrema_iter`), so
        between samples the transient part is monotone.  Where the polynomial part is
        constant (``const``) that makes the witness monotone and the extrema suffice;
        elsewhere the step is ~1/12 of a period.
        """
        xp = self.xp
        h = xp.where(const, self.h_const, self.h)
        if self.kind == 0:
            A, B, s, wd = self.A, self.B, self.sig, self.wd
            Ca = a * A + b * (B * wd - s * A)
            Cb = a * B - b * (A * wd + s * B)
            t0 = xp.atan2(Cb * wd - s * Ca, Ca * wd + s * Cb) / wd
        elif self.kind == 1:
            c1 = self.A * (a + b * self.s1) * self.s1
            c2 = self.B * (a + b * self.s2) * self.s2
            ok = c1 * c2 < 0.0
            t0 = xp.where(ok, xp.log(xp.where(ok, -c2 / xp.where(ok, c1, 1.0), 1.0))
                          / (self.s1 - self.s2), 0.0)
        else:
            w = self.w
            C = a * self.A + b * (self.B - w * self.A)
            D = a * self.B - b * w * self.B
            t0 = xp.where(D != 0.0, (D - w * C) / (w * xp.where(D != 0.0, D, 1.0)), 0.0)
        ph = t0 - h * xp.floor(t0 / h)
        return xp.where(ph > 0.0, ph, h), h

    def slope(self, a, b):
        """Return ``(a', b')``: ``(a e + b e')' = a' e + b' e'`` (by :meth:`accel`)."""
        return -b * self.w * self.w, a - 2.0 * self._zeta * self.w * b

    def bends(self, a, b):
        """
        Return ``inside(t0, t1)``: whether ``(a e + b e')'`` has an extremum in (t0, t1).

        Between two of them the slope of ``a e + b e'`` is monotone (its inflections,
        :meth:`extrema_iter` of :meth:`slope`): evenly spaced for the underdamped response,
        one at most for the others.  Near one it answers yes (what may bend is halved).
        """
        it = self.extrema_iter(*self.slope(a, b))
        first = next(it)
        half = next(it, math.inf) - first

        def inside(t0, t1):
            if first >= t1:
                return False
            if half == math.inf or half <= 0.0:
                return first > t0 - 1e-3 * (t1 - t0)
            k = math.floor((t1 - first) / half)       # the last inflection at or before t1
            return first + k * half > t0 - 1e-3 * (t1 - t0)
        return inside

    def extrema(self, a, b, T, most=4):
        """Return the times in (0, T) where ``a e + b e'`` is stationary (``most`` at most)."""
        out = []
        for t in self.extrema_iter(a, b):
            if t >= T or len(out) >= most:
                break
            out.append(t)
        return out


class Channel:
    """``q(t) = p0 + p1 t + p2 t^2 + kappa e(t)`` for one coordinate (SI units)."""

    __slots__ = ('p0', 'p1', 'p2', 'kappa', 'fast', 'budget')

    def __init__(self, p0, p1, p2, kappa=0.0, fast=None, budget=None):
        self.p0, self.p1, self.p2, self.kappa, self.fast = p0, p1, p2, kappa, fast
        self.budget = budget if budget is not None else Budget(float('inf'))

    def at(self, t):
        """Return ``(q(t), q'(t))``."""
        q = self.p0 + t * (self.p1 + t * self.p2)
        qd = self.p1 + 2.0 * self.p2 * t
        if self.fast is None:
            return q, qd
        e, ed = self.fast.at(t)
        return q + self.kappa * e, qd + self.kappa * ed

    def at2(self, t):
        """Return ``(q(t), q'(t), q''(t))``: :meth:`at` and the exact second derivative."""
        q = self.p0 + t * (self.p1 + t * self.p2)
        qd = self.p1 + 2.0 * self.p2 * t
        qdd = 2.0 * self.p2
        if self.fast is None:
            return q, qd, qdd
        e, ed = self.fast.at(t)
        k = self.kappa
        return q + k * e, qd + k * ed, qdd + k * self.fast.accel(e, ed)

    def derivs(self, t=0.0):
        """Return the second and third derivatives of q at t (they decide a zero witness)."""
        qdd, qddd = 2.0 * self.p2, 0.0
        if self.fast is not None:                # kappa = 0: adds exact zeros
            e, ed = self.fast.at(t)
            edd, eddd = self.fast.higher(e, ed)
            qdd += self.kappa * edd
            qddd += self.kappa * eddd
        return qdd, qddd

    def first_event(self, ws, T, monotone=False):
        """
        Earliest event among witnesses ``ws`` of this channel within [0, T].

        ``ws`` holds records with fields ``a, b, c`` of ``g = a q + b q' - c``; an event is
        ``g`` crossing from < 0 to >= 0, or ``g`` at zero at t = 0 with its first non-zero
        derivative pointing up (an event exactly on a step boundary).  Between consecutive
        extrema of the transient part the witness is monotone where the polynomial part is
        (:meth:`Fast.extrema_iter`), so those pieces bracket every crossing, grazing ones
        too.  With ``monotone`` every witness is known to be monotone on [0, T] (the sleeve
        sliding under flank friction between the events that change its direction or its
        net force, automaton.witnesses), so its end values bracket its crossing
        (:func:`monotone_event`): its parts may be large and opposite there, where piece
        bounds could not decide.  Returns a
        :class:`Hit` (:data:`NO_HIT`: none).  The rules are the module's functions, which
        the batch (:mod:`~dogclutch_ros.core.batch_events`) applies to its rows.
        """
        q0, qd0 = self.at(0.0)
        derivs = None
        best_t, best_w = None, None
        for w in ws:
            a, b, c = w.a, w.b, w.c
            g0 = a * q0 + b * qd0 - c
            dip = None
            G, gf, matters = witness_parts(a, b, c, self)
            # with b = 0, g'(0) = a q'(0): the derivatives are needed only near zero
            if b != 0.0 or on_boundary(g0, a, b, c, q0, qd0, a * qd0):
                if derivs is None:
                    derivs = self.derivs()
                qdd, qddd = derivs
                up = a * qd0 + b * qdd
                if on_boundary(g0, a, b, c, q0, qd0, up):
                    curv = a * qdd + b * qddd
                    if moving_in(up, curv):          # and moving in: now
                        t0 = _now_at(self._g(a, b, c), G, matters,
                                     start_band(a, b, c, q0, qd0, gf), up,
                                     probe_cap(self.fast), T, None)
                        if t0 < math.inf:
                            best_t, best_w = t0, w
                            break
                    g_raw, g0 = g0, 0.0
                    dip = (up, curv)
            lim = T if best_t is None else best_t
            if monotone:
                # the batch's rule too (batch_events): the start as computed, a dip's return
                g = self._g(a, b, c)
                back = math.inf if dip is None or self.fast is None else \
                    _returns_at(g, *dip, G, gf, self.fast, None)
                t = _monotone_event(g, functools.partial(_refine, self._gd(a, b, c)),
                                    g0 if dip is None else g_raw, back, lim, None)
                if t == math.inf:
                    t = None
            elif not matters:
                # reached keeps inf (no root) as it is: it is called on a root only (59 of
                # case 1's 81 witnesses here have none)
                t = _upcross(G, 0.0, lim, g0 < 0.0, None)
                if t < math.inf:
                    t = _reached(self._g(a, b, c), t, G, lim, None)
                if t == math.inf:
                    # the root rounded just past the end (g as the state will be computed)
                    t = lim if g0 < 0.0 and self._g(a, b, c)(lim) >= 0.0 else None
            else:
                t = self._transient_event(a, b, c, G, gf, g0, T, lim)
                if dip is not None:
                    td = _returns_at(self._g(a, b, c), *dip, G, gf, self.fast, None)
                    if td <= lim and (t is None or td < t):
                        t = td
            if t is not None and (best_t is None or t < best_t):
                best_t, best_w = t, w
        if best_t is None:
            return NO_HIT
        # only the winner needs to be past its root
        g = self._g(best_w.a, best_w.b, best_w.c)
        t = _nudge(g, best_t, T, None)
        return Hit(t, best_w, g(t))

    def _transient_event(self, a, b, c, G, gf, g0, T, lim):
        """
        First up-crossing in (0, lim] where the transient matters.

        The witness is sampled on the transient's grid (:meth:`Fast.grid`, every extremum
        on it), so each piece between samples is one where the transient part is monotone;
        past the :func:`horizon` only the polynomial part can cross (or the pieces go on to
        the :func:`far_horizon`).  A crossing after which g leaves its rounding's band
        (:func:`band_at`) downward is the rounding's (:func:`risen`): the scan goes on from
        there, armed.
        """
        fast = self.fast
        t_h = _horizon(fast, G, gf, T, None)
        g, gd = self._g(a, b, c), self._gd(a, b, c)
        G0, G1, G2 = G
        kap, e_at, spend = self.kappa, fast.at, self.budget.spend

        def parts(t):                            # (t, the parts of g, e, e'): _piece
            spend(1)
            e, ed = e_at(t)
            return t, G0 + t * (G1 + t * G2), kap * (a * e + b * ed), e, ed

        lazy = []                                # the slopes' rules, made where first needed

        def monotone(lo, hi):                    # g' has one sign on [lo, hi]: _piece
            if not lazy:
                sa, sb = fast.slope(a, b)
                lazy.extend((sa, sb, *fast.slope(sa, sb), fast.bends(a, b),
                             fast.bends(sa, sb)))
            sa, sb, qa, qb, bends, bends2 = lazy
            t0, t1 = lo[0], hi[0]
            D0, D1 = G1 + 2.0 * G2 * t0, G1 + 2.0 * G2 * t1
            E0, E1 = kap * (sa * lo[3] + sb * lo[4]), kap * (sa * hi[3] + sb * hi[4])
            if ((max(D0, D1) + max(E0, E1) <= 0.0 or min(D0, D1) + min(E0, E1) >= 0.0)
                    and not bends(t0, t1)):
                return True
            # else g'' of one sign (its transient part monotone): g' monotone, its ends decide
            F0, F1 = kap * (qa * lo[3] + qb * lo[4]), kap * (qa * hi[3] + qb * hi[4])
            return ((2.0 * G2 + max(F0, F1) <= 0.0 or 2.0 * G2 + min(F0, F1) >= 0.0)
                    and (D0 + E0) * (D1 + E1) >= 0.0 and not bends2(t0, t1))

        cap, decay = probe_cap(fast), fast.decay
        grid = []                                # (cut, first sample, step): made at need
        # the scan's prev, armed, grid index, and armed before its last piece
        at = [parts(0.0), g0 < 0.0, 0, g0 < 0.0]

        def scan(stop):                          # the pieces up to stop: the first crossing
            prev, armed, k, _ = at
            before = armed
            if prev[0] < stop and not grid:
                grid.extend((-G1 / (2.0 * G2) if G2 != 0.0 else 0.0,    # the polynomial's turn
                             *fast.grid(a, b, (G1 == 0.0) & (G2 == 0.0))))
            while prev[0] < stop:
                cut, ph, h = grid
                t = min(ph + k * h, stop)
                if t <= prev[0]:                 # passed by a crossing of the rounding
                    k += 1
                    continue
                if prev[0] < cut < t:
                    t = cut
                else:
                    k += 1
                nxt = parts(t)
                before = armed
                hit, armed = _piece(parts, gd, monotone, prev, nxt, armed)
                if hit is None:
                    prev = nxt
                    continue
                if ((nxt[1] - prev[1]) * (nxt[2] - prev[2]) >= 0.0     # g monotone on it,
                        and nxt[1] + nxt[2] > _band_at(G, c, gf, 0.0, t, None)):   # past the band
                    return hit
                t_out = _risen(g, gd, hit, T, _band_at(G, c, gf, decay, hit, None), cap, None)
                if t_out <= prev[0]:             # a crossing, or no way on from it
                    return hit
                prev, armed = parts(t_out), True
            at[:] = prev, armed, k, before
            return None

        hit = scan(min(t_h, lim))
        far = False
        while hit is None and t_h < lim:
            g_h = g(t_h)
            if at[1] and g_h >= 0.0:              # crossed exactly at the horizon
                return t_h
            at[1] = at[3] = at[1] or g_h < 0.0
            # past the horizon the polynomial decides, unless the transient's tail still
            # holds g below zero against it (review: a near-critical flank's tail of 1e-13 m
            # against 6e-15 m), shifts its root past the root's bracket or past its vertex:
            # then the pieces go on to the horizon without its cap
            if far or not g_h < 0.0 <= G0 + t_h * (G1 + t_h * G2):
                tr = _upcross(G, t_h, lim, at[1], None)
                if tr == math.inf:
                    break
                tr = _reached(g, tr, G, lim, None)    # inf: g not above zero by its vertex
                if tr < math.inf:
                    lo, hi = _root_bracket(tr, t_h, T, None)
                    glo, ghi = g(lo), g(hi)
                    if glo < 0.0 <= ghi:
                        return _refine(gd, lo, glo, hi, ghi)
                if far:
                    if tr == math.inf:
                        break
                    return tr
            far = True
            t_h = _far_horizon(fast, G, gf, lim, None)
            hit = scan(t_h)
        end = at[0]                              # the last sample's parts, unless past t_h
        if end[0] < lim:                         # the polynomial's and the tail's bound
            P, H = G0 + lim * (G1 + lim * G2), gf * math.exp(-decay * lim)
        else:
            P, H = end[1], end[2]
        if (hit is None and at[3] and P + H >= -_band_at(G, c, abs(H), 0.0, lim, None)
                and g(lim) >= 0.0):
            # below zero before the last piece, its parts (or its polynomial's root) round
            # below zero at the end, g as the state computes it does not: it crossed there
            # (the batch took it; review).  Armed by its last piece alone, it came down to
            # zero at the end: its parts rounded below, it did not cross
            return lim
        return hit

    def _g(self, a, b, c):
        def g(t):
            q, qd = self.at(t)
            return a * q + b * qd - c
        return g

    def _gd(self, a, b, c):
        """Return the witness's ``t -> (g(t), g'(t))`` (the refinement's, :func:`refine`)."""
        def gd(t):
            q, qd, qdd = self.at2(t)
            return a * q + b * qd - c, a * qd + b * qdd
        return gd

    def max_of(self, a, b, c, T):
        """Largest value of ``a q + b q' - c`` on [0, T] (peak contact force or torque)."""
        ts = [0.0, T]
        if self.p2 != 0.0 and a != 0.0:
            tv = -(a * self.p1 + 2.0 * b * self.p2) / (2.0 * a * self.p2)
            if 0.0 < tv < T:
                ts.append(tv)
        if self.fast is not None and self.kappa != 0.0:
            ts.extend(self.fast.extrema(a, b, T))
        best = -math.inf
        for t in ts:
            q, qd = self.at(t)
            best = max(best, a * q + b * qd - c)
        return best


def combine(ca, A, cb, B):
    """
    Return the Channel ``ca A + cb B`` of two channels sharing one transient (or none).

    A witness on a line of the plane (x_s, xi) (chamfered tips, core/bevel.py) is then a
    witness of one Channel, found by the one event finder with all its guarantees.
    """
    fa, fb = (A.fast if A.kappa else None), (B.fast if B.kappa else None)
    if fa is not None and fb is not None and fa is not fb:
        raise ValueError('channels with two different transients do not combine')
    return Channel(ca * A.p0 + cb * B.p0, ca * A.p1 + cb * B.p1, ca * A.p2 + cb * B.p2,
                   ca * A.kappa + cb * B.kappa, fa if fa is not None else fb, A.budget)


def witness_parts(a, b, c, ch):
    """
    Split ``g = a q + b q' - c`` on channel ``ch``: ``((G0, G1, G2), gf, matters)``.

    ``G0 + G1 t + G2 t^2`` is its polynomial part, ``gf`` a bound on its transient part
    ``|kappa (a e + b e')|`` over t >= 0 (0: none), and ``matters`` whether that can move g
    next to the polynomial part (else only the polynomial's roots count).
    """
    G = (a * ch.p0 + b * ch.p1 - c, a * ch.p1 + 2.0 * b * ch.p2, a * ch.p2)
    f = ch.fast
    gf = 0.0 * a if f is None else abs(ch.kappa) * (abs(a) * f.amp + abs(b) * f.ampd)
    return G, gf, gf > _TINY * (abs(c) + abs(G[0]) + abs(G[1]) + abs(G[2]))


def on_boundary(g0, a, b, c, q0, qd0, up):
    """
    Tell whether g is at zero at t = 0, on its boundary (the start rule's first half).

    ``|g(0)|`` is within the rounding of its terms or within what its rate ``up = g'(0)``
    covers in ``_T_ZERO`` s, so an event exactly on a step boundary is seen.
    """
    return abs(g0) <= zero_band(a, b, c, q0, qd0) + abs(up) * _T_ZERO


def start_band(a, b, c, q, qd, gf):
    """
    Return the band [witness units] within which g's crossings may be its rounding.

    :func:`zero_band` at the start and as much of its transient's bound ``gf``
    (:func:`witness_parts`): a start on the boundary that g, probed, leaves below
    ``-start_band`` before above it was the rounding's (:func:`now_at`; a crossing of the
    scan has the band of its own time, :func:`band_at`).
    """
    return zero_band(a, b, c, q, qd) + _REL_ZERO * gf


@rule
def band_at(G, c, gf, decay, t, xp):
    """
    Return the rounding's band [witness units] of g at t [s] in the scan (:func:`risen`).

    ``_REL_ZERO`` of the sizes of its parts there: the polynomial's terms (``G`` and ``c``,
    which G0 has taken off) and the transient's bound decayed to t.  Local: at the end of a
    long decay g's parts are small, and a band from the start would take a crossing 1e13
    times its rounding for the rounding (review: 4.4e-16 m above zero for 4 ms, past a
    near-critical tail).
    """
    G0, G1, G2 = G
    return _REL_ZERO * (abs(G0) + abs(G1 * t) + abs(G2 * t * t) + abs(c)
                        + gf * xp.exp(-decay * t))


def zero_band(a, b, c, q, qd):
    """
    Return how far from zero ``g = a q + b q' - c`` at ``(q, q')`` is within its rounding.

    ``_REL_ZERO`` of the sizes of its terms: the start rule (:func:`on_boundary`) takes such a
    g as 0.  A margin a witness keeps from its boundary must be wider (taper's hold).
    """
    return _REL_ZERO * (abs(a * q) + abs(b * qd) + abs(c))


def unrisen(t, T, g):
    """
    Tell whether an event at ``t`` [s] is left to the next step: at its end ``T``, ``g < 0``.

    The start rule takes a witness on its boundary now and the nudge moves it past its root;
    at the step's end it cannot, and a witness still below zero there, as the state is
    computed (``g``), has not crossed: the next step takes it at its start, with room to
    nudge it.  Jumped at the end, its undoing could be on its boundary and fire at once too,
    without end (an end stop pressed and let go under a push within the rounding of its
    witnesses' ``k x_s``, docs/model.md, event rules).
    """
    return (t == T) & (g < 0.0)


def moving_in(up, curv):
    """Tell whether g's first non-zero derivative at 0 (g', then g'') points up (second half)."""
    return (up > 0.0) | ((up == 0.0) & (curv > 0.0))


def dipping(up, curv):
    """Tell whether g at 0 moves out (``up = g'(0) < 0``) and curves back in (``g''(0) > 0``)."""
    return (up < 0.0) & (curv > 0.0)


@rule
def returns_at(g, up, curv, G, gf, fast, xp):
    """
    Time [s] a witness on its boundary comes back to zero, where its dip is in the rounding.

    It moves out (``up = g'(0) < 0``) and curves back in (``curv = g''(0) > 0``), and at the
    dip's bottom ``-up / curv`` g, as the state will be computed, is within the start rule's
    ``_REL_ZERO`` of the size of the two parts the search bounds (``G``, ``gf`` of
    :func:`witness_parts`; a spring's static deflection against its transient), and not
    below that at twice the time: the dip is lost in the parts' rounding, so the pieces
    cannot show it, even where g computed whole does (a contact entered 1e-23 m deep).  It
    touched from below, and crosses at ``-2 up / curv`` (an end stop grazed under a push
    away from it is left at once).  Only a dip within the transient's grid step ``fast.h``
    (1/12 of a period or less) is one: over it the transient is its parabola.  inf where it
    does not dip, or its dip is deeper, longer or no dip at that scale: the search brackets
    those (a contact far too stiff for its mass, 1e-32 s against the rounding of ``c = k
    x0``, spends the step's work budget there).
    """
    dips = dipping(up, curv)
    t_b = xp.where(dips, -up / xp.where(dips, curv, 1.0), 0.0)
    band = _REL_ZERO * (abs(G[0]) + gf)
    t_r = 2.0 * t_b
    # a dip, not a witness that only starts like one (its transient turning it over)
    shallow = (t_r <= fast.h) & (abs(g(t_b)) <= band) & (g(t_r) >= -band)
    return xp.where(dips, xp.where(shallow, t_r, math.inf), math.inf)


@rule
def monotone_event(g, refined, g0, back, lim, xp):
    """
    Time [s] a witness monotone over [0, lim] crosses zero upward: inf where it does not.

    The monotone path of the search (the sleeve sliding under flank friction): its end
    values decide, the start's as computed, ``g0 = g(0)``, also on its boundary (a start a
    rounding below zero not taken now by the start rule still rises through it).  A crossing
    is the bracket [0, lim] refined: ``refined(lo, glo, hi, ghi)`` returns its hi side, by
    :func:`refine` (lo = hi where there is none: nothing to refine).  One not below zero at
    the start crosses only where it is on its boundary and dips in the rounding of its rate
    (a sleeve set at rest on a stop's surface, its velocity a rounding below 0): at ``back``
    [s], :func:`returns_at` (inf where it is not on its boundary), if that is within lim.
    """
    rises = g0 < 0.0
    g1 = xp.where(rises, g(lim), g0)
    crossed = rises & (g1 >= 0.0)
    lo = 0.0 * lim
    return xp.where(crossed, refined(lo, g0, xp.where(crossed, lim, lo), g1),
                    xp.where(xp.not_(rises) & (back <= lim), back, math.inf))


@rule
def quad_min_abs(G, T, xp):
    """Return the minimum over [0, T] of ``|G0 + G1 t + G2 t^2|``."""
    G0, G1, G2 = G
    bent = G2 != 0.0
    tv = xp.where(bent, -G1 / (2.0 * xp.where(bent, G2, 1.0)), 0.0)    # the vertex
    gT = G0 + T * (G1 + T * G2)
    gv = xp.where((tv > 0.0) & (tv < T), G0 + tv * (G1 + tv * G2), G0)
    lo = xp.minimum(xp.minimum(G0, gT), gv)
    hi = xp.maximum(xp.maximum(G0, gT), gv)
    return xp.where((lo <= 0.0) & (hi >= 0.0), 0.0,
                    xp.minimum(xp.minimum(abs(G0), abs(gT)), abs(gv)))


@rule
def decayed_below(fast, gf, floor, T, xp):
    """Time [s] the transient's bound ``gf e^{-decay t}`` is down to floor (T at most, 0: is)."""
    above = gf > floor
    decades = xp.log(xp.where(above, gf / floor, 1.0))
    return xp.where(above, xp.minimum(T, xp.maximum(0.0, decades / fast.decay)), 0.0)


@rule
def horizon(fast, G, gf, T, xp):
    """
    Time [s] past which the transient (bound ``gf``) cannot bring g to zero against G.

    Judged only where the transient is above 1e-12 of itself, so a far root of the
    polynomial does not stretch the search.  T where the transient does not decay.
    """
    if not fast.decay > 0.0:
        return T
    t_max = xp.minimum(T, _DECADES_12 / fast.decay)
    floor = xp.maximum(xp.maximum(quad_min_abs(G, t_max, xp), gf * 1e-12), _SMALLEST)
    return decayed_below(fast, gf, floor, T, xp)


@rule
def far_horizon(fast, G, gf, lim, xp):
    """
    Return the :func:`horizon` without its cap [s], lim at most.

    Past it the transient's bound is below G's least ``|value|`` on [0, lim], or where G
    has a root there, below the smallest float.  The search goes on
    to it where the transient's tail still decides g past the horizon
    (:meth:`Channel._transient_event`).
    """
    floor = xp.maximum(quad_min_abs(G, lim, xp), _SMALLEST)
    return decayed_below(fast, gf, floor, lim, xp)


@rule
def _far_quotient(a, b, xp):
    """
    Divide a root's time [s] out as ``a / b``: inf where it is beyond _FAR (or b = 0).

    Such a root is past any step, and the quotient of a coefficient that has decayed to
    almost nothing would overflow.
    """
    near = abs(a) / _FAR < abs(b)
    return xp.where(near, a / xp.where(near, b, 1.0), math.inf)


@rule
def _roots_up(G, disc, t0, T, armed, xp):
    """:func:`upcross` of a parabola (G2 != 0) with real roots: the pair qq / G2, G0 / qq."""
    G0, G1, G2 = G
    G2 = xp.where(G2 != 0.0, G2, 1.0)            # rows of lines, where this is not used
    qq = -0.5 * (G1 + xp.copysign(xp.sqrt(xp.maximum(disc, 0.0)), G1))
    r1 = _far_quotient(qq, G2, xp)
    r2 = _far_quotient(G0, qq, xp)
    r1, r2 = xp.minimum(r1, r2), xp.maximum(r1, r2)
    touch = (disc == 0.0) & (G2 < 0.0) & armed
    # the first root in (t0, T] that rises (min: no inf * 0 where there is none)
    return xp.where((r1 > t0) & (r1 <= T) & ((G1 + 2.0 * G2 * xp.minimum(r1, T) > 0.0) | touch),
                    r1, xp.where((r2 > t0) & (r2 <= T)
                                 & ((G1 + 2.0 * G2 * xp.minimum(r2, T) > 0.0) | touch),
                                 r2, math.inf))


@rule
def upcross(G, t0, T, armed, xp):
    """
    First up-crossing in (t0, T] of ``G0 + G1 t + G2 t^2`` [s], inf where there is none.

    A root with positive slope is one; so is a double root where the parabola only touches
    zero from below.  Where ``armed`` is False the parabola is at or above zero at t0, so a
    root there that it only touches is not an event.
    """
    G0, G1, G2 = G
    rising = G1 > 0.0
    r = _far_quotient(-G0, xp.where(rising, G1, 1.0), xp)    # a line's root, where it rises
    disc = G1 * G1 - 4.0 * G2 * G0
    return xp.where(G2 == 0.0, xp.where(rising & (r > t0) & (r <= T), r, math.inf),
                    xp.where(disc >= 0.0, _roots_up(G, disc, t0, T, armed, xp), math.inf))


@rule
def root_bracket(tr, t_lo, T, xp):
    """``(lo, hi)`` [s]: a polynomial root tr re-bracketed on g, within [t_lo, T]."""
    return xp.maximum(t_lo, tr - _ROOT_BRACKET), xp.minimum(T, tr + _ROOT_BRACKET)


class Bracket(NamedTuple):
    """
    A crossing being refined: ``g(lo) = glo < 0 <= ghi = g(hi)`` (times [s]).

    ``t`` is the next sample Newton's step chose (nan: none), ``dx`` [s] that step's length
    (inf: no sample taken yet), ``z`` [s] its push where it was chosen from a sample exactly
    0 (else 0).  ``start`` makes one from a bracket.
    """

    lo: object
    glo: object
    hi: object
    ghi: object
    t: object
    dx: object
    z: object

    @classmethod
    def start(cls, lo, glo, hi, ghi):
        """Return the Bracket of ``g(lo) = glo < 0 <= ghi = g(hi)``, before any sample."""
        return cls(lo, glo, hi, ghi, lo * math.nan, lo * 0.0 + math.inf, lo * 0.0)


@rule
def refine(gd, br, most, xp):
    """
    Refine Brackets ``br`` (:class:`Bracket`) to T_TOL by safeguarded Newton, ``most`` steps.

    ``gd(t)`` returns ``(g(t), g'(t))`` from one evaluation of the channel (its closed form's
    exact derivative, :meth:`Channel.at2`).  Each step samples g at the point Newton's step
    from the last sample chose, pushed past its root estimate by T_TOL/64 so that the sample
    lands on the far side of the crossing and the bracket closes from both ends once the
    estimate is that good.  Where that point is not inside the bracket, or its step is more
    than half the one before (Newton not converging: a slope of the wrong sign, a graze),
    the step bisects instead (the first step takes the regula falsi point).  From a sample
    exactly 0 Newton's step is 0 and only the push moves; where the pushed sample is exactly
    0 again (g rounds to 0 along a slow crossing) the next push is twice as long, so the
    samples leave that stretch in a few steps instead of creeping along it, and bisection
    finds where it begins.  The sample
    replaces the end of its sign, so the bracket is kept.  A bracket narrower than T_TOL
    keeps its hi.  Returns the Bracket.
    """
    lo, glo, hi, ghi, t, dx, z = br
    for _ in range(most):
        wide = hi - lo > T_TOL
        if not xp.any(wide):
            break
        newton = (lo < t) & (t < hi)             # False on nan
        aimed = newton                           # a sample at a root estimate, not halving
        step = xp.where(newton, dx, 0.5 * (hi - lo))
        z = xp.where(newton, z, 0.0)
        t = xp.where(newton, t, 0.5 * (lo + hi))
        first = dx == math.inf
        if xp.any(first):                        # the first sample: the regula falsi point
            den = ghi - glo                      # > 0 on a bracket
            rf = xp.where(den > 0.0, (lo * ghi - hi * glo) / xp.where(den > 0.0, den, 1.0), lo)
            rf_in = first & (lo < rf) & (rf < hi)
            step = xp.where(rf_in, hi - lo, step)
            t = xp.where(rf_in, rf, t)
            aimed = aimed | rf_in
        t = xp.where(wide, t, hi)                # a closed bracket samples its hi: it stays
        gt, dgt = gd(t)
        up = gt >= 0.0                           # t becomes hi, else lo
        glo = xp.where(up, glo, gt)
        ghi = xp.where(up, gt, ghi)
        lo = xp.where(up, lo, t)
        hi = xp.where(up, t, hi)
        s = xp.where(up, -1.0, 1.0)              # toward the other end
        # Newton's step dn = -gt / dgt where it is short enough (one the wrong way, from an
        # end of the bracket, leaves it: the next step bisects); a sample exactly 0 reached
        # by a push from one doubles the push (review: pushes of T_TOL/64 crept along such a
        # stretch, 200 samples, and left the bracket open); once such a push has left the
        # stretch, bisection finds where it begins (Newton from there aims back into it, and
        # a push from a bisection's sample exactly 0 would start the doubling over)
        fast = ((dgt != 0.0) & (abs(gt) <= 0.5 * step * abs(dgt))
                & ((z == 0.0) | (gt >= 0.0)) & (aimed | (gt != 0.0)))
        zero = gt == 0.0
        push = xp.where(zero & (z > 0.0), 2.0 * z, _T_PAST)
        dn = xp.where(fast, -gt / xp.where(fast, dgt, 1.0), 0.0)
        dx = xp.where(fast, abs(dn) + push, 0.0)
        t = xp.where(fast, t + dn + s * push, math.nan)
        z = xp.where(fast & zero, push, 0.0)
    return Bracket(lo, glo, hi, ghi, t, dx, z)


@rule
def nudge(g, t, T, xp, floor=-math.inf, ceil=0.0, step0=0.0, longest=math.inf):
    """
    Move roots t [s] up until their witness g is > 0 there (or T), so the jump sees it crossed.

    The first step is far below T_TOL (or ``step0`` [s]); it doubles until past (to
    ``longest`` [s] at most).  A probe (:func:`probe`) stops where g is above ``ceil`` or
    below ``floor`` instead.
    """
    step = xp.maximum(xp.maximum(abs(t) * _NUDGE_REL, _NUDGE_ABS), step0)
    for _ in range(_NUDGE_MOST):
        gt = g(t)
        need = xp.not_((gt > ceil) | (t >= T) | (gt < floor))
        if not xp.any(need):
            break
        t = xp.where(need, xp.minimum(T, t + step), t)
        step = xp.minimum(2.0 * step, longest)
    return t


def probe_cap(fast):
    """Return the longest first step [s] of a :func:`probe`: _PROBE of the grid's (0: none)."""
    return 0.0 if fast is None else _PROBE * fast.h


@rule
def probe(g, t, rate, T, band, cap, xp):
    """
    Time [s] from t where g has left its rounding's band: above ``band`` or below ``-band``.

    The nudge's doubling steps, the first one long enough to take g past the band at its
    ``rate`` [units/s] at t (twice ``band / rate``), at most ``cap`` [s]
    (:func:`probe_cap`: 1/12000 of a period, over which no transient turns), so a rate in
    that is a rounding does not step over the transient taking g out; they double to the
    grid's step at most, so a swing out of the band is not stepped over either (a review's
    crawl onto an undamped stop).  T where it stays within the band.
    """
    r = xp.where(rate > 0.0, rate, 1.0)
    step0 = xp.where(rate > 0.0, xp.minimum(2.0 * band / r, cap), 0.0)
    return nudge(g, xp.minimum(t + step0, T), T, xp, -band, band, step0, cap / _PROBE)


@rule
def risen(g, gd, t, T, band, cap, xp):
    """
    Time [s] past which a crossing at t [s] of the transient scan was the rounding's; -1: none.

    From the crossing g is probed (:func:`probe`) until it is out of its rounding's band
    (:func:`band_at`): above it (or at T) the crossing is one (-1); below it g hovered
    within its rounding and fell away, and the scan goes on from that time.  The case
    (review): a witness on its boundary moving in at a rounding (1e-15 m/s) was taken out
    at once by its transient; the scan found a crossing of the rounding at 1.3e-12 s, and
    its nudge ran to 5.6e-4 s, past another witness's crossing, which was lost.  Above
    zero alone is not enough: an overdamped transient rounds a few ulps above its start
    (review: +4e-19 at 1e-12 s, with g 1.7e-4 below zero a millisecond on).
    """
    g_t, rate = gd(t)
    t_out = probe(g, t, rate, T, band, cap, xp)
    return xp.where(g_t > band, -1.0, xp.where(g(t_out) < -band, t_out, -1.0))


@rule
def turn_after(t, G, lim, xp):
    """``(tv, inside)``: the vertex tv [s] of parabola G, and whether it turns down in [t, lim]."""
    G0, G1, G2 = G
    turns = (G2 < 0.0) & (t < math.inf)
    tv = xp.where(turns, -G1 / xp.where(turns, 2.0 * G2, 1.0), t)
    return tv, turns & (t <= tv) & (tv <= lim)


@rule
def reached(g, t, G, lim, xp):
    """
    Up-crossings t [s] of the parabola G that g, evaluated as the state will be, reaches.

    Where the parabola turns down inside (t, lim] (at its vertex tv), g as computed from the
    channel's coordinates may not rise above zero on the way (a grazing contact whose peak
    is within the rounding of the coordinate: an end stop only just reached, say): the
    crossing is then in G's coefficients only.  A nudge past such a root would run to the
    step's end and jump there with the surfaces apart.  So such a root is nudged here,
    no further than tv: where g > 0 there it is the event, else there is none (inf).
    """
    tv, inside = turn_after(t, G, lim, xp)
    tn = xp.where(inside, nudge(g, t, tv, xp), t)          # at tv if not before
    return xp.where(inside, xp.where(g(tn) > 0.0, tn, math.inf), t)


@rule
def now_at(g, G, matters, band, up, cap, T, xp):
    """
    Time [s] of the event of a witness at zero at t = 0 and moving in: 0, or inf for none.

    Where it is its parabola G alone (its transient does not ``matter``) and that turns down
    within the step [0, T], g computed as the state will be may not rise above zero before
    the vertex (a contact's surface met again within the rounding of x as the sleeve turns
    away from it): the event is where :func:`reached` nudges it from 0, and none where g is
    not above zero by the vertex (it only touches).  The nudge past 0 to the step's end
    would jump there with the surfaces apart.  Where the transient matters, the event is
    none where the nudge finds g above zero nowhere in [0, T]: a sleeve sliding onto a stop
    at 5e-11 m/s, turned back by flank friction within 3e-9 s, a rounding of x short of the
    stop (its press, nudged to the flank's release, pressed the stop 0.14 mm clear of it).
    Nor is it one where g, probed from 0 at its rate ``up`` (:func:`probe`), leaves its
    rounding's ``band`` (:func:`start_band`) downward: its rate at the start was a
    rounding, and the transient takes it out (review: a press at ``q' = 1e-15`` m/s against
    a spring's ``1e-3 cos(1e4 t)`` was nudged to 5.6e-4 s, past its own crossing at 5.5e-4 s
    and past another witness's at 2.1e-4 s, which was lost; an overdamped one rounds a few
    ulps above zero first).  The search takes it from zero then, as it takes a dip.
    Where g stays within the band to T the probe cannot tell, and the nudge decides: an
    event where g is above zero before it is below ``-band``.
    """
    g_p = g(probe(g, 0.0 * T, up, T, band, cap, xp))
    # within the band to T (a contact force of 1e-6 N against k x_f's band of 9e-5 N) the
    # band cannot tell: the event is where g is above zero before it is below -band
    return xp.where(matters,
                    xp.where(g_p < -band, math.inf,
                             xp.where((g_p > band) | (g(nudge(g, 0.0 * T, T, xp, -band)) > 0.0),
                                      0.0, math.inf)),
                    reached(g, 0.0, G, T, xp))


def _piece(parts, gd, monotone, lo, hi, armed, depth=0):
    """
    Crossing of g on one piece [lo, hi] whose two parts are each monotone: ``(t, armed)``.

    ``lo``, ``hi`` are ``(t, polynomial part, transient part, e, e')``, as ``parts(t)``
    returns them.  Where both parts move the same way g is monotone and its end values
    decide; where they move apart the bounds of their sum decide, or ``monotone(lo, hi)``:
    the bounds of the two parts' slopes, where the transient's slope is monotone on the
    piece too (:meth:`Fast.bends`), have a sum of one sign, or those of their second
    derivatives do (g' monotone) and g' has one sign at the ends; else the piece is
    halved.  The slopes decide where the parts nearly cancel: g at a tangency of higher
    order, which the parts' bounds resolve only on pieces shrinking as fast as g (a sleeve
    riding a flank's undamped transient at a stop, 10^7 pieces); the second derivatives
    where the slopes cancel too (a third-order tangency inside a slow transient's piece).
    ``armed``: g was < 0 before ``lo``; ``gd`` gives g and its slope (:func:`refine`).
    """
    t0, P0, H0 = lo[:3]
    t1, P1, H1 = hi[:3]
    g0, g1 = P0 + H0, P1 + H1
    if max(P0, P1) + max(H0, H1) < 0.0:
        return None, True
    if min(P0, P1) + min(H0, H1) >= 0.0:
        # armed, g was below zero before lo (as the state computes it) though its parts
        # round to >= 0 here: it crossed at lo (the nudge finds where g, computed, is past)
        return (t0 if armed else None), armed
    if ((P1 - P0) * (H1 - H0) >= 0.0 or depth > 60 or t1 - t0 <= T_TOL
            or monotone(lo, hi)):
        if g1 >= 0.0 and (g0 < 0.0 or armed):
            if g0 >= 0.0:
                return t0, armed
            return _refine(gd, t0, g0, t1, g1), armed
        return None, armed or g1 < 0.0 or g0 < 0.0
    tm = 0.5 * (t0 + t1)
    mid = parts(tm)
    hit, armed = _piece(parts, gd, monotone, lo, mid, armed, depth + 1)
    if hit is not None:
        return hit, armed
    return _piece(parts, gd, monotone, mid, hi, armed, depth + 1)


# the rules on floats, for Channel
_horizon, _upcross, _root_bracket = horizon.scalar, upcross.scalar, root_bracket.scalar
_refine_floats, _nudge, _reached = refine.scalar, nudge.scalar, reached.scalar
_returns_at, _now_at, _risen = returns_at.scalar, now_at.scalar, risen.scalar
_far_horizon, _band_at = far_horizon.scalar, band_at.scalar
_monotone_event = monotone_event.scalar


def _refine(gd, lo, glo, hi, ghi):
    """Refine a bracket g(lo) < 0 <= g(hi) to T_TOL by :func:`refine`; return its hi side."""
    return _refine_floats(gd, Bracket.start(lo, glo, hi, ghi), _REFINE_MOST, None).hi
