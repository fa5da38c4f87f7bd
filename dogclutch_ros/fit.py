"""
``dogclutch fit``: identify model parameters from rig bags (joint_states + commands only).

Each bag's recorded inputs (the force, and the shaft torques: on a sim_node bag what its
plant held, ``applied_inputs``; on a rig's the ``joint_commands``; ``--torques``, see
:mod:`.rig`) are replayed through the exact model (:class:`Simulator`, tick by tick at the
bag's sample times); the model is sampled at those times and both are reduced to the same
contact features (:mod:`dogclutch_ros.features`).  ``least_squares`` fits the free
parameters with two nuisances per bag: the initial relative angle ``xi0``, unknown on a
rig, and the mismatch ``dw0``, measured from the speeds before the first contact but not
well enough for the timing of a long face contact.  A robust round (soft-L1) is followed by
plain least squares to the minimum.  Residuals are feature differences over each
feature's standard deviation (from the bag's own noise), matched by order; an episode the
model misses, or one it has too many, costs a fixed penalty.  Intervals come from a
central-difference Jacobian at the result: ``max(1, s^2) (J^T J)^-1`` with ``s^2`` the
residual variance; directions with (near-)zero singular values of the column-scaled
Jacobian are reported as not identifiable.
"""
from dataclasses import dataclass
import json
import math
import os
import sys
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from . import features as fe
from . import rig
from .core import automaton as ha
from .core.params import DEG, ParameterError, RPM, SPEC, to_values
from .core.simulator import Simulator, ZenoError
from .report import naming, save_figure

PENALTY = 10.0          # residual of a feature the model does not produce (in sigmas)
Z95 = 1.959964          # two-sided 95 % normal quantile
SINGULAR = 1e-6         # singular value / largest below this: a direction the data lack
# mu_flank where the core has flank friction (docs/model.md, decision 8)
FITTABLE = tuple(n for n in ('k', 'd', 'mu', 'mu_flank', 'd_t', 'k_t', 'J_s', 'J_g', 'm')
                 if n in SPEC)
POLISH_ROUNDS = 3       # plain least-squares rounds after the robust one, at most
AX_JUMPS = slice(3, 5)  # the shaft-speed jumps among fe.AX_COLS
JAC_STEP = 1e-3         # the intervals' Jacobian steps, in x_scale units (1e-4 relative)
RETRY_S2 = 3.0          # residual variance above which the fit starts again, horizon growing
CONTINUATION = (1 / 3, 2 / 3)
SPAN = 100.0            # a fit searches start / SPAN .. start * SPAN, within the table's range


@dataclass
class Bag:
    """One bag prepared for the fit: its samples, noise, features and measured start."""

    rec: rig.Record
    samples: fe.Samples
    noise: fe.Noise
    feat: fe.Features
    omega_s0: float
    dw0: float


def torques(rec, p):
    """Shaft torques ``(T_s, T_g)`` [N m] per tick of a record: recorded, else ``p``'s."""
    n = len(rec.t)
    out = []
    for rec_T, T in ((rec.T_s, p.T_s), (rec.T_g, p.T_g)):
        T = np.full(n, T) if rec_T is None else np.where(np.isnan(rec_T), T, rec_T)
        out.append(T)
    return tuple(out)


def prepare(path, p, torque_source='auto'):
    """Load a bag and extract its features (BagError for bags a fit cannot use)."""
    rec = rig.load(path, torque_source)
    T_s, T_g = torques(rec, p)
    s = fe.Samples(rec.t, rec.x, rec.v, rec.w_s, rec.w_g, rec.th_g - rec.th_s, rec.F, T_s, T_g)
    noise = fe.estimate_noise(s, p)
    w_s0, dw0 = fe.initial_speeds(s, p, noise)
    return Bag(rec, s, noise, fe.extract(s, p, noise), w_s0, dw0)


def simulate(p, bag):
    """Sample the model at the bag's times under its recorded inputs: :class:`Samples`."""
    sim = Simulator(p)
    s_in = bag.samples
    n = len(bag.rec.t)
    out = np.empty((6, n))
    for i, (t, F, T_s, T_g) in enumerate(zip(bag.rec.t, bag.rec.F, s_in.T_s, s_in.T_g)):
        sim.advance(max(0.0, t - sim.state.t), F, T_s=T_s, T_g=T_g)
        s = sim.state
        th_s, w_s, th_g, w_g = ha.sleeve_gear(s, p)
        out[:, i] = (s.x, s.v, w_s, w_g, th_g - th_s, 0.0)
    return fe.Samples(bag.rec.t, out[0], out[1], out[2], out[3], out[4], bag.rec.F,
                      s_in.T_s, s_in.T_g)


