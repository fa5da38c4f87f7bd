"""
Each member's next event: the witness search of a batch, vectorised over members.

This is :meth:`Channel.first_event` for many channels at once, with its rules (the
functions of :mod:`~dogclutch_ros.core.channel`, evaluated on rows): the start rule, exact
roots of the polynomial part, the transient sampled on its grid up to its horizon, the
crossing refined to ``T_TOL`` by safeguarded Newton (``refine``), and the root nudged until its
witness has crossed.  Only the control flow is the batch's own: the work is done on
(member, armed witness) pairs, grouped by the transient their channel carries (none, the
axial spring's or the flank spring's), so each group has one oscillator.
"""
import functools
from typing import NamedTuple

import numpy as np

from .automaton import Axial, Relative, SLOT_CHANNEL, Witness
from .channel import (_REFINE_MOST, band_at, Bracket, Budget, Channel, dipping, EV_ARRAY,
                      Fast, horizon, monotone_event, moving_in, now_at, nudge, on_boundary,
                      probe_cap, reached, refine, returns_at, risen, root_bracket, start_band,
                      T_TOL, turn_after, unrisen, upcross, witness_parts, WORK_BUDGET)
from .xp import ARRAY

BLOCKS = (2, 8, 32, 64)          # transient samples per pass (most crossings are in the first 2)
REFINE_ROUND = 4                 # refinement steps between dropping the brackets that closed
_SLOT_CH = np.array(SLOT_CHANNEL)


