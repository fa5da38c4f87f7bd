"""
``dogclutch sweep``: engagement statistics over a grid of any model parameters.

Each varied parameter (``--vary NAME=A:B:N``, any number parameter of
:data:`~dogclutch_ros.core.params.SPEC`; ``--dw-rpm`` and ``--force`` are ``dw0_rpm`` and
``F_act``) spans one axis; the grid is their product.  At each grid point K engagements are
simulated to their outcome with the initial relative angle stratified over one pitch
(``xi0_j = (j + 1/2) phi / K``: reproducible, no seed).  The batch engine
(:mod:`dogclutch_ros.core.batch`) takes ``dw0`` and ``F_act`` per engagement and shares the
other parameters per call, so the grid is grouped by the values of the others (``z``,
``Phi_b_deg``, ``T_g``, ...): one Params per group.  A group's engagements, in grid order,
are split into chunks; a chunk is one batch (or, with ``engine='scalar'``, a loop over the
simulator), run on local processes or a Dask cluster.  The shift-quality figures
(:mod:`dogclutch_ros.quality`) of each engagement come from the exact tick-by-tick run of
``dogclutch simulate`` (the batch has no ticks), which then gives the engagement's whole row:
the batch runs a grid without figures; a grid point gives their means.

With a controller ``mode`` other than ``constant`` (``--mode speed_sync``, say) each
engagement is the scalar closed loop of that law (core.control.closed_loop, tick by tick, as
in lockstep): the batch cannot run a law.  Its parameters (core.control.SHIFT_SPECS, e.g.
``sync_dw_rpm``) may be varied too; the table has the same columns.
"""
import csv
import itertools
import math
import os
import statistics
import sys
import time
from typing import NamedTuple

import numpy as np

from . import quality, report
from .core import batch, bevel, taper
from .core.control import (arrival, free_window, plant_of, shift_config, SHIFT_MODES,
                           SHIFT_SPEC, ShiftLaw)
from .core.params import (check_value, from_values, offline_t_end, ParameterError, RPM, SPEC,
                          to_values)
from .core.simulator import OUTCOMES

ENGINES = ('batch', 'scalar')
MODES = ('constant', 'synchronized') + SHIFT_MODES   # the laws a sweep can run (no profile)
PER_ENGAGEMENT = ('dw0_rpm', 'F_act')     # what the batch takes per member

STATS = ('samples', 'p_engaged_free', 'p_engaged', 'p_blocked', 't_engage_median',
         't_engage_p90', 'face_impacts_mean', 'side_impacts_mean', 'bevel_impacts_mean',
         'p_free_analytic', 'p_boka')
FIELDS = ('dw_rpm', 'F_act') + STATS + quality.FIELDS

# The largest sweep run: grid points (each a row of results in memory and of sweep.csv) and
# engagements (points x --samples; 10^7 take about 8 minutes at the batch's 20,000 a second on
# two cores, and much longer on the scalar engine).  Larger ones are refused before any work.
MAX_POINTS = 100_000
MAX_ENGAGEMENTS = 10_000_000
IN_FLIGHT_DASK = 64        # units of work a Dask cluster holds at once (the rest wait here)


class Axis(NamedTuple):
    """One varied parameter: its name in the parameter table and its values (file units)."""

    name: str
    values: tuple


class Engagement(NamedTuple):
    """One engagement of the sweep; ``figures`` (quality.FIELDS) None when not asked for."""

    dw_rpm: float
    F_act: float
    outcome: str
    face_impacts: int
    side_impacts: int
    t_engaged: float
    figures: dict = None
    bevel_impacts: int = 0        # bevel hits (g12, chamfered tips; the batch has flat tips)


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
    if n > MAX_POINTS:                   # before the list is built
        raise ParameterError(f'{name} {text!r}: {n:,} values, more than the {MAX_POINTS:,} '
                             'grid points a sweep runs (sweep.MAX_POINTS)')
    return [a] if n == 1 else [a + (b - a) * i / (n - 1) for i in range(n)]