def _pairs(data, model, sig):
    """Residual rows of matched episodes (data order; missing or NaN-mismatched: PENALTY)."""
    out = np.full(data.shape, PENALTY)
    k = min(len(data), len(model))
    d, m = data[:k], model[:k]
    r = (m - d) / sig[:k]
    both_nan = np.isnan(d) & np.isnan(m)
    r = np.where(both_nan, 0.0, np.where(np.isnan(r), PENALTY, r))
    out[:k] = r
    return out


def residuals(data, model):
    """Residual vector of one bag (fixed length: the data's features, then 2 counts)."""
    ra = _pairs(data.ax, model.ax, data.ax_sig)
    ra[data.ax_shared, AX_JUMPS] = 0.0          # that jump is a flank episode's feature
    rr = _pairs(data.rot, model.rot, data.rot_sig)
    if np.isnan(data.t_engage) and np.isnan(model.t_engage):
        re = 0.0
    elif np.isnan(data.t_engage) or np.isnan(model.t_engage):
        re = PENALTY
    else:
        re = (model.t_engage - data.t_engage) / data.t_engage_sig
    extra = (PENALTY * max(0, len(model.ax) - len(data.ax)),
             PENALTY * max(0, len(model.rot) - len(data.rot)))
    return np.concatenate((ra.ravel(), rr.ravel(), [re], extra))


def _kinds(data):
    """Per residual of :func:`residuals`: 'ax:<col>', 'rot:<col>', 't_engage', 'count'."""
    return ([f'ax:{c}' for _ in range(len(data.ax)) for c in fe.AX_COLS] +
            [f'rot:{c}' for _ in range(len(data.rot)) for c in fe.ROT_COLS] +
            ['t_engage', 'count', 'count'])


@dataclass(frozen=True)
class Free:
    """A fitted parameter: name, log-transformed or not, bounds and step scale in u."""

    name: str
    log: bool
    lo: float
    hi: float
    scale: float

    def to_u(self, v):
        return math.log(v) if self.log else v

    def from_u(self, u):
        return math.exp(u) if self.log else u


def free_params(names, p0):
    """Return the :class:`Free` list of ``--free`` names; bounds from the parameter table."""
    out = []
    for n in names:
        if n not in FITTABLE:
            raise ParameterError(f"--free: '{n}' cannot be fitted (fittable: "
                                 f"{', '.join(FITTABLE)})")
        spec = SPEC[n]
        lo = spec.lo if spec.lo is not None else -math.inf
        hi = spec.hi if spec.hi is not None else math.inf
        # a scale bounded away from 0 (k, J_s, ...) is fitted in log; a closed bound at 0
        # (d, d_t, mu: 0 is allowed) stays linear
        log = lo > 0.0 or (spec.lo_open and lo == 0.0)
        v = getattr(p0, n)
        if log:
            lo, hi = math.log(v / SPAN), min(math.log(v * SPAN), math.log(hi))
            out.append(Free(n, True, lo, hi, 0.1))
        else:
            top = abs(v) * SPAN if v else 1.0
            out.append(Free(n, False, max(lo, -top), min(hi, top), 0.1 * abs(v) if v else 0.1))
    return out


