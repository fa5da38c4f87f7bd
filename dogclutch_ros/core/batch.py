"""
Advances many engagements at once, numpy across the batch (what a sweep runs).

The automaton is the one :class:`~dogclutch_ros.core.simulator.Simulator` steps: the same
channels, witnesses and jumps, evaluated with :data:`~dogclutch_ros.core.xp.ARRAY`.  Members
share the parameters but each has its own initial relative angle ``xi0`` [rad], mismatch
``dw0`` [rad/s] and actuator force ``F`` [N], held constant (Eq. 22-30).  Every member runs
event to event on its own clock, so one pass of the loop takes the next event of every
member still running, and a member leaves the batch at its outcome.

Event times are found as :meth:`Channel.first_event` finds them, vectorised over the batch
(:mod:`dogclutch_ros.core.batch_events`).
"""
import math
from typing import NamedTuple

import numpy as np

from . import automaton as ha
from . import bevel, taper
from .automaton import L2, L4
from .batch_events import next_events
from .channel import Channel, Fast
from .param_file import ParameterError
from .params import DEG
from .simulator import OUTCOMES, pressed_through, ZenoError
from .xp import ARRAY

__all__ = ['BatchResult', 'OUTCOMES', 'run']


class BatchResult(NamedTuple):
    """Per member: outcome (index into OUTCOMES), impact counts, time of the outcome [s]."""

    outcome: np.ndarray
    face_impacts: np.ndarray
    side_impacts: np.ndarray
    t: np.ndarray


def run(p, xi0, dw0, F, t_end=None, width=8192, max_events=100000):
    """
    Simulate each member from rest at x_s,i (``initial_state``) to its outcome.

    ``xi0`` [rad], ``dw0`` [rad/s] and ``F`` [N] broadcast to the batch; the other initial
    conditions and all parameters come from ``p``.  Runs to ``t_end`` [s] (``p.t_end``) at
    most; a member stops early when engaged (g10) or blocked for good (automaton.blocked).
    At most ``width`` members run at once; a finished one makes room for the next, so the
    work per pass stays large while the slow members finish (each pass costs ~2 ms of
    Python whatever its width).
    """
    if bevel.chamfered(p):
        raise ParameterError(f"parameter 'chamfer_depth' = {p.chamfer_depth:g} m: the batch "
                             'does not step the bevel contact (l5); use the scalar engine')
    if taper.sides(p):
        raise ParameterError(f"parameter 'back_taper_deg' = {p.back_taper / DEG:g} deg: the "
                             'batch does not step tapered flanks in free flight and side '
                             'contacts (l6); use the scalar engine')
    xi0, dw0, F = (np.asarray(v, dtype=float).ravel() for v in np.broadcast_arrays(xi0, dw0, F))
    n = xi0.size
    t_end = p.t_end if t_end is None else t_end
    osc = ha.oscillators(p)
    a_c = ha.inputs(p, 0.0, p.T_s, p.T_g).a_c
    out = BatchResult(np.full(n, 2), np.zeros(n, int), np.zeros(n, int), np.full(n, t_end))
    live, s, f, events = np.arange(0), _start(p, xi0[:0], dw0[:0]), F[:0], np.zeros(0, int)
    queued = 0
    while live.size or queued < n:
        if queued < n and live.size < 0.75 * width:
            new = np.arange(queued, min(n, queued + width - live.size))
            queued = new[-1] + 1
            s = ha.State(*(np.concatenate(v) for v in zip(s, _start(p, xi0[new], dw0[new]))))
            live, f = np.concatenate((live, new)), np.concatenate((f, F[new]))
            events = np.concatenate((events, np.zeros(new.size, int)))
        T = t_end - s.t
        u = ha.inputs(p, f, p.T_s, p.T_g)
        ax, rel = ha.channels(s, p, u, ARRAY)
        t_ev, hit_w = next_events(ax, rel, ha.witnesses(s, p, u, ARRAY), T, osc)
        hit = hit_w.tag != 0
        dt = np.where(hit, t_ev, T)
        deep = _face_through(ax, osc, s, dt, p)
        if deep is not None:
            i = live[deep[0]]
            raise ZenoError(f'{deep[1]} in engagement {i} (xi0 = {xi0[i]:g} rad, dw0 = '
                            f'{dw0[i]:g} rad/s, F = {F[i]:g} N)')
        x, v, xi, dw = _channels_at(ax, rel, osc, dt)
        src = s.loc
        s = s._replace(t=np.where(hit, s.t + dt, t_end), x=x, v=v, xi=xi, dw=dw,
                       th_c=s.th_c + dt * (s.w_c + 0.5 * a_c * dt), w_c=s.w_c + a_c * dt)
        s, guard = ha.jump(s, hit_w, p, u, ARRAY)
        hits = ha.impacts(src, s.loc, guard)       # no bevel hits: flat tips only
        out.face_impacts[live] += hits.face
        out.side_impacts[live] += hits.side
        events += 1
        if events.max() > max_events:
            i = live[np.argmax(events)]
            raise ZenoError(f'more than {max_events} events in engagement {i} (xi0 = '
                            f'{xi0[i]:g} rad, dw0 = {dw0[i]:g} rad/s, F = {F[i]:g} N)')
        engaged = s.loc == L4
        done = engaged | (ha.blocked(s.loc, s.dw, u.a_rel) & ha.at_rest(s, p, u, ARRAY)) | ~hit
        if done.any():
            out.outcome[live[engaged]] = 0
            out.outcome[live[done & ha.blocked(s.loc, s.dw)]] = 1     # outcome_of's rule
            out.t[live[done]] = s.t[done]
            keep = ~done
            live, f, events = live[keep], f[keep], events[keep]
            s = ha.State(*(v[keep] for v in s))
    return out


