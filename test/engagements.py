"""
Random engagements for the property tests: wide parameter ranges and knife-edges.

Each draw is a :class:`Draw`: parameters plus the inputs held over 1 ms ticks.  Knife-edges
are drawn on purpose: zero damping, starts on the back stop moving into it, arrivals at x0
and at x0 + h_t exactly on a tick, and angles that meet a tooth corner exactly.  Half the
draws have flank friction (``mu_flank`` in 0..0.3), from a stream of their own, so the
other values are those drawn before flank friction was modelled.
"""
import math
from typing import NamedTuple

from conftest import case_params
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core.params import RPM
import numpy as np

TICK = 1e-3
KINDS = ('random', 'zero_damping', 'on_back_stop', 'x0_on_tick', 'xf_on_tick', 'corner',
         'torque')


class Draw(NamedTuple):
    """One engagement: its parameters, the kind of knife-edge, and the held inputs."""

    p: object
    kind: str
    u: ha.Inputs
    ticks: int


def _log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def draw(rng, kind=None, rng_flank=None):
    """Draw one engagement (``kind`` from KINDS, or at random; ``mu_flank`` by rng_flank)."""
    kind = kind or KINDS[rng.integers(len(KINDS))]
    base = case_params(('case1', 'case2', 'case3')[rng.integers(3)])
    k = _log_uniform(rng, 1e7, 1e10)
    m = float(rng.uniform(1.0, 10.0))
    over = {'k': k, 'm': m, 'd': _log_uniform(rng, 0.05, 3.0) * 2.0 * math.sqrt(k * m),
            'k_t': _log_uniform(rng, 1e5, 1e8), 'mu': float(rng.uniform(0.0, 0.3)),
            'dw0': float(rng.uniform(-600.0, 600.0)) * RPM,
            'xi0': float(rng.uniform(0.0, base.phi)), 'v_s0': float(rng.uniform(-0.5, 1.5)),
            'x_s_i': base.x0 - float(rng.uniform(1e-6, 2e-3))}
    J_red = base.J_red
    over['d_t'] = _log_uniform(rng, 0.05, 3.0) * 2.0 * math.sqrt(over['k_t'] * J_red)
    F = float(rng.uniform(-100.0, 600.0))
    T_s = T_g = 0.0
    if kind == 'zero_damping':
        which = rng.integers(3)
        over['d'] = 0.0 if which != 1 else over['d']
        over['d_t'] = 0.0 if which != 0 else over['d_t']
    elif kind == 'on_back_stop':
        over['x_s_i'] = base.x0 - float(rng.uniform(1e-4, 2e-3))
        over['v_s0'] = -float(rng.uniform(0.0, 1.0)) if rng.random() < 0.5 else 0.0
        F = -float(rng.uniform(1.0, 300.0)) if over['v_s0'] == 0.0 else F
    elif kind in ('x0_on_tick', 'xf_on_tick'):
        # round numbers: the sleeve reaches x0 (or x0 + h_t) at exactly n ticks
        n = int(rng.integers(2, 30))
        t = n * TICK
        F = float(rng.choice([50.0, 100.0, 150.0, 300.0]))
        v0 = float(rng.choice([0.0, 0.25, 0.5, 1.0]))
        target = base.x0 if kind == 'x0_on_tick' else base.x0 + base.h_t
        gap = v0 * t + 0.5 * F / m * t * t
        if kind == 'xf_on_tick' and gap < base.h_t + 1e-4:
            gap = base.h_t + 1e-4 + gap
        over['x_s_i'] = target - gap
        over['v_s0'] = v0
        over['mu'] = 0.0 if rng.random() < 0.5 else over['mu']
    elif kind == 'corner':
        # xi'+ reaches a tooth corner (Phi_b or 0) exactly when the sleeve reaches x0
        F = float(rng.uniform(50.0, 400.0))
        over['v_s0'] = 0.0
        gap = base.x0 - over['x_s_i']
        t_arr = math.sqrt(2.0 * gap * m / F)
        corner = base.Phi_b if rng.random() < 0.5 else 0.0
        over['xi0'] = (corner - over['dw0'] * t_arr) % base.phi
    elif kind == 'torque':
        T_s = float(rng.uniform(-200.0, 200.0))
        T_g = float(rng.uniform(-50.0, 50.0))
    if rng_flank is not None and rng_flank.random() < 0.5:
        over['mu_flank'] = float(rng_flank.uniform(0.0, 0.3))
    p = base.replace(**over)
    return Draw(p, kind, ha.inputs(p, F, T_s, T_g), 40)


def draws(seed, n):
    """``n`` engagements from a fixed seed, every kind of knife-edge among them."""
    rng, rng_flank = np.random.default_rng(seed), np.random.default_rng(seed + 1_000_000)
    return [draw(rng, KINDS[i % len(KINDS)] if i < 3 * len(KINDS) else None, rng_flank)
            for i in range(n)]