class Problem:
    """The least-squares problem over all bags: u = (free params, (xi0, dw0) per bag)."""

    def __init__(self, p0, free, bags):
        self.p0, self.free, self.bags = p0, free, bags
        self.kinds = [_kinds(b.feat) for b in bags]
        self.sizes = [len(k) for k in self.kinds]
        # per residual row: the time of its data episode (t_engage and counts: never early)
        self.row_t = [np.concatenate((np.repeat(b.feat.ax_at, len(fe.AX_COLS)),
                                      np.repeat(b.feat.rot_at, len(fe.ROT_COLS)),
                                      [math.inf] * 3)) for b in bags]
        self.horizon = None          # per bag: rows after it are left out (continuation)
        self.nfev = 0
        self.progress = None

    def params(self, u, i):
        """Params of bag i at u (measured start speeds, xi0 = its nuisance)."""
        si = {f.name: f.from_u(x) for f, x in zip(self.free, u)}
        b = self.bags[i]
        j = len(self.free) + 2 * i
        si.update(xi0=u[j], dw0=u[j + 1], omega_s0=b.omega_s0)
        return self.p0.replace(**si)

    def bag_residuals(self, u, i):
        b = self.bags[i]
        try:
            model = fe.extract(simulate(self.params(u, i), b), self.p0, b.noise)
        except (ZenoError, ParameterError, ValueError, FloatingPointError):
            r = np.full(self.sizes[i], PENALTY)
        else:
            r = residuals(b.feat, model)
        if self.horizon is not None:
            r = np.where(self.row_t[i] <= self.horizon[i], r, 0.0)
        return r

    def horizons(self, frac):
        """Per bag: the time of its episode at ``frac`` of its episodes (at least two)."""
        out = []
        for t in self.row_t:
            t = np.unique(t[np.isfinite(t)])
            out.append(t[min(len(t) - 1, max(1, int(math.ceil(frac * len(t))) - 1))]
                       if len(t) else math.inf)
        return out

    def __call__(self, u):
        self.nfev += 1
        if self.progress:
            self.progress(self.nfev)
        return np.concatenate([self.bag_residuals(u, i) for i in range(len(self.bags))])

    def sparsity(self):
        nf, nb = len(self.free), len(self.bags)
        S = lil_matrix((sum(self.sizes), nf + 2 * nb), dtype=int)
        r = 0
        for i, m in enumerate(self.sizes):
            S[r:r + m, :nf] = 1
            S[r:r + m, nf + 2 * i:nf + 2 * i + 2] = 1
            r += m
        return S


def _progress_bar(total, t0, stream=sys.stderr):
    """
    One bar for the fit's model evaluations (like sweep's: a line per tenth off a tty).

    ``total`` is the budget; a fit that converges sooner ends the bar at its own count
    (``tick(n, done=True)``), not by jumping to the budget it did not run.
    """
    from .sweep import _progress
    state = {'prev': 0}

    def tick(n, done=False):
        n = min(n, total)
        _progress(n, state['prev'], n if done else total, t0, stream, label='fit',
                  unit='model runs')
        state['prev'] = n
    return tick


def xi0_start(prob, u, i, grid):
    """Return the best of ``grid`` initial angles over one pitch for bag i (others held)."""
    j = len(prob.free) + 2 * i
    best, cost = u[j], math.inf
    for xi in (np.arange(grid) + 0.5) * prob.p0.phi / grid:
        v = u.copy()
        v[j] = xi
        c = float(np.sum(np.minimum(np.abs(prob.bag_residuals(v, i)), 3 * PENALTY)))
        if c < cost:
            best, cost = xi, c
    return best


def _solve(prob, u, lo, hi, xs, opts):
    """
    ``least_squares`` from ``u`` in offsets from it in units of ``xs`` (about 10 % of each).

    trf's first trust region is as large as the start: in absolute coordinates that is
    log k = 22 or dw0 = 52 rad/s, and its first step threw J_s down by a factor of 13
    (case 3). From offsets it is one unit of ``xs``, and a relative ``diff_step`` of the
    offsets is that fraction of each unit.  The result's ``x`` and ``jac`` are in u.
    """
    res = least_squares(lambda z: prob(u + xs * z), np.zeros_like(u),
                        bounds=((lo - u) / xs, (hi - u) / xs), **opts)
    res.x = u + xs * res.x
    J = res.jac.toarray() if hasattr(res.jac, 'toarray') else np.asarray(res.jac)
    res.jac = J / xs
    return res