def _start(p, xi0, dw0):
    """Batch state at t = 0: automaton.initial_state with each member's xi0, dw0."""
    return ha.State(*(np.full(xi0.size, f) if np.ndim(f) == 0 else f.copy()
                      for f in ha.initial_state(p, xi0, dw0)))


def _face_through(ax, osc, s, T, p):
    """
    simulator.pressed_through on the members pressed on a face whose bound reaches h_t.

    Return ``(row, message)`` of the first member it refuses, or None.
    """
    n = s.x.size
    f = [np.broadcast_to(v, (n,)) for v in ax[:6]]
    amp = Fast(f[4], f[5], *osc[0], ARRAY).amp       # |e| <= amp: a bound on x over [0, T]
    top = f[0] + np.maximum(f[1], 0.0) * T + np.maximum(f[2], 0.0) * T * T + abs(f[3]) * amp
    for i in np.nonzero((s.loc == L2) & s.ax_on & (top >= p.x0 + p.h_t))[0]:
        e0, ed0 = float(f[4][i]), float(f[5][i])
        try:
            ax_i = Channel(*(float(v[i]) for v in f[:4]), Fast(e0, ed0, *osc[0]))
            pressed_through(ha.State(*(v[i] for v in s)), ax_i, None, T[i], p, math.inf)
        except ZenoError as e:
            return i, str(e)
    return None


def _channels_at(ax, rel, osc, t):
    """``(x, v, xi, dw)`` of each member at its own time t [s] (automaton.channels)."""
    fast = Fast(ax.e0, ax.ed0, *osc[0], ARRAY)     # face friction rides on the axial transient
    x, v = Channel(ax.p0, ax.p1, ax.p2, ax.kappa, fast).at(t)
    xi, dw = Channel(rel.p0, rel.p1, rel.p2, rel.kappa_ax, fast).at(t)
    e, ed = Fast(rel.f0, rel.fd0, *osc[1], ARRAY).at(t)   # flank friction rides on the flank's
    kx, kr = ax.kappa_fl, rel.kappa_fl
    return x + kx * e, v + kx * ed, xi + kr * e, dw + kr * ed
