"""
Offline runs and what they produce: summary dict, trajectory rows, CSV and plot files.

The summary keys are shared by ``dogclutch simulate`` and (later) ``dogclutch replay``.
"""
import contextlib
import csv
import math
import os
import sys

from . import quality
from .core import automaton as ha
from .core.params import ParameterError, RPM
from .core.simulator import outcome_of

COLUMNS = ('t', 'x_s', 'v_s', 'theta_s', 'omega_s', 'theta_g', 'omega_g', 'xi_wrapped',
           'dw', 'F_act', 'F_c', 'T_c', 'location', 'guard', 'stage')
PEAK_COLUMNS = ('F_c_peak', 'T_c_peak')   # recordings: exact peaks within each tick


def row(s, p, F_act, guard):
    """Return the trajectory columns (SI units, see COLUMNS) of state ``s``."""
    th_s, w_s, th_g, w_g = ha.sleeve_gear(s, p)
    F_c, T_c, _ = ha.contact_outputs(s, p, ha.inputs(p, F_act, p.T_s, p.T_g))
    return (s.t, s.x, s.v, th_s, w_s, th_g, w_g, ha.wrap(s.xi, p.phi), s.dw, F_act, F_c, T_c,
            s.loc, guard, ha.stage(s, p))


def simulate(p, t_end=None, dt_out=None, forces=None):
    """
    Run the engagement; return (simulator, transitions, rows or None).

    The force is p.F_act, or ``forces``: a list of ``(t_start, t_stop, F, T_s, T_g)`` held
    in turn (a recorded history, one entry per tick, replay.force_history; a torque None is
    the parameters').  The run goes tick by tick (sim_node's
    :data:`~dogclutch_ros.quality.TICK`, or the recorded ticks) and stops at the outcome;
    with ``dt_out`` a row is kept every ``dt_out`` seconds and at every transition.  A
    blocked run ends with the tick in which the face came to rest (automaton.at_rest).  The
    shift-quality figures (:mod:`.quality`) are in ``simulator.figures``, with the phase
    spans in ``simulator.spans``; like a recording they cover the run to the end of the tick
    in which it stopped.
    """
    t_end = p.t_end if t_end is None else t_end
    sim = quality.SegmentSimulator(p)
    figures = quality.ShiftQuality(p, quality.sample_of(sim.state, p))
    if forces is not None:
        steps = [(min(t1, t_end), F, True, False, p.T_s if Ts is None else Ts,
                  p.T_g if Tg is None else Tg) for t0, t1, F, Ts, Tg in forces if t0 < t_end]
    else:
        steps = [(t, p.F_act, tick, row, p.T_s, p.T_g) for t, tick, row in _grid(t_end, dt_out)]
    guard = 0
    rows = None if dt_out is None else [row(sim.state, p, p.F_act, guard)]
    trans = []
    tr_engaged = False
    for t_stop, F, tick, keep, T_s, T_g in steps:
        for tr in quality.advance(sim, figures, t_stop - sim.state.t, F, T_s, T_g, tick):
            guard = tr.guard
            tr_engaged = tr_engaged or guard == 10
            trans.append(tr)
            if rows is not None:
                rows.append(row(tr.state, p, F, guard))
        blocked = forces is None and sim.blocked
        if blocked and sim.state.t < t_stop:
            # the face at rest: the tick's rest adds time on it only, in the summary's
            # location times as in the figures' phases
            quality.advance(sim, figures, t_stop - sim.state.t, F, T_s, T_g, tick,
                            stop_when_done=False)
        if keep and sim.state.t > rows[-1][0]:
            # (a step that ended at a transition, the outcome's g10 say, has its row)
            rows.append(row(sim.state, p, F, guard))
        # an engaged start runs on (to its pull-out, g11); an engagement (g10) ends the run
        if (sim.state.loc == ha.L4 and (tr_engaged or not p.start_engaged)) or blocked:
            if sim.state.t < t_stop:
                # the rest of the tick, on a copy: the figures end with the tick, as a
                # recording does, and the summary at the outcome
                rest = quality.SegmentSimulator(p, sim.state)
                quality.advance(rest, figures, t_stop - rest.state.t, F, T_s, T_g, tick,
                                stop_when_done=False)
            break
    sim.figures = figures.result()
    sim.spans = figures.spans
    return sim, trans, rows


