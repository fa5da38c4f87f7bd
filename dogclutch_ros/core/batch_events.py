"""
Each member's next event: the witness search of a batch, vectorised over members.

This is :meth:`Channel.first_event` for many channels at once: exact roots of the
polynomial part, the transient sampled every ``0.5 / w`` up to its horizon, the crossing
refined to ``T_TOL`` by Illinois regula falsi, and the root nudged until its witness has
crossed.  The work is done on (member, armed witness) pairs, grouped by the transient their
channel carries (none, the axial spring's or the flank spring's), so each group has one
oscillator.
"""
from typing import NamedTuple

import numpy as np

from .automaton import Axial, Relative, SLOT_CHANNEL, Witness
from .channel import (_DECADES_12, _REL_ZERO, _SMALLEST, _T_ZERO, _TINY, Channel, Fast,
                      T_TOL)
from .xp import ARRAY

BLOCKS = (8, 16, 32, 64)         # transient samples per pass of the scan (most end in 8)
_SLOT_CH = np.array(SLOT_CHANNEL)


def next_events(ax, rel, ws, T, osc):
    """
    Each member's next event within [0, T]: time [s] (inf: none) and its Witness (tag 0: none).

    Pairs (member, armed slot) fall into three groups by the transient their channel carries:
    none, the axial spring's, or the flank spring's (each group one oscillator), and a
    fourth: the axial channel riding on the flank's (flank friction), whose witnesses are
    monotone up to the member's relative events and are bracketed by their end values.
    """
    n = T.size
    a, b, c, tag = (np.stack([np.broadcast_to(f, (n,)) for f in field], axis=1)
                    for field in zip(*ws))
    mi, si = np.nonzero(tag)
    on_ax = _SLOT_CH[si] == 0
    AX = Axial(*(np.broadcast_to(f, (n,))[mi] for f in ax))
    RL = Relative(*(np.broadcast_to(f, (n,))[mi] for f in rel))
    grp = np.where(on_ax, np.where(AX.kappa_fl != 0.0, 3, np.where(AX.kappa != 0.0, 1, 0)),
                   np.where(RL.kappa_fl != 0.0, 2, np.where(RL.kappa_ax != 0.0, 1, 0)))
    flank = grp >= 2
    coef = _Path(np.where(on_ax, AX.p0, RL.p0), np.where(on_ax, AX.p1, RL.p1),
                 np.where(on_ax, AX.p2, RL.p2),
                 np.where(grp == 3, AX.kappa_fl, np.where(
                     on_ax, AX.kappa, np.where(flank, RL.kappa_fl, RL.kappa_ax))),
                 np.where(flank, RL.f0, AX.e0), np.where(flank, RL.fd0, AX.ed0))
    pa, pb, pc = a[mi, si], b[mi, si], c[mi, si]
    Tp = T[mi]
    cand = np.full(mi.size, np.inf)
    bound = np.full(n, np.inf)                   # each member's earliest event so far
    rows_by = [np.nonzero(grp == g)[0] for g in (0, 1, 2, 3)]
    chans = [None] * 4
    for g in (0, 1, 2):                          # exact roots first: they bound the scans
        r = rows_by[g]
        if r.size:
            chans[g] = _Pairs(r, coef, None if g == 0 else osc[g - 1], pa, pb, pc, Tp)
            cand[r] = chans[g].poly_events()
    np.minimum.at(bound, mi, cand)
    for g in (1, 2):
        if chans[g] is not None:
            r = rows_by[g]
            cand[r] = chans[g].transient_events(cand[r], bound, mi[r])
            np.minimum.at(bound, mi, cand)
    r = rows_by[3]
    if r.size:                                   # after the relative events that bound them
        chans[3] = _Pairs(r, coef, osc[1], pa, pb, pc, Tp)
        first = si[r] == 0                       # sticking bounds the other axial witnesses
        for part in (first, ~first):
            if part.any():
                cand[r[part]] = chans[3].monotone_events(
                    part, np.minimum(bound[mi[r]], Tp[r]))
                np.minimum.at(bound, mi, cand)
    tm = np.full((n, len(SLOT_CHANNEL)), np.inf)
    tm[mi, si] = cand
    slot = np.argmin(tm, axis=1)
    t_ev = tm[np.arange(n), slot]
    hit = np.isfinite(t_ev)
    win = hit[mi] & (si == slot[mi])
    for g in (0, 1, 2, 3):
        if chans[g] is not None:
            w = win[rows_by[g]]
            if w.any():
                t_ev[mi[rows_by[g][w]]] = chans[g].past_root(w, t_ev[mi[rows_by[g][w]]])
    rows = np.arange(n)
    return t_ev, Witness(a[rows, slot], b[rows, slot], c[rows, slot],
                         np.where(hit, tag[rows, slot], 0))