def _minimise(prob, u, lo, hi, xs, opts):
    """Run a robust round from ``u``, then plain least squares to the minimum."""
    # robust first (a start far off mismatches episodes: penalties the soft loss caps) ...
    res = _solve(prob, u, lo, hi, xs, opts)
    # ... then plain least squares to the minimum: the robust round stops on xtol where its
    # trust region collapses, often well before it (d_t 0.4 % off in case 2, 3 sigma), and
    # an interval is only worth something around the minimum itself
    polish = dict(opts, loss='linear', ftol=1e-10, xtol=1e-10, gtol=1e-10)
    res.cost = 0.5 * float(np.sum(res.fun ** 2))
    for _ in range(POLISH_ROUNDS):
        before = res.cost
        nxt = _solve(prob, res.x, lo, hi, xs, polish)
        if nxt.cost > before:
            break
        res = nxt
        if nxt.status > 0 or nxt.cost > before * (1.0 - 1e-6):    # converged
            break
    return res


def _variance(r, n):
    """Residual variance over the rows that carry something (see :func:`report`)."""
    return float(np.sum(r ** 2)) / max(1, int(np.count_nonzero(r)) - n)


def fit(p0, free_names, paths, xi0_grid=48, max_nfev=20, progress=True, torque_source='auto'):
    """Run the fit; return the result dict (what fit.json holds)."""
    t_start = time.monotonic()
    free = free_params(free_names, p0)
    bags = [prepare(path, p0, torque_source) for path in paths]
    prob = Problem(p0, free, bags)
    nf = len(free)
    u = np.array([f.to_u(getattr(p0, f.name)) for f in free] +
                 [q for b in bags for q in (p0.xi0, b.dw0)])
    lo = np.array([f.lo for f in free] + [-math.inf] * 2 * len(bags))
    hi = np.array([f.hi for f in free] + [math.inf] * 2 * len(bags))
    # each least_squares round is at most max_nfev iterations of (nf + 3) model runs
    budget = len(bags) * (xi0_grid + (1 + POLISH_ROUNDS) * max_nfev * (nf + 3) +
                          2 * (nf + 2) + 5)
    if progress:
        prob.progress = _progress_bar(budget, time.monotonic())
    for i in range(len(bags)):
        if xi0_grid:
            u[nf + 2 * i] = xi0_start(prob, u, i, xi0_grid)
    xs = np.array([f.scale for f in free] + [0.1 * DEG, 1e-2] * len(bags))
    opts = {'loss': 'soft_l1', 'f_scale': 3.0,
            'jac_sparsity': prob.sparsity(), 'diff_step': 1e-5, 'max_nfev': max_nfev,
            'method': 'trf', 'ftol': 1e-5, 'xtol': 1e-5}
    res = _minimise(prob, u, lo, hi, xs, opts)
    if _variance(res.fun, nf + 2 * len(bags)) > RETRY_S2:
        # a misfit (the sigmas are the bag's own noise): a local minimum where later
        # episodes, whose timing compounds every earlier error, were matched first. Again
        # from the start, growing the horizon: the first third of each bag's episodes,
        # two thirds, then all (case 2, seed 18: cost 203 -> 4.8)
        v = u
        for frac in CONTINUATION:
            prob.horizon = prob.horizons(frac)
            v = _solve(prob, v, lo, hi, xs, opts).x
        prob.horizon = None
        alt = _minimise(prob, v, lo, hi, xs, opts)
        if alt.cost < res.cost:
            res = alt
    res.fun = prob(res.x)
    res.jac = jacobian(prob, res.x, xs * JAC_STEP)
    if progress:
        prob.progress(prob.nfev, done=True)
    return report(prob, res, time.monotonic() - t_start)


def jacobian(prob, u, h):
    """
    Central-difference Jacobian of the residuals at ``u`` with steps ``h``, bag by bag.

    least_squares returns the Jacobian of its last accepted iterate, which is not its
    final x when it stops on xtol (case 3: a column 30 times too large), and under a robust
    loss a modified one; the intervals need the plain Jacobian at the reported point.
    """
    nf = len(prob.free)
    J = np.zeros((sum(prob.sizes), len(u)))
    row = 0
    for i, m in enumerate(prob.sizes):
        for j in list(range(nf)) + [nf + 2 * i, nf + 2 * i + 1]:
            up, dn = u.copy(), u.copy()
            up[j] += h[j]
            dn[j] -= h[j]
            J[row:row + m, j] = (prob.bag_residuals(up, i) - prob.bag_residuals(dn, i)) / \
                (2.0 * h[j])
        row += m
    return J