def axis(name, text, option=None):
    """
    Return the :class:`Axis` of parameter ``name`` over ``text`` (``A:B:N``), checked.

    Every value is checked against the parameter table (range, an integer for ``z``);
    ``option`` names the option in messages (default ``--vary NAME``).
    """
    option = option or f'--vary {name}'
    if name in SHIFT_SPEC:                     # a shift law's (needs a shift --mode)
        values = grid(text, option)
        for v in values:
            try:
                check_value(name, v, SHIFT_SPEC)
            except ParameterError as e:
                raise ParameterError(f'{option}: {e}') from None
        if len(set(values)) < len(values):
            raise ParameterError(f'{option} {text!r} repeats a value')
        return Axis(name, tuple(values))
    spec = SPEC.get(name)
    if spec is None:
        raise ParameterError(f"{option}: unknown parameter '{name}' (known: "
                             f"{', '.join(n for n in SPEC if _numeric(n))}; with a shift "
                             f"--mode also {', '.join(SHIFT_SPEC)})")
    if not _numeric(name):
        raise ParameterError(f"{option}: parameter '{name}' is not a number "
                             f'({spec.range_text}): it cannot be swept')
    if name == 'xi0_deg':
        raise ParameterError(f'{option}: xi0_deg is sampled over one pitch at every grid '
                             'point (--samples)')
    values = grid(text, option)
    for v in values:
        try:
            if name == 't_end':                   # each engagement runs to it
                offline_t_end(v, 't_end')
            check_value(name, v)
        except ParameterError as e:
            raise ParameterError(f'{option}: {e}') from None
    if name == 'z':
        values = [int(v) for v in values]
    if len(set(values)) < len(values):
        raise ParameterError(f'{option} {text!r} repeats a value')
    return Axis(name, tuple(values))


def vary(spec):
    """Parse one ``--vary NAME=A:B:N``."""
    name, eq, text = spec.partition('=')
    if not eq or not name.strip() or not text.strip():
        raise ParameterError(f'--vary {spec!r} must be NAME=A:B:N (a parameter of the file, '
                             'e.g. z=8:16:5)')
    return axis(name.strip(), text.strip())


def _numeric(name):
    d = SPEC[name].default
    return isinstance(d, (int, float)) and not isinstance(d, bool) and not SPEC[name].choices


class Point(NamedTuple):
    """
    A grid point: the varied values (file units), its group's Params, its dw and F.

    ``ctl``: the varied shift-law values of the point, ``((name, value), ...)``.
    """

    values: dict
    p: object
    dw_rpm: float
    F_act: float
    group: tuple
    ctl: tuple = ()


def points(p, axes):
    """
    Return the grid points of ``axes`` over the base Params ``p`` (first axis outermost).

    A point's Params are checked as a whole (e.g. ``Phi_b_deg`` below the pitch of ``z``),
    so a grid that holds a bad combination is refused before any work.
    """
    names = [a.name for a in axes]
    if len(set(names)) < len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise ParameterError(f"parameter '{twice}' is varied twice (--dw-rpm is dw0_rpm, "
                             '--force is F_act)')
    groups, out = {}, []
    for combo in itertools.product(*(a.values for a in axes)):
        values = dict(zip(names, combo))
        shared = tuple((n, v) for n, v in values.items() if n not in PER_ENGAGEMENT)
        model = {n: v for n, v in shared if n not in SHIFT_SPEC}
        if shared not in groups:
            try:
                groups[shared] = from_values({**to_values(p), **model})
            except ParameterError as e:
                raise ParameterError(f"grid point {', '.join(f'{n}={v:g}' for n, v in shared)}"
                                     f': {e}') from None
        out.append(Point(values, groups[shared], values.get('dw0_rpm', p.dw0 / RPM),
                         values.get('F_act', p.F_act), shared,
                         tuple((n, v) for n, v in shared if n in SHIFT_SPEC)))
    return out


def _row(dw_rpm, F, sim, t, figures):
    """Return the :class:`Engagement` of a finished scalar run ``sim`` (engaged at t [s])."""
    out = sim.outcome()
    return Engagement(dw_rpm, F, out, sim.tally.face_impacts, sim.tally.side_impacts,
                      t if out == OUTCOMES[0] else None,
                      {k: sim.figures[k] for k in quality.FIELDS} if figures else None,
                      sim.tally.bevel_impacts)


