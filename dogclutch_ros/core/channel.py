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
``g`` crosses from negative to non-negative.  On the polynomial part roots are exact; while
the stiff transient matters it is scanned at a fraction of its natural period and the
crossing is bracketed and refined to :data:`T_TOL`.
"""
import math

from .xp import SCALAR

T_TOL = 1e-12      # s, width of the bracket an event time is refined to (needed: 1e-9)
_REL_ZERO = 1e-12  # a witness this close to zero at t=0 is the event just taken
_DECADES_12 = math.log(1e12)   # time constants until a transient is 1e-12 of itself


class Fast:
    """
    Homogeneous response ``e'' + 2 zeta w e' + w^2 e = 0`` from ``e(0), e'(0)``.

    ``w`` [rad/s] and ``zeta`` are numbers; ``e0``, ``ed0`` and the times may be arrays of a
    batch (``xp`` ARRAY), except for :meth:`extrema`.
    """

    __slots__ = ('kind', 'A', 'B', 's1', 's2', 'sig', 'wd', 'w', 'decay', 'amp', 'ampd', 'h',
                 'C1', 'C2', 'xp')

    def __init__(self, e0, ed0, w, zeta, xp=SCALAR):
        self.xp = xp
        self.w = w
        self.h = 0.5 / w                         # scan step: ~12 samples per period
        if zeta < 1.0 - 1e-7:                    # underdamped
            self.kind = 0
            self.sig = zeta * w
            self.wd = w * math.sqrt(1.0 - zeta * zeta)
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

    def extrema(self, a, b, T, most=4):
        """Return the times in (0, T) where ``a e + b e'`` is stationary (``most`` at most)."""
        k = self.kind
        if k == 0:
            A, B, s, wd = self.A, self.B, self.sig, self.wd
            Ca = a * A + b * (B * wd - s * A)     # f = e^{-st}(Ca cos + Cb sin)
            Cb = a * B - b * (A * wd + s * B)
            P = Cb * wd - s * Ca                  # f' = e^{-st}(P cos + Q sin)
            Q = -Ca * wd - s * Cb
            if P == 0.0 and Q == 0.0:
                return []
            t0 = math.atan2(P, -Q) / wd           # P cos + Q sin = 0
            while t0 <= 0.0:
                t0 += math.pi / wd
            out = []
            while t0 < T and len(out) < most:
                out.append(t0)
                t0 += math.pi / wd
            return out
        if k == 1:
            c1 = self.A * (a + b * self.s1) * self.s1
            c2 = self.B * (a + b * self.s2) * self.s2
            if c1 == 0.0 or c2 == 0.0 or (c1 > 0) == (c2 > 0):
                return []
            t0 = math.log(-c2 / c1) / (self.s1 - self.s2)
            return [t0] if 0.0 < t0 < T else []
        w = self.w
        C = a * self.A + b * (self.B - w * self.A)
        D = a * self.B - b * w * self.B
        if D == 0.0:
            return []
        t0 = (D - w * C) / (w * D)
        return [t0] if 0.0 < t0 < T else []