def next_events(ax, rel, ws, T, osc):
    """
    Each member's next event within [0, T]: time [s] (inf: none) and its Witness (tag 0: none).

    Pairs (member, armed slot) fall into three groups by the transient their channel carries:
    none, the axial spring's, or the flank spring's (each group one oscillator), and a
    fourth: the axial channel riding on the flank's (flank friction), whose witnesses are
    monotone up to the member's relative events and are bracketed by their end values
    (``monotone_event``).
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
                m = mi[rows_by[g][w]]
                t_ev[m], g_ev = chans[g].past_root(w, t_ev[m])
                hit[m] = ~unrisen(t_ev[m], T[m], g_ev)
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
        g0 = A * q0 + B * qd0 - self.c
        qdd, qddd = self.ch.derivs()             # the start rule of Channel.first_event
        up = A * qd0 + B * qdd
        at_zero = on_boundary(g0, A, B, self.c, q0, qd0, up)
        curv = A * qdd + B * qddd
        self.now = at_zero & moving_in(up, curv)
        self.g_raw = g0                          # as computed (the monotone path's start)
        self.g0 = np.where(at_zero, 0.0, g0)
        self.G, self.gf, self.has_tr = witness_parts(A, B, self.c, self.ch)
        self.moves = (self.G[1] != 0.0) | (self.G[2] != 0.0)     # its polynomial part
        # the scan's start: on the boundary, its parts as the Simulator's first piece has
        # them, whose sign arms its first interval (a stop let go a period late)
        self.start = self.g0
        z = np.nonzero(at_zero)[0]
        if z.size and self.ch.fast is not None:   # (on those rows only: speed)
            e, ed = self._channel(z).fast.at(0.0)
            self.start = self.g0.copy()
            self.start[z] = self.G[0][z] + self.kappa[z] * (A[z] * e + B[z] * ed)
        self.t_now = np.where(self.now, 0.0, np.inf)
        r = np.nonzero(self.now)[0]
        if r.size:                               # (the rule on those rows only: speed)
            band = start_band(A[r], B[r], self.c[r], q0[r], qd0[r], self.gf[r])
            self.t_now[r] = now_at(self._g(r), [v[r] for v in self.G], self.has_tr[r], band,
                                   up[r], probe_cap(self.ch.fast), self.T[r], EV_ARRAY)
            self.now[r] = np.isfinite(self.t_now[r])
        self.dip = np.full(g0.size, np.inf)     # dips in the rounding (Channel.first_event)
        d = np.nonzero(at_zero & dipping(up, curv))[0]
        if d.size and self.ch.fast is not None:  # (on those rows only: speed; the scan's)
            with np.errstate(all='ignore'):      # a dip's bottom past any step: inf
                self.dip[d] = returns_at(self._g(d), up[d], curv[d], [v[d] for v in self.G],
                                         self.gf[d], self.ch.fast, EV_ARRAY)
        f = self.ch.fast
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

    def _gd(self, k):
        """Return the witnesses of pairs ``k`` and their slopes, ``t -> (g, g')`` (refine)."""
        ch, a, b, c = self._channel(k), self.a[k], self.b[k], self.c[k]

        def gd(t):
            q, qd, qdd = ch.at2(t)
            return a * q + b * qd - c, a * qd + b * qdd
        return gd

    def poly_events(self):
        """Exact first up-crossings where there is no transient (inf where none)."""
        out = np.full(self.a.size, np.inf)
        k = ~self.has_tr
        G0, G1, G2, T = (v[k] for v in (*self.G, self.T))
        with np.errstate(all='ignore'):
            t = upcross((G0, G1, G2), 0.0, T, self.g0[k] < 0.0, EV_ARRAY)
            t = self._reached(np.nonzero(k)[0], t, (G0, G1, G2), T)
        end = np.isinf(t) & (self.g0[k] < 0.0)
        if end.any():                            # evaluated as the state will be
            end[end] = self._g(np.nonzero(k)[0][end])(T[end]) >= 0.0
        out[k] = np.where(end, T, t)             # the root rounded just past the end
        out[self.now] = self.t_now[self.now]
        return out

    def monotone_events(self, part, lim):
        """Crossings in [0, lim] of pairs ``part``, each monotone there (inf where none)."""
        out = np.full(part.size, np.inf)
        k = np.nonzero(part & ~self.now)[0]
        if k.size:                               # the Simulator's rule (Channel.first_event)
            out[k] = monotone_event(self._g(k), functools.partial(self._refine, k),
                                    self.g_raw[k], self.dip[k], lim[k], EV_ARRAY)
        now = part & self.now
        out[now] = self.t_now[now]
        return out[part]

    def transient_events(self, out, bound, members):
        """First up-crossings where the transient matters: scan, refine, then polynomial."""
        out = out.copy()
        f = self.ch.fast
        tr = np.nonzero(self.has_tr & ~self.now)[0]
        if tr.size == 0:
            return out
        gf, T, G = self.gf[tr], self.T[tr], [v[tr] for v in self.G]
        with np.errstate(all='ignore'):
            t_h = horizon(f, G, gf, T, EV_ARRAY)
        mem = members[tr]
        lim = np.minimum(bound[mem], T)
        before = bound.copy()
        found, armed, undecided, rounded = self._scan(tr, np.minimum(t_h, lim), bound, mem)
        if rounded.any():
            # a crossing of the rounding bounded its member's other pairs in the scan: that
            # bound is undone, and all the member's pairs go to the Simulator's search
            # (review: a witness touching zero exactly hid another's crossing after it)
            m = np.unique(mem[rounded])
            bound[m] = before[m]
            undecided |= np.isin(mem, m)
            found[undecided] = np.inf
        for i in np.nonzero(undecided)[0]:       # its whole span, the horizon's part too
            found[i] = self._by_pieces(tr[i], min(bound[mem[i]], T[i]))
        found = np.minimum(found, np.where(self.dip[tr] <= lim, self.dip[tr], np.inf))
        out[tr] = np.minimum(out[tr], found)
        lim = np.minimum(np.minimum(bound[mem], T), found)
        late = np.nonzero((t_h < lim) & ~undecided)[0]   # only the polynomial past t_h
        if late.size:
            k = tr[late]
            th = t_h[late]
            g = self._g(k)
            g_h = g(th)
            at_h = armed[late] & (g_h >= 0.0)
            with np.errstate(all='ignore'):
                Gl = [v[late] for v in G]
                t_up = upcross(Gl, th, lim[late], armed[late] | (g_h < 0.0), EV_ARRAY)
                t = self._reached(k, t_up, Gl, lim[late])
            lo, hi = root_bracket(t, th, T[late], EV_ARRAY)
            ok = np.isfinite(t)
            glo = np.where(ok, g(np.where(ok, lo, 0.0)), 0.0)
            ghi = np.where(ok, g(np.where(ok, hi, 0.0)), 0.0)
            br = ok & (glo < 0.0) & (ghi >= 0.0)
            if br.any():
                t[br] = self._refine(k[br], lo[br], glo[br], hi[br], ghi[br])
            t = np.where(at_h, th, np.where(ok, t, np.inf))
            # the root rounded past the end, g as the state will be computed there is not
            end = np.nonzero(~at_h & ~ok & (armed[late] | (g_h < 0.0)))[0]
            if end.size:
                le = lim[late][end]
                t[end] = np.where(self._g(k[end])(le) >= 0.0, le, np.inf)
            # the transient's tail still decides past the horizon: held below zero against
            # the polynomial, or its root shifted past the root's bracket (the Simulator's
            # search goes on to the far horizon, Channel._transient_event)
            tail = ~at_h & (((g_h < 0.0) & (Gl[0] + th * (Gl[1] + th * Gl[2]) >= 0.0))
                            | (ok & ~br) | (np.isfinite(t_up) & ~ok))
            for i in np.nonzero(tail)[0]:
                t[i] = self._by_pieces(k[i], min(bound[mem[late[i]]], T[late[i]]))
            out[k] = np.minimum(out[k], t)
        return out

    def _scan(self, tr, stop, bound, mem):
        """
        Sample each transient pair on its grid up to ``stop``; refine the first crossing.

        Between two samples the transient part is monotone (the grid has its extrema), and
        the samples decide where the polynomial part moves the same way.  Where the parts
        move apart (or the polynomial turns) and their bounds straddle zero, a crossing
        can hide between the samples (review: a spring's swing
        against a parabola, above zero for 46 us between samples 107 us apart): such a
        pair is ``undecided`` and left to the Simulator's search (:meth:`_by_pieces`), and
        so is one whose crossing was the rounding's (``risen``): that search goes on past it.
        Returns ``(found, armed, undecided, rounded)``: ``rounded`` the pairs whose crossing
        was the rounding's (they have bounded their members, :meth:`transient_events`).
        """
        found = np.full(tr.size, np.inf)
        undecided = np.zeros(tr.size, bool)
        armed = self.g0[tr] < 0.0
        ph, h = (v[tr] for v in self.grid)
        lo, glo, hi, ghi = (np.zeros(tr.size) for _ in range(4))
        t_prev, g_prev = np.zeros(tr.size), self.start[tr].copy()
        act = np.nonzero(stop > 0.0)[0]
        bracketed, sure = np.zeros(tr.size, bool), np.zeros(tr.size, bool)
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
            # the interval's start below zero arms it too: a boundary start's parts
            before = (armed[act] | (g_prev[act] < 0.0))[:, None] | np.concatenate(
                (np.zeros((act.size, 1), bool), np.logical_or.accumulate(neg, axis=1)[:, :-1]),
                axis=1)
            cross = (G >= 0.0) & before & valid
            has = cross.any(axis=1)
            first = cross.argmax(axis=1)
            hid, apart = (np.zeros(G.shape, bool) for _ in range(2))
            m = np.nonzero(self.moves[k])[0]     # a constant polynomial part: g is monotone
            if m.size:
                hid[m], apart[m] = self._hidden(k[m], tp[m], gp[m], tt[m], G[m], before[m])
            hid &= valid & ~cross
            hid &= np.where(has[:, None], j[None, :] - 1 < first[:, None], True)
            odd = hid.any(axis=1)
            undecided[act[odd]] = True
            has &= ~odd
            rows = np.arange(act.size)
            hs = act[has]
            lo[hs], glo[hs] = tp[rows, first][has], gp[rows, first][has]
            hi[hs], ghi[hs] = tt[rows, first][has], G[rows, first][has]
            bracketed[hs] = True
            sure[hs] = ~apart[rows, first][has]      # g monotone on it: the band decides below
            np.minimum.at(bound, mem[hs], hi[hs])
            armed[act] = before[:, -1] | neg[:, -1]
            t_prev[act], g_prev[act] = tt[:, -1], G[:, -1]
            act = act[~has & ~odd & valid[:, -1] & (tt[:, -1] < stop[act])]
            i0 += B
            n_pass += 1
        b = np.nonzero(bracketed & ~undecided)[0]
        rounded = np.zeros(tr.size, bool)
        if b.size:
            found[b] = self._refine(tr[b], lo[b], glo[b], hi[b], ghi[b])
            k = tr[b]                            # past the band at its end: a crossing
            Gk = [v[k] for v in self.G]
            sure[b] &= ghi[b] > band_at(Gk, self.c[k], self.gf[k], 0.0, hi[b], EV_ARRAY)
            b = b[~sure[b]]
        if b.size:
            k = tr[b]                            # a crossing of the rounding: the Simulator's
            f = self.ch.fast
            band = band_at([v[k] for v in self.G], self.c[k], self.gf[k], f.decay, found[b],
                           EV_ARRAY)
            rounded[b] = risen(self._g(k), self._gd(k), found[b], self.T[k], band,
                               probe_cap(f), EV_ARRAY) >= 0.0
        return found, armed, undecided, rounded

    def _hidden(self, k, tp, gp, tt, G, before):
        """
        Tell which sample intervals of pairs k the samples cannot decide (:meth:`_scan`).

        And which the parts move apart on (or the polynomial turns): ``(hidden, apart)``.
        """
        G0, G1, G2 = (v[k, None] for v in self.G)
        P, Pp = G0 + tt * (G1 + tt * G2), G0 + tp * (G1 + tp * G2)
        H, Hp = G - P, gp - Pp                   # the transient parts, as the samples have them
        bent = G2 != 0.0
        tc = np.where(bent, -G1 / (2.0 * np.where(bent, G2, 1.0)), -1.0)
        turns = (tp < tc) & (tc < tt)
        Pc = np.where(turns, G0 + tc * (G1 + tc * G2), P)
        top = np.maximum(np.maximum(P, Pp), Pc) + np.maximum(H, Hp)
        bottom = np.minimum(np.minimum(P, Pp), Pc) + np.minimum(H, Hp)
        apart = turns | ((P - Pp) * (H - Hp) < 0.0)
        return apart & (top >= 0.0) & (before | (bottom < 0.0)), apart

    def _by_pieces(self, r, lim):
        """Pair r's first crossing in (0, lim] by the Simulator's search (inf: none)."""
        coef = (self.p0, self.p1, self.p2, self.kappa, self.e0, self.ed0)
        p0, p1, p2, kappa, e0, ed0 = (float(v[r]) for v in coef)
        ch = Channel(p0, p1, p2, kappa, Fast(e0, ed0, *self.osc), Budget(WORK_BUDGET))
        a, b, c = (float(v[r]) for v in (self.a, self.b, self.c))
        G, gf, _ = witness_parts(a, b, c, ch)
        t = ch._transient_event(a, b, c, G, gf, float(self.g0[r]), float(self.T[r]),
                                float(lim))
        return np.inf if t is None else t

    def _reached(self, k, t, G, lim):
        """channel.reached of pairs k, on the rows where it can change t (speed)."""
        r = np.nonzero(turn_after(t, G, lim, EV_ARRAY)[1])[0]
        if r.size:
            t = t.copy()
            t[r] = reached(self._g(k[r]), t[r], [v[r] for v in G], lim[r], EV_ARRAY)
        return t

    def past_root(self, k, t):
        """Nudge roots of pairs k until their witness is > 0 (channel.nudge): ``(t, g(t))``."""
        k = np.nonzero(k)[0]
        g = self._g(k)
        t = nudge(g, t, self.T[k], EV_ARRAY)
        return t, g(t)

    def _refine(self, k, lo, glo, hi, ghi):
        """Refine brackets g(lo) < 0 <= g(hi) of pairs k to T_TOL (channel.refine)."""
        br = Bracket.start(lo.copy(), glo.copy(), hi.copy(), ghi.copy())
        act = np.nonzero(br.hi - br.lo > T_TOL)[0]
        left = _REFINE_MOST
        while act.size and left > 0:             # in rounds, each on the brackets still open
            n = min(REFINE_ROUND, left)
            step = refine(self._gd(k[act]), Bracket(*(v[act] for v in br)), n, EV_ARRAY)
            for v, w in zip(br, step):
                v[act] = w
            left -= n
            act = act[br.hi[act] - br.lo[act] > T_TOL]
        return br.hi