def engagement(dw_rpm, F, p, figures=True):
    """Simulate one constant-force engagement as ``dogclutch simulate`` does (Engagement)."""
    sim, _, _ = report.simulate(p)
    return _row(dw_rpm, F, sim, sim.state.t, figures)


def law_engagement(dw_rpm, F, p, mode, ctl=(), figures=True):
    """
    Run one engagement of controller ``mode`` in closed loop (``ctl``: shift-law values).

    Returns its :class:`Engagement`; t_engaged is the time of the (last) g10.
    """
    sim = report.simulate_law(p, mode, shift_config(dict(ctl)) if mode in SHIFT_MODES
                              else None)
    t = next((tr.t for tr in reversed(sim.transitions) if tr.guard == 10), None)
    return _row(dw_rpm, F, sim, t, figures)


def run_chunk(p, items, K, engine='batch', figures=True, mode='constant', ctl=()):
    """
    Engagements ``items`` = [(dw_rpm, F, j), ...], j of K (picklable unit of work).

    Returns :class:`Engagement` rows.  With ``figures`` each engagement is run tick by tick
    for its shift-quality figures (the batch runs event to event: it has no ticks), and
    that one run gives its whole row.
    A ``mode`` other than constant runs each as that law's closed loop (``ctl``: its varied
    values), whatever the engine.
    """
    dw, F, j = (np.array(v, dtype=float) for v in zip(*items))
    xi0 = (j + 0.5) * p.phi / K

    def members():                               # each one's Params (20 us each: only if run)
        return [p.replace(dw0=d * RPM, F_act=f, xi0=x)
                for d, f, x in zip(dw.tolist(), F.tolist(), xi0.tolist())]
    if mode != 'constant':
        return [law_engagement(d, f, q, mode, ctl, figures)
                for d, f, q in zip(dw.tolist(), F.tolist(), members())]
    if engine == 'scalar' or figures or p.start_engaged or bevel.chamfered(p) or taper.sides(p):
        # the figures' run is already the member's whole engagement (a batch run beside it
        # only cost time); the batch ends a member at l4, where an engaged start begins (its
        # pull-out is the question), and does not step the bevel contact of chamfered tips
        # (l5) nor a tapered flank's side contact (l6): such a grid runs on the scalar
        # simulator whatever the engine
        return [engagement(d, f, q, figures)
                for d, f, q in zip(dw.tolist(), F.tolist(), members())]
    r = batch.run(p, xi0, dw * RPM, F)
    return [Engagement(d, f, OUTCOMES[o], int(nf), int(ns), float(t) if o == 0 else None)
            for d, f, o, nf, ns, t in zip(dw.tolist(), F.tolist(), r.outcome,
                                          r.face_impacts, r.side_impacts, r.t)]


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


def aggregate(point, rows):
    """Statistics of one grid point from its :class:`Engagement` rows (figures: means)."""
    p, dw_rpm, F = point.p, point.dw_rpm, point.F_act
    n = len(rows)
    t = sorted(r.t_engaged for r in rows if r.t_engaged is not None)
    out = {'dw_rpm': dw_rpm, 'F_act': F}
    out.update((k, v) for k, v in point.values.items() if k not in PER_ENGAGEMENT)
    out.update({
        'samples': n,
        'p_engaged_free': sum(r.outcome == 'engaged' and r.face_impacts == 0 for r in rows) / n,
        'p_engaged': sum(r.outcome == 'engaged' for r in rows) / n,
        'p_blocked': sum(r.outcome == 'blocked' for r in rows) / n,
        't_engage_median': statistics.median(t) if t else None,
        't_engage_p90': t[min(len(t) - 1, int(0.9 * len(t)))] if t else None,
        'face_impacts_mean': sum(r.face_impacts for r in rows) / n,
        'side_impacts_mean': sum(r.side_impacts for r in rows) / n,
        'bevel_impacts_mean': sum(r.bevel_impacts for r in rows) / n,
        'p_free_analytic': p_free_analytic(p, dw_rpm * RPM, F),
        'p_boka': p_boka(p, dw_rpm * RPM, F),
    })
    for k in quality.FIELDS:
        vals = [r.figures[k] for r in rows if r.figures is not None and r.figures[k] is not None]
        out[k] = math.fsum(vals) / len(vals) if vals else None   # exact: in any order
    return out