def simulate_law(p, mode, cfg=None, t_end=None):
    """
    Run controller mode ``mode`` in closed loop (core.control.closed_loop); return the sim.

    ``cfg`` the ShiftConfig of a shift law (default: SHIFT_SPECS' defaults); the force laws
    take the plant's F_act.  Tick by tick at sim_node's rate, to the law's end or t_end
    [s]; the figures (:mod:`.quality`) are in ``simulator.figures`` as :func:`simulate`
    gives them.
    """
    from .core.control import closed_loop, ForceLaw, plant_of, SHIFT_MODES, ShiftLaw
    t_end = p.t_end if t_end is None else t_end
    sim = quality.SegmentSimulator(p)
    figures = quality.ShiftQuality(p, quality.sample_of(sim.state, p))
    plant = plant_of(p, quality.TICK)
    law = ShiftLaw(mode, plant, cfg) if mode in SHIFT_MODES else \
        ForceLaw(mode, F=p.F_act, plant=plant, tick=quality.TICK)
    sim.transitions = closed_loop(
        sim, law, t_end, quality.TICK,
        lambda dt, F, T_s, T_g: quality.advance(sim, figures, dt, F, T_s, T_g, True, False))
    sim.figures = figures.result()
    sim.law = law
    return sim


def _grid(t_end, dt_out):
    """Step ends ``(t, on a tick, a row)`` up to t_end [s]: the ticks and every dt_out."""
    ends = {}                            # by time in ps: a row on a tick is one step

    def mark(period, what):
        for i in range(1, int(math.ceil(t_end / period - 1e-9)) + 1):
            t = min(i * period, t_end)
            ends.setdefault(round(t * 1e12), [t, False, False])[what] = True
    mark(quality.TICK, 1)
    if dt_out is not None:
        mark(dt_out, 2)
    return [tuple(v) for _, v in sorted(ends.items())]


def summary(sim, transitions):
    """Return what the run did, JSON-ready (SI units, keys as in the README)."""
    t = sim.tally
    t_eng = next((tr.t for tr in transitions if tr.dst == ha.L4), None)
    return {
        'outcome': sim.outcome(),
        't_engaged': t_eng,
        't_end': sim.state.t,
        'transitions': [{'t': tr.t, 'from': tr.src, 'to': tr.dst, 'guard': tr.guard}
                        for tr in transitions],
        'face_impacts': t.face_impacts,
        'side_impacts': t.side_impacts,
        'bevel_impacts': t.bevel_impacts,
        'peak_face_force_N': t.peak_face_force,
        'peak_side_torque_Nm': t.peak_side_torque,
        'time_in_location_s': {f'l{k}': v for k, v in t.time_in.items()},
        'figures': sim.figures,
    }


def human(summ, name=''):
    """Return a short text summary for people."""
    o = summ['outcome']
    if o == 'engaged' and summ['t_engaged'] is None:        # an engaged start, held
        head = f'still engaged after {summ["t_end"]:.4f} s (engaged start)'
    elif o == 'engaged':
        head = f'engaged at {summ["t_engaged"]:.4f} s'
    else:
        head = f'{o.replace("_", " ")} after {summ["t_end"]:.4f} s'
    guards = ' '.join(f'g{tr["guard"]}' for tr in summ['transitions'])
    tl = summ['time_in_location_s']
    bevel = f', bevel hits {summ["bevel_impacts"]}' if 'l5' in tl else ''   # chamfered tips
    return '\n'.join([
        f'{name}: {head}' if name else head,
        f'  face impacts {summ["face_impacts"]}, side impacts {summ["side_impacts"]}{bevel}',
        f'  peak face force {summ["peak_face_force_N"] / 1e3:.1f} kN, '
        f'peak side torque {summ["peak_side_torque_Nm"] / 1e3:.2f} kN m',
        '  time in ' + ', '.join(f'{k} {v:.4f} s' for k, v in tl.items()),
        f'  transitions ({len(summ["transitions"])}): {guards or "none"}',
    ] + figures_text(summ.get('figures')) + shift_text(summ.get('shift_phases_s')))


def shift_text(phases):
    """Return the line for people of a shift law's phase times [s] (none without a law)."""
    if not phases:
        return []
    return ['  shift: ' + ', '.join(f'{k} {v:.4f} s' for k, v in phases.items())]


def _num(v, fmt):
    return 'n/a' if v is None else format(v, fmt)


