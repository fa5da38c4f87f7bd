"""
What an impact leaves in 1 kHz samples: contact episodes and their features.

Contacts last 0.1 ms (face, stops) to 0.5 ms (flanks), so a 1 kHz sample rarely falls in
one, and sampled force peaks say nothing.  Between contacts the motion is known exactly
(``m x'' = F``, shafts under their torques), so a tick whose speed change breaks that law
holds a contact.  Consecutive such ticks are one *episode*; the samples before and after
it are free flight, and extrapolating them to the contact gives continuous features:

- axial episode (face, end stop): arrival and release time at the contact level (x0,
  x_s,i or x0 + h_t), rebound speed, and the change of each shaft speed across it (the
  face friction: the drop of dw);
- rotational episode (flank): the time where the relative-angle lines before and after
  meet, and the change of each shaft speed (the rebound of dw; their ratio is J_g / J_s);
- time to engage: that time of the first flank episode after which |dw| <= omega_tol at
  the final position.

The same function extracts them from a bag and from the simulation sampled at the bag's
times, with the same :class:`Noise` (estimated once from the bag), so the two compare like
with like.  Each feature carries its standard deviation from that noise.
"""
from dataclasses import dataclass

import numpy as np

K_WINDOW = 20            # free samples averaged on each side of an episode, at most
MAD = 1.4826             # median absolute deviation -> standard deviation (normal noise)
TOL = 8.0                # a tick holds a contact beyond TOL standard deviations


@dataclass(frozen=True)
class Noise:
    """Measurement noise estimated from a bag [m, m/s, rad, rad/s]; thresholds from it."""

    x: float
    v: float
    xi: float
    w: float

    @property
    def tol_v(self):
        """Speed change per tick [m/s] beyond free flight that marks an axial contact."""
        return TOL * np.sqrt(2.0) * self.v

    @property
    def tol_dw(self):
        """Change of dw per tick [rad/s] beyond free flight that marks a flank contact."""
        return TOL * 2.0 * self.w