def line(r, p, mode='constant', names=()):
    """
    Return the printed line of one grid point ``r`` (:func:`aggregate`) of base Params ``p``.

    A constant push shows the simulated probability of engaging without a face impact with
    Eq. 12-13's beside it.  Eq. 12-13 count a flank met before ``x_fed`` is covered as a
    face impact: the printed law's reading.  Under the default (unilateral) law that sleeve
    is in a side contact, and the simulated value is the gap's share of the arrivals
    (``Phi_b / phi`` for flat teeth), so the line says whose prediction Eq. 12-13 is.  An
    engaged start meets no face: neither is shown.  A shift law shows its time to engage.
    """
    varied = ''.join(f'{n} {r[n]:g}  ' for n in names)
    free = f"  without face impact {r['p_engaged_free']:.3f}"
    if mode in SHIFT_MODES:          # Eq. 12-13 is the constant push's: the law's own
        t_med, t_90 = r['t_engage_median'], r['t_engage_p90']
        free += (' (time to engage median —, p90 —)' if t_med is None else
                 f' (time to engage median {t_med:.4f} s, p90 {t_90:.4f} s)')
    elif p.start_engaged:
        free = ''
    else:
        whose = ', for contact printed' if p.unilateral else ''
        free += f" (Eq. 12-13{whose}: {r['p_free_analytic']:.3f})"
    return (f"{varied}dw {r['dw_rpm']:8.2f} rpm  F {r['F_act']:7.1f} N  "
            f"engaged {r['p_engaged']:.3f}{free}  blocked {r['p_blocked']:.3f}")


def fields(axes):
    """CSV columns of a sweep over ``axes``: FIELDS with the other varied names after F_act."""
    extra = tuple(a.name for a in axes if a.name not in PER_ENGAGEMENT)
    return FIELDS[:2] + extra + FIELDS[2:]