class Channel:
    """``q(t) = p0 + p1 t + p2 t^2 + kappa e(t)`` for one coordinate (SI units)."""

    __slots__ = ('p0', 'p1', 'p2', 'kappa', 'fast')

    def __init__(self, p0, p1, p2, kappa=0.0, fast=None):
        self.p0, self.p1, self.p2, self.kappa, self.fast = p0, p1, p2, kappa, fast

    def at(self, t):
        """Return ``(q(t), q'(t))``."""
        q = self.p0 + t * (self.p1 + t * self.p2)
        qd = self.p1 + 2.0 * self.p2 * t
        if self.fast is None:
            return q, qd
        e, ed = self.fast.at(t)
        return q + self.kappa * e, qd + self.kappa * ed

    def first_event(self, ws, T):
        """
        Earliest event among witnesses ``ws`` of this channel within (0, T].

        ``ws`` holds tuples whose items 1-3 are ``a, b, c`` of ``g = a q + b q' - c``; an event
        is ``g`` crossing from < 0 to >= 0.  Returns ``(t, w)`` or ``(None, None)``.  The
        transient is sampled once for all witnesses.
        """
        q0, qd0 = self.at(0.0)
        fast = self.fast
        best_t, best_w = None, None
        scan = []                                  # [w, a, b, c, t_h, armed, g_prev, G]
        for w in ws:
            a, b, c = w[1], w[2], w[3]
            G = (a * self.p0 + b * self.p1 - c, a * self.p1 + 2.0 * b * self.p2, a * self.p2)
            g0 = a * q0 + b * qd0 - c
            zero = _REL_ZERO * (abs(a * q0) + abs(b * qd0) + abs(c))
            gf = 0.0 if fast is None else \
                abs(self.kappa) * (abs(a) * fast.amp + abs(b) * fast.ampd)
            if gf == 0.0:
                t = _quad_upcross(*G, 0.0, T, zero)
                if t is not None and (best_t is None or t < best_t):
                    best_t, best_w = t, w
                continue
            # Past t_h the transient is smaller than the polynomial part can come to zero
            # (judged only where the transient is above 1e-12 of itself, so a far root of
            # the polynomial does not stretch the scan): only the polynomial can then cross.
            t_h = T
            if fast.decay > 0.0:
                t_max = min(T, _DECADES_12 / fast.decay)
                floor = max(_quad_min_abs(*G, t_max), gf * 1e-12)
                t_h = min(T, max(0.0, math.log(gf / floor) / fast.decay)) if gf > floor else 0.0
            scan.append([w, a, b, c, t_h, g0 < -zero, g0, G])
        if scan:
            best_t, best_w = self._scan(scan, T if best_t is None else best_t, best_t, best_w)
        if best_t is not None:                   # only the winner needs to be past its root
            best_t = self._hi_side(best_t, best_w[1], best_w[2], best_w[3], T)
        return best_t, best_w

    def _scan(self, scan, T, best_t, best_w):
        """Sample the transient up to each witness' horizon, then solve the polynomial."""
        h = self.fast.h
        t_stop = min(T, max(e[4] for e in scan))
        t_prev, i = 0.0, 0
        while t_prev < t_stop and (best_t is None or t_prev < best_t):
            i += 1
            t = min(i * h, t_stop)
            q, qd = self.at(t)
            for e in scan:
                if t_prev >= e[4]:
                    continue
                a, b, c = e[1], e[2], e[3]
                gt = a * q + b * qd - c
                if gt >= 0.0:
                    if e[5]:
                        tr = _refine(self._g(a, b, c), t_prev, e[6], t, gt)
                        if best_t is None or tr < best_t:
                            best_t, best_w = tr, e[0]
                else:
                    e[5] = True
                e[6] = gt
            t_prev = t
        for e in scan:
            w, a, b, c, t_h, armed, _, G = e
            lim = T if best_t is None else best_t
            if t_h >= lim:
                continue
            g = self._g(a, b, c)
            if armed and g(t_h) >= 0.0:           # crossed exactly at the horizon
                tr = t_h
            else:
                tr = _quad_upcross(*G, t_h, lim, 0.0)
                if tr is None:
                    continue
                lo, hi = max(t_h, tr - 1e-9), min(T, tr + 1e-9)
                glo, ghi = g(lo), g(hi)
                if glo < 0.0 <= ghi:
                    tr = _refine(g, lo, glo, hi, ghi)
            if best_t is None or tr < best_t:
                best_t, best_w = tr, w
        return best_t, best_w

    def _g(self, a, b, c):
        def g(t):
            q, qd = self.at(t)
            return a * q + b * qd - c
        return g

    def _hi_side(self, t, a, b, c, T):
        """Nudge a root up until the witness is > 0 there, so the jump sees it crossed."""
        if t is None:
            return None
        step = max(abs(t) * 1e-15, 1e-18)        # far below T_TOL; doubles until past
        for _ in range(1100):
            q, qd = self.at(t)
            if a * q + b * qd - c > 0.0 or t >= T:
                return t
            t = min(T, t + step)
            step *= 2.0
        return t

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


def _quad_min_abs(G0, G1, G2, T):
    """Return the minimum over [0, T] of |G0 + G1 t + G2 t^2|."""
    vals = [G0, G0 + T * (G1 + T * G2)]
    if G2 != 0.0:
        tv = -G1 / (2.0 * G2)
        if 0.0 < tv < T:
            vals.append(G0 + tv * (G1 + tv * G2))
    if min(vals) <= 0.0 <= max(vals):
        return 0.0
    return min(abs(v) for v in vals)


def _quad_upcross(G0, G1, G2, t0, T, zero):
    """First root in (t0, T] of G0 + G1 t + G2 t^2 with positive slope, or None."""
    if G2 == 0.0:
        if G1 <= 0.0:
            return None
        roots = (-G0 / G1,)
    else:
        disc = G1 * G1 - 4.0 * G2 * G0
        if disc <= 0.0:
            return None
        qq = -0.5 * (G1 + math.copysign(math.sqrt(disc), G1))
        roots = sorted(r for r in (qq / G2, G0 / qq if qq != 0.0 else None) if r is not None)
    for r in roots:
        if t0 < r <= T and G1 + 2.0 * G2 * r > 0.0:
            if t0 == 0.0 and abs(G0) <= zero and r < 1e-9:
                continue                       # the event this segment starts from
            return r
    return None


def _refine(g, lo, glo, hi, ghi):
    """Illinois regula falsi on a bracket with g(lo) < 0 <= g(hi); returns the hi side."""
    side = 0
    for _ in range(200):
        if hi - lo <= T_TOL:
            break
        t = (lo * ghi - hi * glo) / (ghi - glo)
        if not lo < t < hi:
            t = 0.5 * (lo + hi)
        gt = g(t)
        if gt >= 0.0:
            hi, ghi = t, gt
            if side == -1:
                glo *= 0.5
            side = -1
        else:
            lo, glo = t, gt
            if side == 1:
                ghi *= 0.5
            side = 1
    return hi
