"""
``dogclutch sweep``: engagement statistics over a grid of mismatch speed and force.

At each grid point K engagements are simulated to their outcome with the initial relative
angle stratified over one pitch (``xi0_j = (j + 1/2) phi / K``: reproducible, no seed).
The engagements, in grid order, are split into chunks; a chunk is one batch of
:mod:`dogclutch_ros.core.batch` (or, with ``engine='scalar'``, a loop over
:class:`Simulator`), run on local processes or a Dask cluster.
"""
import csv
import math
import os
import statistics
import sys
import time

import numpy as np

from .core import batch
from .core.control import arrival, free_window
from .core.params import check_value, ParameterError, RPM
from .core.simulator import OUTCOMES, Simulator

ENGINES = ('batch', 'scalar')

FIELDS = ('dw_rpm', 'F_act', 'samples', 'p_engaged_free', 'p_engaged', 'p_blocked',
          't_engage_median', 't_engage_p90', 'face_impacts_mean', 'side_impacts_mean',
          'p_free_analytic', 'p_boka')


def grid(text, name):
    """Parse ``A:B:N`` (or a single value) into a list of N evenly spaced values."""
    try:
        parts = [float(v) for v in text.split(':')]
        if len(parts) == 1:
            return parts
        a, b, n = parts
        if n != int(n) or n < 1:
            raise ValueError
    except ValueError:
        raise ParameterError(f'{name} {text!r} must be A:B:N (N a whole number >= 1) '
                             'or a single value') from None
    n = int(n)
    return [a] if n == 1 else [a + (b - a) * i / (n - 1) for i in range(n)]


def engagement(p):
    """Simulate one constant-force engagement: (outcome, face, side, t_engaged or None)."""
    sim = Simulator(p)
    sim.run(p.t_end)
    out = sim.outcome()
    return out, sim.tally.face_impacts, sim.tally.side_impacts, \
        sim.state.t if out == OUTCOMES[0] else None


def run_chunk(p, items, K, engine='batch'):
    """
    Engagements ``items`` = [(dw_rpm, F, j), ...], j of K (picklable unit of work).

    Returns rows ``(dw_rpm, F, outcome, face_impacts, side_impacts, t_engaged or None)``.
    """
    dw, F, j = (np.array(v, dtype=float) for v in zip(*items))
    xi0 = (j + 0.5) * p.phi / K
    if engine == 'scalar':
        return [(d, f) + engagement(p.replace(dw0=d * RPM, F_act=f, xi0=x))
                for d, f, x in zip(dw.tolist(), F.tolist(), xi0.tolist())]
    r = batch.run(p, xi0, dw * RPM, F)
    return [(d, f, OUTCOMES[o], int(nf), int(ns), float(t) if o == 0 else None)
            for d, f, o, nf, ns, t in zip(dw.tolist(), F.tolist(), r.outcome, r.face_impacts,
                                          r.side_impacts, r.t)]


def p_free_analytic(p, dw, F):
    """Probability of passing x0 without a face impact, Eq. 12-13 with the real speed."""
    if F <= 0.0:
        return 0.0
    lo, hi = free_window(dw, arrival(F, p.m, p.x0 - p.x_s_i, p.x_fed)[2], p.Phi_b)
    return max(0.0, hi - lo) / p.phi


def p_boka(p, dw, F):
    """Bóka's engagement probability (phi_ff + Phi_b) / phi, capped at 1 (Fig. 11)."""
    alpha = p.mu * p.r * F / p.J_red          # face friction deceleration of dw [rad/s^2]
    phi_ff = dw * dw / (2.0 * alpha) if alpha > 0.0 else math.inf
    return min(1.0, (phi_ff + p.Phi_b) / p.phi)


def aggregate(p, dw_rpm, F, rows):
    """Statistics of one grid point from its engagement rows."""
    n = len(rows)
    t = sorted(r[5] for r in rows if r[5] is not None)
    return {
        'dw_rpm': dw_rpm, 'F_act': F, 'samples': n,
        'p_engaged_free': sum(r[2] == 'engaged' and r[3] == 0 for r in rows) / n,
        'p_engaged': sum(r[2] == 'engaged' for r in rows) / n,
        'p_blocked': sum(r[2] == 'blocked' for r in rows) / n,
        't_engage_median': statistics.median(t) if t else None,
        't_engage_p90': t[min(len(t) - 1, int(0.9 * len(t)))] if t else None,
        'face_impacts_mean': sum(r[3] for r in rows) / n,
        'side_impacts_mean': sum(r[4] for r in rows) / n,
        'p_free_analytic': p_free_analytic(p, dw_rpm * RPM, F),
        'p_boka': p_boka(p, dw_rpm * RPM, F),
    }