def report(prob, res, wall):
    """Return the result dict: values, 95 % intervals, identifiability, residuals."""
    free, nf = prob.free, len(prob.free)
    J, r = res.jac, res.fun
    m, n = J.shape
    # residual variance over the rows that carry something (not the zeros of episodes
    # both sides lack, nor the jumps counted as flank features)
    m_eff = int(np.count_nonzero(np.any(J != 0, axis=1) | (r != 0)))
    s2 = float(np.sum(r ** 2)) / max(1, m_eff - n)
    # the sigmas come from the bag's own noise, so (J^T J)^-1 is the covariance itself; a
    # residual variance above 1 (misfit, sigmas too small) widens it, one below 1 does not
    # narrow it: with a few residuals per bag it is below 1 by chance (case 3: 0.3 on 6
    # degrees of freedom made k's interval half as wide as its scatter)
    inflate = max(1.0, s2)
    norms = np.linalg.norm(J, axis=0)
    ok = norms > 0
    Jn = J[:, ok] / norms[ok]
    U, S, Vt = np.linalg.svd(Jn, full_matrices=False)
    keep = S > SINGULAR * S[0] if len(S) else S > 0
    cov = np.full((n, n), np.inf)
    Vk = Vt[keep].T / S[keep]
    cov_ok = (Vk @ Vk.T) * inflate / np.outer(norms[ok], norms[ok])
    cov[np.ix_(ok, ok)] = cov_ok
    null = np.zeros(n)
    null[ok] = np.max(np.abs(Vt[~keep]), axis=0) if (~keep).any() else 0.0
    null[~ok] = 1.0
    params = {}
    for j, f in enumerate(free):
        u, sd = res.x[j], math.sqrt(cov[j, j]) if np.isfinite(cov[j, j]) else math.inf
        val = f.from_u(u)
        rel = sd if f.log else sd / max(abs(val), 1e-300)
        why = None
        if null[j] > 0.1:
            why = 'no influence on the features' if not ok[j] else \
                'in a singular direction of the Jacobian'
        elif rel > 1.0:
            why = f'relative standard error {rel:.2g}'
        spec = SPEC[f.name]
        if why:
            lo95, hi95 = (spec.lo if spec.lo is not None else -math.inf,
                          spec.hi if spec.hi is not None else math.inf)
        else:
            lo95, hi95 = f.from_u(u - Z95 * sd), f.from_u(u + Z95 * sd)
            # within the table's range (a linear d's interval would reach below 0)
            lo95 = max(lo95, spec.lo) if spec.lo is not None else lo95
            hi95 = min(hi95, spec.hi) if spec.hi is not None else hi95
        params[f.name] = {'value': val, 'start': getattr(prob.p0, f.name), 'unit': spec.unit,
                          'std': sd * (val if f.log else 1.0), 'ci95': [lo95, hi95],
                          'identifiable': why is None, 'reason': why}
    bags = []
    off = 0
    for i, b in enumerate(prob.bags):
        k = prob.sizes[i]
        ri = r[off:off + k]
        off += k
        j = nf + 2 * i
        sd = np.sqrt(np.diag(cov)[j:j + 2])
        bags.append({'bag': b.rec.name, 'xi0_deg': float(res.x[j]) / DEG,
                     'xi0_std_deg': float(sd[0]) / DEG if np.isfinite(sd[0]) else None,
                     'dw0_rpm': float(res.x[j + 1]) / RPM,
                     'dw0_std_rpm': float(sd[1]) / RPM if np.isfinite(sd[1]) else None,
                     'dw0_measured_rpm': b.dw0 / RPM, 'omega_s0_rpm': b.omega_s0 / RPM,
                     'torques': b.rec.torques,
                     'axial_episodes': len(b.feat.ax),
                     'flank_episodes': len(b.feat.rot),
                     'noise': {'x_m': b.noise.x, 'v_m_s': b.noise.v, 'xi_rad': b.noise.xi,
                               'w_rad_s': b.noise.w},
                     'residuals': [{'kind': kd, 'r': float(x)}
                                   for kd, x in zip(prob.kinds[i], ri)],
                     'report_only_topics': b.rec.extra})
    return {'free': params, 'bags': bags, 'cost': float(res.cost), 'residual_variance': s2,
            'residuals': m, 'unknowns': n, 'singular_values': [float(x) for x in S],
            'model_runs': prob.nfev, 'status': res.message, 'wall_s': wall,
            'params_si': {f.name: params[f.name]['value'] for f in free}}