def chunks(pts, K, size):
    """
    Yield the grid's engagements as units of work ``(group, Params, ctl, items)``.

    Items are ``(dw_rpm, F, j)`` in grid order, at most ``size`` a unit, one group a unit
    (a batch shares its Params).  A unit's items are made as it is taken, so the memory
    holds the units in flight, not the whole grid's engagements.
    """
    by_group = {}
    for pt in pts:
        by_group.setdefault(pt.group, (pt.p, pt.ctl, []))[2].append(pt)
    for g, (q, ctl, members) in by_group.items():
        n = len(members) * K
        for i in range(0, n, size):
            yield g, q, ctl, [(members[k // K].dw_rpm, members[k // K].F_act, k % K)
                              for k in range(i, min(n, i + size))]


def check_size(axes, K):
    """
    Refuse in one line, before the grid is built, a sweep beyond MAX_POINTS or MAX_ENGAGEMENTS.

    Returns the number of grid points.
    """
    n = math.prod(len(a.values) for a in axes)
    if n > MAX_POINTS:
        raise ParameterError(f'the grid has {n:,} points: more than the {MAX_POINTS:,} a sweep '
                             'runs (sweep.MAX_POINTS); vary fewer values')
    if n * K > MAX_ENGAGEMENTS:
        raise ParameterError(f'the sweep has {n:,} points x {K:,} samples = {n * K:,} '
                             f'engagements: more than the {MAX_ENGAGEMENTS:,} a sweep runs '
                             '(sweep.MAX_ENGAGEMENTS); fewer --samples or values')
    return n


def _progress(done, prev, total, t0, stream=None, label='sweep', unit='engagements'):
    """Draw the bar; off a terminal only when a tenth more is done (logs stay short)."""
    stream = stream or sys.stderr           # the one of the call (tests swap sys.stderr)
    tty = stream.isatty()
    if not tty and 0 < done < total and 10 * done // total == 10 * prev // total:
        return                              # 0: the bar starts at once
    rate = done / max(1e-9, time.monotonic() - t0)
    bar = '#' * int(30 * done / total)
    # on a terminal the line is redrawn: clear what a longer one before left past its end
    start, end = ('\r', '\x1b[K' + ('\n' if done == total else ' ')) if tty else ('', '\n')
    stream.write(f'{start}{label} [{bar:<30}] {done}/{total} {unit}, {rate:,.0f}/s{end}')
    stream.flush()


def run(p, axes, K, workers=None, scheduler=None, progress=True, chunk=None,
        engine='batch', figures=True, mode='constant'):
    """
    Run the sweep over ``axes`` (:class:`Axis`); return the per-point result dicts.

    Grid order, the first axis outermost.  ``chunk``: engagements per unit of work (default:
    a quarter of each worker's share, at most 16384: a batch runs faster the wider it is,
    and the progress bar still moves).  ``figures``: the shift-quality figures (a tick-by-tick
    run of each engagement, the slower part).  ``mode``: the controller (module doc).
    """
    if engine not in ENGINES:
        raise ParameterError(f'engine {engine!r} must be one of {", ".join(ENGINES)}')
    if mode not in MODES:
        raise ParameterError(f'--mode {mode!r} is not one of {", ".join(MODES)}')
    law = [a.name for a in axes if a.name in SHIFT_SPEC]
    if law and mode not in SHIFT_MODES:
        raise ParameterError(f'--vary {law[0]} is a shift law parameter: it needs --mode '
                             f'{", ".join(SHIFT_MODES)} (not {mode})')
    total = check_size(axes, K) * K             # before any point is built
    if law:
        for pt in points(p, [a for a in axes if a.name in SHIFT_SPEC]):
            shift_config(dict(pt.ctl))           # its cross-checks, before any work
    pts = points(p, axes)
    if 'sync_dw_rpm' in law:
        check_sync(pts, mode)
    size = chunk or max(1, min(16384, -(-total // (4 * (workers or os.cpu_count() or 1)))))
    tasks = chunks(pts, K, size)
    by_point, done, t0 = {}, 0, time.monotonic()
    if progress:
        _progress(0, 0, total, t0)
    for group, rows in _execute(K, tasks, workers, scheduler, engine, figures, mode):
        for r in rows:
            by_point.setdefault((group, r.dw_rpm, r.F_act), []).append(r)
        done += len(rows)
        if progress:
            _progress(done, done - len(rows), total, t0)
    return [aggregate(pt, by_point[(pt.group, pt.dw_rpm, pt.F_act)]) for pt in pts]


def check_sync(pts, mode):
    """
    Refuse a varied ``sync_dw_rpm`` above what the law can use at a grid point (one line).

    The law synchronizes to at most ShiftLaw.landable (the |dw| its motor takes to 0 while
    the sleeve slides in): values above it would all run as that one, bit-identical rows.
    """
    for pt in pts:
        cfg = shift_config(dict(pt.ctl))
        most = ShiftLaw(mode, plant_of(pt.p, quality.TICK), cfg).landable()
        if cfg.sync_dw > most * (1.0 + 1e-9):
            where = ', '.join(f'{n}={v:g}' for n, v in pt.group if n != 'sync_dw_rpm')
            raise ParameterError(
                f'--vary sync_dw_rpm: {cfg.sync_dw / RPM:g} rpm is above {most / RPM:.4g} rpm, '
                'the most the law can use (ShiftLaw.landable: the |dw| max_torque '
                f'{cfg.max_torque:g} N m takes to 0 while the sleeve slides in h_t'
                f'{", at " + where if where else ""}); the law would run every value above '
                'it as that one: vary it up to that')


def _execute(K, tasks, workers, scheduler, engine, figures, mode='constant'):
    """
    Yield ``(group, rows)`` of each unit of work as it completes.

    Only a few units are in flight at once (a few per worker): ``tasks`` is taken as they
    finish, so a large sweep holds little of its grid in memory.
    """
    tasks = iter(tasks)
    if scheduler is not None:
        from dask.distributed import as_completed, Client
        client = scheduler if not isinstance(scheduler, str) else Client(scheduler)
        futs, ac = {}, as_completed()

        def submit(n):
            for g, q, ctl, items in itertools.islice(tasks, n):
                fut = client.submit(run_chunk, q, items, K, engine, figures, mode, ctl,
                                    pure=False)
                futs[fut] = g
                ac.add(fut)
        submit(IN_FLIGHT_DASK)
        for fut in ac:                        # as_completed takes futures added meanwhile
            yield futs.pop(fut), fut.result()
            submit(1)
        return
    if workers == 1:
        for g, q, ctl, items in tasks:
            yield g, run_chunk(q, items, K, engine, figures, mode, ctl)
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    limit = 4 * (workers or os.cpu_count() or 1)
    with ProcessPoolExecutor(max_workers=workers) as ex:
        live = {}
        while True:
            for g, q, ctl, items in itertools.islice(tasks, limit - len(live)):
                live[ex.submit(run_chunk, q, items, K, engine, figures, mode, ctl)] = g
            if not live:
                return
            done, _ = wait(live, return_when=FIRST_COMPLETED)
            for fut in done:
                yield live.pop(fut), fut.result()


def write_csv(path, results, axes=()):
    """Write one row per grid point (:func:`fields`)."""
    with report.naming(path), open(path, 'w', newline='', encoding='utf-8') as f:
        w = csv.DictWriter(f, fieldnames=fields(axes))
        w.writeheader()
        w.writerows(results)


LABELS = {'dw0_rpm': 'mismatch speed dw0 [rpm]', 'F_act': 'actuator force [N]'}
HEATMAPS = ('p_engaged_free', 'p_engaged', 't_face_s', 'face_impulse_sum_Ns',
            'energy_dissipated_J', 'jerk_peak_rad_s3')


def _key(name):
    """Return the result key of a varied name (dw0_rpm is the dw_rpm column)."""
    return 'dw_rpm' if name == 'dw0_rpm' else name


def _label(name):
    return LABELS.get(name, f'{name} [{(SPEC.get(name) or SHIFT_SPEC[name]).unit}]')


def write_plots(out, results, axes, p):
    """
    Probability along the first varied axis (a curve per value of the others, up to 8).

    ``p``: the base Params; under the default (unilateral) law the Eq. 12-13 curve is
    labelled as the printed law's prediction (:func:`line`).

    With exactly two varied axes (of more than one value) also heat maps of the
    probabilities and of some figures (:data:`HEATMAPS`); more axes: the table (sweep.csv).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    paths = []
    moving = [a for a in axes if len(a.values) > 1] or list(axes[:1])
    if moving:
        x_ax, others = moving[0], moving[1:]
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for combo in list(itertools.product(*(a.values for a in others)))[:8]:
            rs = [r for r in results if all(r[_key(a.name)] == v for a, v in zip(others, combo))]
            x = [r[_key(x_ax.name)] for r in rs]
            lab = ', '.join(f'{a.name} {v:g}' for a, v in zip(others, combo))
            lab = f', {lab}' if lab else ''
            ax.plot(x, [r['p_engaged_free'] for r in rs], 'o-',
                    label=f'simulated, no face impact{lab}')
            ax.plot(x, [r['p_free_analytic'] for r in rs], '--',
                    label=f"Eq. 12-13{' (contact printed)' if p.unilateral else ''}{lab}")
            ax.plot(x, [r['p_engaged'] for r in rs], 's:', label=f'simulated, engaged{lab}')
            ax.plot(x, [r['p_boka'] for r in rs], '-.',
                    label=f'Boka (phi_ff + Phi_b) / phi{lab}')
        ax.set_xlabel(_label(x_ax.name))
        ax.set_ylabel('probability')
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=6)
        fig.tight_layout()
        paths.append(os.path.join(out, 'probability.png'))
        report.save_figure(fig, paths[-1], dpi=110)
        plt.close(fig)
    if len(moving) == 2:
        a, b = moving
        for key in HEATMAPS:
            z = np.array([[next(r[key] for r in results if r[_key(a.name)] == va
                                and r[_key(b.name)] == vb) for va in a.values]
                          for vb in b.values], dtype=float)      # None: NaN, left blank
            prob = key.startswith('p_')
            fig, ax = plt.subplots(figsize=(7, 4.5))
            im = ax.pcolormesh(a.values, b.values, z, shading='nearest',
                               **({'vmin': 0, 'vmax': 1} if prob else {}))
            fig.colorbar(im, label=key + ('' if prob else ' (mean)'))
            ax.set_xlabel(_label(a.name))
            ax.set_ylabel(_label(b.name))
            fig.tight_layout()
            paths.append(os.path.join(out, f'heatmap_{key}.png'))
            report.save_figure(fig, paths[-1], dpi=110)
            plt.close(fig)
    return paths