def figures_text(fig):
    """Lines for people of the shift-quality figures (:mod:`.quality`); none without."""
    if not fig:
        return []
    ph = ', '.join(f'{ph} {fig[f"t_{ph}_s"]:.4f} s' for ph in quality.PHASES)
    return [
        f'  phases: {ph}',
        f'  impulses: face {_num(fig["face_impulse_sum_Ns"], ".4g")} N s ('
        + ' '.join(_num(j, '.3g') for j in fig['face_impulses_Ns']) + '), side '
        f'{_num(fig["side_impulse_sum_Nms"], ".4g")} N m s ('
        + ' '.join(_num(j, '.3g') for j in fig['side_impulses_Nms']) + ')'
        + (f', bevel {_num(fig["bevel_impulse_sum_Nms"], ".4g")} N m s ('
           + ' '.join(_num(j, '.3g') for j in fig['bevel_impulses_Nms']) + ')'
           if fig['bevel_impacts'] else ''),
        f'  later impacts: peak face force {fig["peak_face_force_later_N"] / 1e3:.1f} kN, '
        f'peak side torque {fig["peak_side_torque_later_Nm"] / 1e3:.2f} kN m',
        f'  dissipated {_num(fig["energy_dissipated_J"], ".4g")} J, peak gear jerk '
        f'{fig["jerk_peak_rad_s3"]:.4g} rad/s^3',
    ]


def made_folder(path):
    """
    Return ``path`` once its folder exists: a missing one is made, as ``sweep --out`` does.

    Every output file of the command line is written through here (the CLI checked before
    any work that the path can be made: cli._check_outputs).
    """
    os.makedirs(os.path.dirname(path) or '.', exist_ok=True)
    return path


STDOUT = '-'       # --csv -, --figures-csv -: the CSV on standard output, the rest on stderr


def summary_stream(args):
    """Return where a command's summary goes: stderr when a CSV takes standard output."""
    return sys.stderr if STDOUT in (args.csv, args.figures_csv) else sys.stdout


def print_written(args, out, header_only=False):
    """
    Print a line for each output file the command wrote (``--csv``, ``--plot``, ...).

    ``header_only``: a recording with no steps, of which only the CSV's header is written.
    """
    for what, path in (('trajectory (header only)' if header_only else 'trajectory', args.csv),
                       ('plot', None if header_only else args.plot),
                       ('figures', None if header_only else args.figures_csv)):
        if path and path != STDOUT:
            print(f'  {what} written to {path}', file=out)


@contextlib.contextmanager
def naming(path):
    """
    Name ``path`` in an error of writing it: a full disk's write says no file otherwise.

    Every output file of the command line is written inside one (``[Errno 28] No space left
    on device: 'o.csv'``); a closed pipe's error stays as it is (cli ends quietly on it).
    """
    try:
        yield
    except BrokenPipeError:
        raise
    except OSError as e:
        if e.filename is not None:
            raise
        raise OSError(e.errno, e.strerror, path) from None


def save_figure(fig, path, **kw):
    """Write the matplotlib figure to ``path`` (its folder made), naming it in an error."""
    with naming(path):
        fig.savefig(made_folder(path), **kw)


@contextlib.contextmanager
def _opened(path):
    if path == STDOUT:
        yield sys.stdout
        sys.stdout.flush()          # before a summary on stderr, and a pipe's error here
        return
    with naming(path), open(made_folder(path), 'w', newline='', encoding='utf-8') as f:
        yield f


def write_figures_csv(path, fig):
    """Write the figures as one CSV row (FIELDS, then LISTS joined by spaces); - is stdout."""
    with _opened(path) as f:
        w = csv.writer(f)
        w.writerow(quality.FIELDS + quality.LISTS)
        w.writerow([fig[k] for k in quality.FIELDS]
                   + [' '.join('' if j is None else repr(j) for j in fig[k])
                      for k in quality.LISTS])


def write_csv(path, rows):
    """Write trajectory rows with the COLUMNS header; ``path`` - is standard output."""
    with _opened(path) as f:
        w = csv.writer(f)
        w.writerow(COLUMNS + (PEAK_COLUMNS if rows and len(rows[0]) > len(COLUMNS) else ()))
        w.writerows(rows)