def chunks(dws, Fs, K, size):
    """Split the grid's engagements (dw, F, j), in grid order, into lists of ``size``."""
    items = [(dw, F, j) for dw in dws for F in Fs for j in range(K)]
    return [items[i:i + size] for i in range(0, len(items), size)]


def _progress(done, prev, total, t0, stream=sys.stderr, label='sweep', unit='engagements'):
    """Draw the bar; off a terminal only when a tenth more is done (logs stay short)."""
    tty = stream.isatty()
    if not tty and done < total and 10 * done // total == 10 * prev // total:
        return
    rate = done / max(1e-9, time.monotonic() - t0)
    bar = '#' * int(30 * done / total)
    start, end = ('\r', '\n' if done == total else ' ') if tty else ('', '\n')
    stream.write(f'{start}{label} [{bar:<30}] {done}/{total} {unit}, {rate:,.0f}/s{end}')
    stream.flush()


def run(p, dws, Fs, K, workers=None, scheduler=None, progress=True, chunk=None,
        engine='batch'):
    """
    Run the sweep; return the list of per-point result dicts (grid order).

    ``chunk``: engagements per unit of work (default: a quarter of each worker's share, at
    most 16384: a batch runs faster the wider it is, and the progress bar still moves).
    """
    if engine not in ENGINES:
        raise ParameterError(f'engine {engine!r} must be one of {", ".join(ENGINES)}')
    for dw in dws:                   # the batch takes them as they are: check them here
        check_value('dw0_rpm', dw)
    for F in Fs:
        check_value('F_act', F)
    total = len(dws) * len(Fs) * K
    size = chunk or max(1, min(16384, -(-total // (4 * (workers or os.cpu_count() or 1)))))
    tasks = chunks(dws, Fs, K, size)
    by_point, done, t0 = {}, 0, time.monotonic()
    for rows in _execute(p, K, tasks, workers, scheduler, engine):
        for r in rows:
            by_point.setdefault((r[0], r[1]), []).append(r)
        done += len(rows)
        if progress:
            _progress(done, done - len(rows), total, t0)
    return [aggregate(p, dw, F, by_point[(dw, F)]) for dw in dws for F in Fs]


def _execute(p, K, tasks, workers, scheduler, engine):
    if scheduler is not None:
        from dask.distributed import as_completed, Client
        client = scheduler if not isinstance(scheduler, str) else Client(scheduler)
        futs = [client.submit(run_chunk, p, items, K, engine, pure=False) for items in tasks]
        for fut in as_completed(futs):
            yield fut.result()
        return
    if workers == 1:
        for items in tasks:
            yield run_chunk(p, items, K, engine)
        return
    from concurrent.futures import as_completed, ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = [ex.submit(run_chunk, p, items, K, engine) for items in tasks]
        for fut in as_completed(futs):
            yield fut.result()


def write_csv(path, results):
    """Write one row per grid point (FIELDS)."""
    with open(path, 'w', newline='', encoding='utf-8') as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(results)


def write_plots(out, results, dws, Fs):
    """Probability vs mismatch speed (per force), and heat maps when both vary."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for F in Fs:
        rs = [r for r in results if r['F_act'] == F]
        x = [r['dw_rpm'] for r in rs]
        ax.plot(x, [r['p_engaged_free'] for r in rs], 'o-', label=f'simulated, no face impact, '
                f'{F:g} N')
        ax.plot(x, [r['p_free_analytic'] for r in rs], '--', label=f'Eq. 12-13, {F:g} N')
        ax.plot(x, [r['p_engaged'] for r in rs], 's:', label=f'simulated, engaged, {F:g} N')
        ax.plot(x, [r['p_boka'] for r in rs], '-.', label=f'Boka (phi_ff + Phi_b) / phi, {F:g} N')
    ax.set_xlabel('mismatch speed dw0 [rpm]')
    ax.set_ylabel('probability')
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    fig.tight_layout()
    paths.append(os.path.join(out, 'probability.png'))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    if len(dws) > 1 and len(Fs) > 1:
        import numpy as np
        for key in ('p_engaged_free', 'p_engaged'):
            z = np.array([[next(r[key] for r in results if r['dw_rpm'] == dw and r['F_act'] == F)
                           for dw in dws] for F in Fs])
            fig, ax = plt.subplots(figsize=(7, 4.5))
            im = ax.pcolormesh(dws, Fs, z, vmin=0, vmax=1, shading='nearest')
            fig.colorbar(im, label=key)
            ax.set_xlabel('mismatch speed dw0 [rpm]')
            ax.set_ylabel('actuator force [N]')
            fig.tight_layout()
            paths.append(os.path.join(out, f'heatmap_{key}.png'))
            fig.savefig(paths[-1], dpi=110)
            plt.close(fig)
    return paths