def write_params(path, p0, result):
    """Write a config/*.yaml-style parameter file of the fitted values (sim_node, simulate)."""
    vals = to_values(p0.replace(**result['params_si']))
    if result['bags']:
        vals['xi0_deg'] = result['bags'][0]['xi0_deg']
        vals['dw0_rpm'] = result['bags'][0]['dw0_rpm']
        vals['omega_s0_rpm'] = result['bags'][0]['omega_s0_rpm']
    lines = ['# Fitted by `dogclutch fit` (initial conditions of the first bag).',
             '# Free: ' + ', '.join(f'{n} = {v["value"]:.6g} [{v["ci95"][0]:.4g}, '
                                    f'{v["ci95"][1]:.4g}]'
                                    for n, v in result['free'].items()),
             '/**:', '  ros__parameters:']      # config/'s key: any node, any namespace
    for name, v in vals.items():
        v = float(v) if isinstance(v, (np.floating,)) else v
        lines.append(f'    {name}: {json.dumps(v) if not isinstance(v, str) else v}')
    with naming(path), open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines) + '\n')


def write_plot(path, prob_result):
    """Residuals per bag and feature kind (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    bags = prob_result['bags']
    fig, axes = plt.subplots(len(bags), 1, figsize=(8, 1.8 + 1.6 * len(bags)), squeeze=False)
    marks = {'time': 'o', 'speed': 's', 'rotation': '^'}
    for ax, b in zip(axes[:, 0], bags):
        for kind, mk in marks.items():
            pts = [(i, x['r']) for i, x in enumerate(b['residuals'])
                   if fe.KIND.get(x['kind'].split(':')[-1]) == kind]
            if pts:
                i, rr = zip(*pts)
                ax.plot(i, rr, mk, ms=4, label=kind, ls='none')
        ax.axhline(0.0, color='k', lw=0.6)
        for y in (-2, 2):
            ax.axhline(y, color='0.6', lw=0.6, ls='--')
        ax.set_ylabel('residual [sigma]')
        ax.set_title(b['bag'], fontsize=9)
        ax.legend(fontsize=7, loc='upper right')
    axes[-1, 0].set_xlabel('feature (episodes in time order)')
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def human(result):
    """Text table of the fit for people."""
    out = [f'{"param":6s} {"value":>12s} {"95 % interval":>28s}  identifiable']
    for n, v in result['free'].items():
        lo, hi = v['ci95']
        out.append(f'{n:6s} {v["value"]:12.5g} [{lo:12.5g}, {hi:12.5g}]  ' +
                   ('yes' if v['identifiable'] else f'NO ({v["reason"]})'))
    for b in result['bags']:
        out.append(f'  {b["bag"]}: xi0 {b["xi0_deg"]:.3f} deg, dw0 {b["dw0_rpm"]:.2f} rpm, '
                   f'{b["axial_episodes"]} axial and {b["flank_episodes"]} flank episodes')
    out.append(f'  {result["residuals"]} residuals, {result["unknowns"]} unknowns, residual '
               f'variance {result["residual_variance"]:.3g}, {result["model_runs"]} model '
               f'runs in {result["wall_s"]:.1f} s')
    return '\n'.join(out)


def main(args):
    """Run ``dogclutch fit``; return the exit code."""
    from .core.params import defaults, from_values, load_file
    p0 = from_values(load_file(args.params) if args.params else defaults())
    names = [n.strip() for n in args.free.split(',') if n.strip()]
    if not names:
        raise ParameterError('--free names no parameter')
    if args.xi0_grid < 0:
        raise ParameterError(f'--xi0-grid {args.xi0_grid} must be >= 0')
    result = fit(p0, names, args.bags, xi0_grid=args.xi0_grid, progress=not args.quiet,
                 torque_source=args.torques)
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, 'fit.json')
    with naming(path), open(path, 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=1)
    write_params(os.path.join(args.out, 'fitted.yaml'), p0, result)
    write_plot(os.path.join(args.out, 'residuals.png'), result)
    if args.json:
        print(json.dumps(result))
    else:
        print(human(result))
        print(f'  written: {args.out}/fit.json, fitted.yaml, residuals.png')
    return 0