class _Path(NamedTuple):
    """One channel of each pair with the one transient it carries (automaton.channels)."""

    p0: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    kappa: np.ndarray
    e0: np.ndarray
    ed0: np.ndarray


class _Pairs:
    """Witnesses ``a q + b q' - c`` on channels sharing one oscillator (or none)."""

    def __init__(self, rows, coef, osc, a, b, c, T):
        self.p0, self.p1, self.p2, self.kappa, self.e0, self.ed0 = (f[rows] for f in coef)
        self.osc = osc
        self.a, self.b, self.c, self.T = a[rows], b[rows], c[rows], T[rows]
        self.ch = self._channel(slice(None))
        q0, qd0 = self.ch.at(0.0)
        A, B = self.a, self.b
        self.G = (A * self.p0 + B * self.p1 - self.c, A * self.p1 + 2.0 * B * self.p2,
                  A * self.p2)
        g0 = A * q0 + B * qd0 - self.c
        f = self.ch.fast
        qdd, qddd = 2.0 * self.p2, 0.0 * A       # Channel.first_event, per pair
        if f is not None:
            edd, eddd = f.higher(*f.at(0.0))
            qdd, qddd = qdd + self.kappa * edd, self.kappa * eddd
        up = A * qd0 + B * qdd
        at_zero = abs(g0) <= (_REL_ZERO * (abs(A * q0) + abs(B * qd0) + abs(self.c))
                              + abs(up) * _T_ZERO)
        self.now = at_zero & ((up > 0.0) | ((up == 0.0) & (A * qdd + B * qddd > 0.0)))
        self.g0 = np.where(at_zero, 0.0, g0)
        self.gf = 0.0 * A if f is None else \
            abs(self.kappa) * (abs(A) * f.amp + abs(B) * f.ampd)
        scale = abs(self.c) + abs(self.G[0]) + abs(self.G[1]) + abs(self.G[2])
        self.has_tr = self.gf > _TINY * scale
        self.grid = None if f is None else \
            f.grid(A, B, (self.G[1] == 0.0) & (self.G[2] == 0.0))  # Channel._transient_event

    def _channel(self, k, shape=None):
        sh = (lambda v: v[k]) if shape is None else (lambda v: v[k].reshape(shape))
        fast = None if self.osc is None else \
            Fast(sh(self.e0), sh(self.ed0), *self.osc, ARRAY)
        return Channel(sh(self.p0), sh(self.p1), sh(self.p2), sh(self.kappa), fast)

    def _g(self, k):
        """Return the witnesses of pairs ``k`` as one function of their times."""
        ch, a, b, c = self._channel(k), self.a[k], self.b[k], self.c[k]

        def g(t):
            q, qd = ch.at(t)
            return a * q + b * qd - c
        return g

    def poly_events(self):
        """Exact first up-crossings where there is no transient (inf where none)."""
        out = np.full(self.a.size, np.inf)
        k = ~self.has_tr
        G0, G1, G2, T = (v[k] for v in (*self.G, self.T))
        t = _upcross(G0, G1, G2, 0.0, T, self.g0[k] < 0.0)
        end = np.isinf(t) & (self.g0[k] < 0.0)
        if end.any():                            # evaluated as the state will be
            end[end] = self._g(np.nonzero(k)[0][end])(T[end]) >= 0.0
        out[k] = np.where(end, T, t)             # the root rounded just past the end
        out[self.now] = 0.0
        return out

    def monotone_events(self, part, lim):
        """Crossings in [0, lim] of pairs ``part``, each monotone there (inf where none)."""
        out = np.full(part.size, np.inf)
        k = np.nonzero(part & ~self.now & (self.g0 < 0.0))[0]
        if k.size:
            g1 = self._g(k)(lim[k])
            b = g1 >= 0.0
            if b.any():
                kb = k[b]
                out[kb] = self._refine(kb, np.zeros(kb.size), self.g0[kb], lim[kb], g1[b])
        out[part & self.now] = 0.0
        return out[part]

    def transient_events(self, out, bound, members):
        """First up-crossings where the transient matters: scan, refine, then polynomial."""
        out = out.copy()
        f = self.ch.fast
        tr = np.nonzero(self.has_tr & ~self.now)[0]
        if tr.size == 0:
            return out
        gf, T, G = self.gf[tr], self.T[tr], [v[tr] for v in self.G]
        if f.decay > 0.0:
            t_max = np.minimum(T, _DECADES_12 / f.decay)
            floor = np.maximum(np.maximum(_quad_min_abs(*G, t_max), gf * 1e-12), _SMALLEST)
            with np.errstate(divide='ignore'):
                t_h = np.where(gf > floor, np.minimum(
                    T, np.maximum(0.0, np.log(gf / floor) / f.decay)), 0.0)
        else:
            t_h = T
        mem = members[tr]
        lim = np.minimum(bound[mem], T)
        found, armed = self._scan(tr, np.minimum(t_h, lim), bound, mem)
        out[tr] = np.minimum(out[tr], found)
        lim = np.minimum(np.minimum(bound[mem], T), found)
        late = np.nonzero(t_h < lim)[0]          # only the polynomial can cross past t_h
        if late.size:
            k = tr[late]
            th = t_h[late]
            g = self._g(k)
            g_h = g(th)
            at_h = armed[late] & (g_h >= 0.0)
            t = _upcross(*(v[late] for v in G), th, lim[late], armed[late] | (g_h < 0.0))
            lo, hi = np.maximum(th, t - 1e-9), np.minimum(T[late], t + 1e-9)
            ok = np.isfinite(t)
            glo = np.where(ok, g(np.where(ok, lo, 0.0)), 0.0)
            ghi = np.where(ok, g(np.where(ok, hi, 0.0)), 0.0)
            br = ok & (glo < 0.0) & (ghi >= 0.0)
            if br.any():
                t[br] = self._refine(k[br], lo[br], glo[br], hi[br], ghi[br])
            t = np.where(at_h, th, np.where(ok, t, np.inf))
            out[k] = np.minimum(out[k], t)
        return out

    def _scan(self, tr, stop, bound, mem):
        """Sample each transient pair on its grid up to ``stop``; refine the first crossing."""
        found = np.full(tr.size, np.inf)
        armed = self.g0[tr] < 0.0
        ph, h = (v[tr] for v in self.grid)
        lo, glo, hi, ghi = (np.zeros(tr.size) for _ in range(4))
        t_prev, g_prev = np.zeros(tr.size), self.g0[tr].copy()
        act = np.nonzero(stop > 0.0)[0]
        bracketed = np.zeros(tr.size, bool)
        i0, n_pass = 0, 0
        while act.size:
            B = BLOCKS[min(n_pass, len(BLOCKS) - 1)]
            j = np.arange(1, B + 1)
            k = tr[act]
            tt = np.minimum(ph[act, None] + (i0 + j - 1) * h[act, None], stop[act, None])
            q, qd = self._channel(k, (-1, 1)).at(tt)
            G = self.a[k, None] * q + self.b[k, None] * qd - self.c[k, None]
            tp = np.concatenate((t_prev[act, None], tt[:, :-1]), axis=1)
            gp = np.concatenate((g_prev[act, None], G[:, :-1]), axis=1)
            valid = (tp < stop[act, None]) & (tp < bound[mem[act], None])
            neg = (G < 0.0) & valid
            before = armed[act, None] | np.concatenate(
                (np.zeros((act.size, 1), bool), np.logical_or.accumulate(neg, axis=1)[:, :-1]),
                axis=1)
            cross = (G >= 0.0) & before & valid
            has = cross.any(axis=1)
            first = cross.argmax(axis=1)
            rows = np.arange(act.size)
            hs = act[has]
            lo[hs], glo[hs] = tp[rows, first][has], gp[rows, first][has]
            hi[hs], ghi[hs] = tt[rows, first][has], G[rows, first][has]
            bracketed[hs] = True
            np.minimum.at(bound, mem[hs], hi[hs])
            armed[act] = before[:, -1] | neg[:, -1]
            t_prev[act], g_prev[act] = tt[:, -1], G[:, -1]
            act = act[~has & valid[:, -1] & (tt[:, -1] < stop[act])]
            i0 += B
            n_pass += 1
        b = np.nonzero(bracketed)[0]
        if b.size:
            found[b] = self._refine(tr[b], lo[b], glo[b], hi[b], ghi[b])
        return found, armed

    def past_root(self, k, t):
        """Nudge each root up until its witness is > 0 there (Channel._hi_side)."""
        k, t = np.nonzero(k)[0], t.copy()
        a = np.nonzero((self._g(k)(t) <= 0.0) & (t < self.T[k]))[0]
        if a.size == 0:                        # most roots from a bracket already are
            return t
        g, ta, T = self._g(k[a]), t[a], self.T[k[a]]
        step = np.maximum(np.abs(ta) * 1e-15, 1e-18)
        need = np.ones(a.size, bool)
        for _ in range(1100):
            ta = np.where(need, np.minimum(T, ta + step), ta)
            step = np.where(need, 2.0 * step, step)
            need = (g(ta) <= 0.0) & (ta < T)
            if not need.any():
                break
        t[a] = ta
        return t

    def _refine(self, k, lo, glo, hi, ghi):
        """Illinois regula falsi on brackets g(lo) < 0 <= g(hi) of pairs k (channel._refine)."""
        lo, glo, hi, ghi = lo.copy(), glo.copy(), hi.copy(), ghi.copy()
        side = np.zeros(lo.size, int)
        act = np.nonzero(hi - lo > T_TOL)[0]
        cur, g = act, self._g(k[act])          # g is built for cur; act shrinks inside it
        pos = np.arange(act.size)
        for _ in range(200):
            if act.size == 0:
                break
            if act.size < 0.5 * cur.size:      # rebuilding costs about two evaluations
                cur, g, pos = act, self._g(k[act]), np.arange(act.size)
            L, GL, H, GH, S = lo[act], glo[act], hi[act], ghi[act], side[act]
            with np.errstate(all='ignore'):
                t = (L * GH - H * GL) / (GH - GL)
            t = np.where((L < t) & (t < H), t, 0.5 * (L + H))
            tc = hi[cur].copy()
            tc[pos] = t
            gt = g(tc)[pos]
            up = gt >= 0.0
            H, GH = np.where(up, t, H), np.where(up, gt, GH)
            L, GL = np.where(up, L, t), np.where(up, GL, gt)
            GL = np.where(up & (S == -1), 0.5 * GL, GL)
            GH = np.where(~up & (S == 1), 0.5 * GH, GH)
            lo[act], glo[act], hi[act], ghi[act] = L, GL, H, GH
            side[act] = np.where(up, -1, 1)
            keep = H - L > T_TOL
            act, pos = act[keep], pos[keep]
        return hi