@dataclass
class Samples:
    """
    Sampled signals (SI): t, x, v, w_s, w_g, xi = theta_g - theta_s; F over each tick.

    ``T_s``, ``T_g`` [N m]: the shaft torques over each tick (None: the parameters').
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    w_s: np.ndarray
    w_g: np.ndarray
    xi: np.ndarray
    F: np.ndarray
    T_s: np.ndarray = None
    T_g: np.ndarray = None

    @property
    def dw(self):
        return self.w_g - self.w_s


@dataclass
class Features:
    """Episodes of one run: rows of AX_COLS / ROT_COLS values, their sigmas, t_engage."""

    ax: np.ndarray
    ax_sig: np.ndarray
    rot: np.ndarray
    rot_sig: np.ndarray
    t_engage: float
    t_engage_sig: float
    ax_shared: np.ndarray = None    # per axial episode: its shaft-speed jump holds a flank's
    ax_at: np.ndarray = None        # time [s] of each episode's first contact tick
    rot_at: np.ndarray = None


AX_COLS = ('t_arrive', 't_release', 'v_rebound', 'dw_s', 'dw_g')
ROT_COLS = ('t_flank', 'dw_s', 'dw_g')
KIND = {'t_arrive': 'time', 't_release': 'time', 't_flank': 'time', 't_engage': 'time',
        'v_rebound': 'speed', 'dw_s': 'rotation', 'dw_g': 'rotation'}


def _free_accel(s, p):
    """Free-flight accelerations per tick: axial [m/s^2], sleeve, gear [rad/s^2]."""
    n = len(s.t)
    T_s = np.broadcast_to(p.T_s if s.T_s is None else s.T_s, (n,))
    T_g = np.broadcast_to(p.T_g if s.T_g is None else s.T_g, (n,))
    return s.F / p.m, T_s / p.J_s, T_g / p.J_g


@dataclass(frozen=True)
class _Free:
    """Free flight of the shafts under the per-tick torques, integrated from t = 0."""

    t: np.ndarray
    a_s: np.ndarray       # per tick [rad/s^2]
    a_g: np.ndarray
    B_s: np.ndarray       # speed a free shaft gains from 0 to each sample [rad/s]
    B_g: np.ndarray
    R: np.ndarray         # B_g - B_s
    Q: np.ndarray         # integral of R from 0 to each sample [rad]

    @classmethod
    def of(cls, s, p):
        h = _steps(s)
        _, a_s, a_g = _free_accel(s, p)
        B_s, B_g = np.cumsum(a_s * h), np.cumsum(a_g * h)
        R = B_g - B_s
        Q = np.cumsum(0.5 * h * (np.concatenate(([0.0], R[:-1])) + R))   # R is linear per tick
        return cls(s.t, a_s, a_g, B_s, B_g, R, Q)

    def gain(self, t_ref):
        """``(B_s, B_g)`` at any time ``t_ref`` [s] (linear within its tick)."""
        k = min(int(np.searchsorted(self.t, t_ref)), len(self.t) - 1)
        dt = self.t[k] - t_ref
        return self.B_s[k] - self.a_s[k] * dt, self.B_g[k] - self.a_g[k] * dt

    def line(self, s, idx, wt, k):
        """Return the relative-angle line at sample ``k`` from samples ``idx``: value, slope."""
        dt = s.t[k] - s.t[idx]
        q = s.xi[idx] + s.dw[idx] * dt + (self.Q[k] - self.Q[idx]) - self.R[idx] * dt
        return (float(np.average(q, weights=wt)),
                float(np.average(s.dw[idx] + self.R[k] - self.R[idx], weights=wt)))


def _steps(s):
    return np.diff(np.concatenate(([0.0], s.t)))


def estimate_noise(s, p):
    """Robust noise levels of a bag from its free-flight ticks (floors keep them > 0)."""
    h = _steps(s)[1:]
    a, a_s, a_g = _free_accel(s, p)
    a, a_s, a_g = a[1:], a_s[1:], a_g[1:]
    # second differences of the speeds: noise alone in free flight and at rest alike (a
    # long rest on a face would bias first differences), var = 6 sigma^2
    d2v = np.diff(np.diff(s.v) - a * h)
    sig_v = MAD * np.median(np.abs(d2v)) / np.sqrt(6.0)
    d2w = np.concatenate((np.diff(np.diff(s.w_s) - a_s * h), np.diff(np.diff(s.w_g) - a_g * h)))
    sig_w = MAD * np.median(np.abs(d2w)) / np.sqrt(6.0)
    rx = np.diff(s.x) - 0.5 * (s.v[1:] + s.v[:-1]) * h
    var_x = (MAD * np.median(np.abs(rx))) ** 2 - 0.5 * (sig_v * h.mean()) ** 2
    rxi = np.diff(s.xi) - 0.5 * (s.dw[1:] + s.dw[:-1]) * h
    var_xi = (MAD * np.median(np.abs(rxi))) ** 2 - (sig_w * h.mean()) ** 2
    return Noise(max(np.sqrt(max(var_x, 0.0) / 2.0), 1e-7), max(sig_v, 1e-5),
                 max(np.sqrt(max(var_xi, 0.0) / 2.0), 1e-6), max(sig_w, 1e-4))


def _runs(mask):
    """Return the maximal runs ``[(a, b)]`` of True in ``mask`` (inclusive indices)."""
    out, a = [], None
    for i, m in enumerate(mask):
        if m and a is None:
            a = i
        elif not m and a is not None:
            out.append((a, i - 1))
            a = None
    if a is not None:
        out.append((a, len(mask) - 1))
    return out


def _window(calm, j, step, n, dev=None):
    """
    Free samples next to sample ``j`` going ``step`` (-1 back, +1 on), at most K_WINDOW.

    With ``dev`` (per tick, the break of free flight over its threshold) also their
    weights: ``(idx, weights)``.  A contact that reaches a tick next to its episode without
    crossing the threshold leaves the sample between them off free flight: that sample is
    weighted ``1 - dev^2`` of the tick beyond it, so it fades out as the contact reaches
    in, and it is out (weight 0) just when the tick joins the episode.  Features are then
    continuous in the parameters instead of jumping by up to the threshold (8 sigma) when a
    contact's end crosses a sample; the same holds at the far end of a window that stops
    at another episode.
    """
    out = [j]
    stopped = False
    while len(out) < K_WINDOW:
        nxt = out[-1] + step
        tick = out[-1] if step < 0 else nxt       # the tick between the two samples
        if nxt < 0 or nxt >= n or not calm[tick]:
            stopped = 0 <= nxt < n
            break
        out.append(nxt)
    idx = np.array(out)
    if dev is None:
        return idx
    wt = np.ones(len(idx))
    if len(idx) > 1:
        ticks = np.maximum(idx[1:], idx[:-1])
        wt[0] = 1.0 - min(dev[ticks[0]], 1.0) ** 2
        if stopped:
            wt[-1] *= 1.0 - min(dev[ticks[-1]], 1.0) ** 2
        wt = np.maximum(wt, 1e-3)
    return idx, wt


def _n_eff(wt):
    """Effective number of samples of weights ``wt`` (for the noise of a weighted mean)."""
    return float(np.sum(wt)) ** 2 / float(np.sum(wt ** 2))


def _cross(x, v, acc, L, lo, hi):
    """Offset tau [s] in [lo, hi] where ``x + v tau + acc tau^2 / 2`` meets L (nearest)."""
    c = x - L
    if abs(acc) < 1e-300:
        tau = -c / v if v != 0.0 else 0.5 * (lo + hi)
        return min(max(tau, lo), hi)
    disc = v * v - 2.0 * acc * c
    if disc < 0.0:
        return min(max(-v / acc, lo), hi)
    r = np.sqrt(disc)
    roots = ((-v - r) / acc, (-v + r) / acc)
    mid = 0.5 * (lo + hi)
    tau = min(roots, key=lambda q: 0.0 if lo <= q <= hi else min(abs(q - lo), abs(q - hi)) +
              1e-9 * abs(q - mid))
    return min(max(tau, lo), hi)


def extract(s, p, noise):
    """Return the :class:`Features` of sampled signals ``s`` (params ``p``: geometry, m, J)."""
    n = len(s.t)
    h = _steps(s)
    a = s.F / p.m
    fr = _Free.of(s, p)
    dev_ax, dev_rot = deviations(s, p, noise)
    ax_hit, rot_hit = dev_ax > 1.0, dev_rot > 1.0
    calm = ~(ax_hit | rot_hit)

    def shafts(win, t_ref):
        """Mean shaft speeds of window samples extrapolated to t_ref, and the count."""
        idx, wt = win
        b_s, b_g = fr.gain(t_ref)
        return (np.average(s.w_s[idx] + b_s - fr.B_s[idx], weights=wt),
                np.average(s.w_g[idx] + b_g - fr.B_g[idx], weights=wt), _n_eff(wt))

    def jumps(before, after, t0, t1):
        ws0, wg0, k0 = shafts(_window(calm, before, -1, n, dev_rot), t0)
        ws1, wg1, k1 = shafts(_window(calm, after, +1, n, dev_rot), t1)
        sig = noise.w * np.sqrt(1.0 / k0 + 1.0 / k1)
        return ws1 - ws0, wg1 - wg0, sig

    def side(k, k2, tick, L, lo, hi):
        """Crossing offset from sample k, blended toward the next free sample k2 (weights)."""
        tau = _cross(s.x[k], s.v[k], a[tick], L, lo, hi)
        out = np.array((s.t[k] + tau, s.v[k] + a[tick] * tau, tau))
        if k2 is None:
            return out
        # sample k2 carried to t[k] by free flight over the tick between them
        dt = s.t[k] - s.t[k2]
        a2 = a[max(k, k2)]
        x2 = s.x[k2] + s.v[k2] * dt + 0.5 * a2 * dt * dt
        v2 = s.v[k2] + a2 * dt
        tau2 = _cross(x2, v2, a[tick], L, lo, hi)
        alt = np.array((s.t[k] + tau2, v2 + a[tick] * tau2, tau2 + abs(dt)))
        w = 1.0 - min(dev_ax[max(k, k2)], 1.0) ** 2
        return w * out + (1.0 - w) * alt

    levels = np.array([p.x_s_i, p.x0, p.x_f])
    ax, ax_sig, shared, ax_at, rot_at = [], [], [], [], []
    for i0, i1 in _runs(ax_hit):
        if i0 == 0:
            continue
        ax_at.append(s.t[i0])
        j = i0 - 1
        L = levels[np.argmin(np.abs(levels - 0.5 * (s.x[j] + s.x[i1])))]
        t_a, v_a, tau = side(j, j - 1 if j >= 1 and calm[j] else None, i0, L, 0.0, h[i0])
        sig_ta = np.hypot(noise.x, noise.v * tau) / max(abs(v_a), noise.tol_v)
        if i1 == n - 1:                                 # still in contact when the bag ends
            ax.append((t_a, np.nan, np.nan, np.nan, np.nan))
            ax_sig.append((sig_ta, 1.0, 1.0, 1.0, 1.0))
            shared.append(False)
            continue
        t_r, v_r, tau = side(i1, i1 + 1 if calm[i1 + 1] else None, i1, L, -h[i1], 0.0)
        sig_tr = np.hypot(noise.x, noise.v * tau) / max(abs(v_r), noise.tol_v)
        d_s, d_g, sig_w = jumps(j, i1, t_a, t_r)
        # a flank contact inside the same span (an end-stop bounce during a side impact)
        # makes the same jump a flank feature too: counted there only
        shared.append(bool(rot_hit[j + 1:i1 + 1].any()))
        ax.append((t_a, t_r, v_r, d_s, d_g))
        ax_sig.append((sig_ta, sig_tr, noise.v, sig_w, sig_w))
    rot, rot_sig = [], []
    t_eng, t_eng_sig = np.nan, 1.0
    for i0, i1 in _runs(rot_hit):
        if i0 == 0 or i1 == n - 1:
            continue
        rot_at.append(s.t[i0])
        j = i0 - 1
        lines = []
        for k, step in ((j, -1), (i1, +1)):
            idx, wt = _window(calm, k, step, n, dev_rot)
            lines.append((s.t[k], *fr.line(s, idx, wt, k), _n_eff(wt)))
        (t0, q0, d0, k0), (t1, q1, d1, k1) = lines
        t_f = (q1 - q0 + d0 * t0 - d1 * t1) / (d0 - d1)
        span = K_WINDOW * float(np.median(h))
        # each line's value at its anchor and its slope are uncertain; the slope's error
        # acts over the lever from the anchor to the crossing, which is long where the two
        # lines are nearly parallel (two flank contacts between the same free samples, as
        # in case 3, leave dw almost as it was): such a time then carries nothing
        var_q = noise.xi ** 2 + 2.0 * (noise.w * span) ** 2
        sig_t = np.sqrt(var_q * (1.0 / k0 + 1.0 / k1) +
                        noise.w ** 2 * ((t_f - t0) ** 2 / k0 + (t_f - t1) ** 2 / k1)) / \
            abs(d0 - d1)
        d_s, d_g, sig_w = jumps(j, i1, t_f, t_f)
        rot.append((t_f, d_s, d_g))
        rot_sig.append((sig_t, sig_w, sig_w))
        if np.isnan(t_eng) and abs(d1) <= p.omega_tol and s.x[i1] >= p.x_f - p.x_fed:
            t_eng, t_eng_sig = t_f, sig_t
    shape = lambda rows, c: np.array(rows, float).reshape(-1, c)   # noqa: E731
    return Features(shape(ax, 5), shape(ax_sig, 5), shape(rot, 3), shape(rot_sig, 3),
                    t_eng, t_eng_sig, np.array(shared, bool), np.array(ax_at, float),
                    np.array(rot_at, float))


def deviations(s, p, noise):
    """``(axial, rotational)`` per tick i (sample i-1 to i): its break of free flight / TOL."""
    h = _steps(s)[1:]
    a, a_s, a_g = _free_accel(s, p)
    ax = np.zeros(len(s.t))
    rot = np.zeros(len(s.t))
    ax[1:] = np.abs(np.diff(s.v) - a[1:] * h) / noise.tol_v
    rot[1:] = np.abs(np.diff(s.dw) - (a_g - a_s)[1:] * h) / noise.tol_dw
    return ax, rot


def contact_ticks(s, p, noise):
    """``(axial, rotational)``: tick i (from sample i-1 to i) breaks the free-flight law."""
    ax, rot = deviations(s, p, noise)
    return ax > 1.0, rot > 1.0


def initial_speeds(s, p, noise):
    """``(omega_s0, dw0)`` [rad/s] at t = 0 from the free samples before the first contact."""
    ax, rot = contact_ticks(s, p, noise)
    hit = np.flatnonzero(ax | rot)
    first = int(hit[0]) if len(hit) else len(s.t)
    idx = np.arange(0, max(1, min(first, K_WINDOW)))
    fr = _Free.of(s, p)
    w_s = np.mean(s.w_s[idx] - fr.B_s[idx])
    w_g = np.mean(s.w_g[idx] - fr.B_g[idx])
    return w_s, w_g - w_s