def image_format(path):
    """
    Return the image format a plot path asks for: its extension, PNG when it has none.

    Raise ParameterError for an extension matplotlib cannot write.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    ext = os.path.splitext(path)[1][1:].lower()
    known = FigureCanvasAgg.get_supported_filetypes()
    if ext and ext not in known:
        raise ParameterError(f'--plot {path}: unknown image format .{ext} (use one of '
                             f'{", ".join("." + k for k in sorted(known))}, or no extension '
                             'for PNG)')
    return ext or 'png'


PHASE_COLOURS = {'travel': '#ffffff', 'face': '#f4a582', 'overlap': '#92c5de',
                 'rattle': '#fddbc7', 'engaged': '#a6dba0'}


def write_plot(path, rows, p, title='', spans=()):
    """
    Image (:func:`image_format`) in the layout of the paper's Fig. 13-15 at exactly ``path``.

    ``spans``: the phases ``(t_start, t_end, phase)`` of :mod:`.quality`, shaded.
    """
    fmt = image_format(path)
    import matplotlib.pyplot as plt
    import numpy as np
    a = np.asarray(rows, dtype=float)
    t = a[:, 0]
    fig, ax = plt.subplots(7, 1, sharex=True, figsize=(8, 11))
    ax[0].plot(t, a[:, 1] * 1e3, 'k')
    for lvl, style in ((p.x0, 'b--'), (p.x0 + p.x_fed, 'g--'), (p.x_f, 'r--')):
        ax[0].axhline(lvl * 1e3, ls='--', color=style[0], lw=0.8)
    ax[0].set_ylabel('x_s [mm]')
    ax[1].plot(t, a[:, 8] / RPM, 'k')
    ax[1].set_ylabel('dw [rpm]')
    peaks = a.shape[1] > len(COLUMNS)          # a recording: plot each tick's exact peak
    ax[2].plot(t, a[:, 15 if peaks else 10] / 1e3, 'k')
    ax[2].set_ylabel('F_c peak [kN]' if peaks else 'F_c [kN]')
    ax[3].plot(t, a[:, 16 if peaks else 11] / 1e3, 'k')
    ax[3].set_ylabel('|T_c| peak [kN m]' if peaks else 'T_c [kN m]')
    for i, (col, lab) in enumerate(((12, 'l'), (13, 'g'), (14, 'stage')), start=4):
        ax[i].step(t, a[:, col], 'k', where='post')
        ax[i].set_ylabel(lab)
    ax[5].set_yticks(range(0, 11, 2))
    ax[-1].set_xlabel('t [s]')
    seen = set()
    for t0, t1, ph in spans:
        if ph == 'travel':
            continue                     # the unshaded background
        for a_ in ax:
            a_.axvspan(t0, t1, color=PHASE_COLOURS[ph], alpha=0.6, lw=0,
                       label=None if ph in seen or a_ is not ax[0] else ph)
        seen.add(ph)
    if seen:
        ax[0].legend(loc='lower right', fontsize=7, title='phase', title_fontsize=7)
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    save_figure(fig, path, dpi=110, format=fmt)
    plt.close(fig)


class StreamSummary:
    """
    The run summary built from what sim_node publishes: live in the node, or from a bag.

    Same keys as :func:`summary`; peaks come from the exact per-tick peaks the node
    publishes, and times are rounded to the nanosecond as a recording stores them, so the
    node's stream and its recording give identical results.
    """

    def __init__(self):
        self.trans, self.loc, self._pending = [], 1, None
        self.face = self.side = self.bevel = 0
        self.peak_F = self.peak_T = 0.0
        self.t_end, self.dw = 0.0, None
        self.time_in = {1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}
        self._t_loc = 0.0

    def location(self, t, loc):
        """Take a ``location`` message at time t [s]; its ``guard`` message follows."""
        self._pending = (round(t * 1e9) * 1e-9, loc)

    def guard(self, t, g):
        """Take a ``guard`` message: it completes the transition ``location`` announced."""
        if self._pending is None:
            return
        t, loc = self._pending
        self._pending = None
        if loc == self.loc:
            return
        # l5 (chamfered tips) only where a run has it
        self.time_in[self.loc] = self.time_in.get(self.loc, 0.0) + t - self._t_loc
        self._t_loc = t
        if g == 0:                   # a (re)start in loc (l4 with start_engaged): no jump
            self.loc = loc
            return
        self.trans.append({'t': t, 'from': self.loc, 'to': loc, 'guard': g})
        hits = ha.impacts(self.loc, loc, g)
        self.face += hits.face
        self.side += hits.side
        self.bevel += hits.bevel
        self.loc = loc

    def sample(self, t, F_c=None, T_c=None, dw=None):
        """Take a tick's peak face force [N], peak |side torque| [N m], mismatch [rad/s]."""
        self.t_end = max(self.t_end, round(t * 1e9) * 1e-9)
        if F_c is not None:
            self.peak_F = max(self.peak_F, F_c)
        if T_c is not None:
            self.peak_T = max(self.peak_T, abs(T_c))
        if dw is not None:
            self.dw = dw

    def result(self):
        """Return the summary dict (keys as :func:`summary`)."""
        time_in = dict(self.time_in)
        time_in[self.loc] = time_in.get(self.loc, 0.0) + self.t_end - self._t_loc
        return {
            'outcome': outcome_of(self.loc, self.dw),
            't_engaged': next((tr['t'] for tr in self.trans if tr['to'] == 4), None),
            't_end': self.t_end,
            'transitions': list(self.trans),
            'face_impacts': self.face,
            'side_impacts': self.side,
            'bevel_impacts': self.bevel,
            'peak_face_force_N': self.peak_F,
            'peak_side_torque_Nm': self.peak_T,
            'time_in_location_s': {f'l{k}': v for k, v in time_in.items()},
        }