def _quad_min_abs(G0, G1, G2, T):
    """Minimum over [0, T] of |G0 + G1 t + G2 t^2| (channel._quad_min_abs, per element)."""
    with np.errstate(all='ignore'):
        tv = np.where(G2 != 0.0, -G1 / (2.0 * G2), 0.0)
    gT = G0 + T * (G1 + T * G2)
    gv = np.where((tv > 0.0) & (tv < T), G0 + tv * (G1 + tv * G2), G0)
    lo = np.minimum(np.minimum(G0, gT), gv)
    hi = np.maximum(np.maximum(G0, gT), gv)
    return np.where((lo <= 0.0) & (hi >= 0.0), 0.0,
                    np.minimum(np.minimum(abs(G0), abs(gT)), abs(gv)))


def _upcross(G0, G1, G2, t0, T, armed):
    """First up-crossing in (t0, T] (channel._quad_upcross, per element), inf where none."""
    with np.errstate(all='ignore'):
        lin = G2 == 0.0
        disc = G1 * G1 - 4.0 * G2 * G0
        qq = -0.5 * (G1 + np.copysign(np.sqrt(np.maximum(disc, 0.0)), G1))
        quad = ~lin & (disc >= 0.0)
        ra = np.where(lin, np.where(G1 > 0.0, -G0 / G1, np.nan),
                      np.where(quad, qq / G2, np.nan))
        rb = np.where(quad & (qq != 0.0), G0 / qq, np.nan)
    touch = ~lin & (disc == 0.0) & (G2 < 0.0) & armed

    def ok(r):
        return (r > t0) & (r <= T) & ((G1 + 2.0 * G2 * r > 0.0) | touch)

    first, second = np.fmin(ra, rb), np.fmax(ra, rb)
    return np.where(ok(first), first, np.where(ok(second), second, np.inf))
