"""
Offline runs and what they produce: summary dict, trajectory rows, CSV and plot files.

The summary keys are shared by ``dogclutch simulate`` and (later) ``dogclutch replay``.
"""
import csv
import math

from .core import automaton as ha
from .core.params import RPM
from .core.simulator import Simulator

COLUMNS = ('t', 'x_s', 'v_s', 'theta_s', 'omega_s', 'theta_g', 'omega_g', 'xi_wrapped',
           'dw', 'F_act', 'F_c', 'T_c', 'location', 'guard', 'stage')


def row(s, p, F_act, guard):
    """Return the trajectory columns (SI units, see COLUMNS) of state ``s``."""
    th_s, w_s, th_g, w_g = ha.sleeve_gear(s, p)
    F_c = ha.face_force(s.x, s.v, s.x_c0, p) if (s.loc == ha.L2 and s.ax_on) else 0.0
    T_c = ha.side_torque(s.xi, s.dw, s.xi_c0, p) if (s.loc == ha.L3 and s.rel_on) else 0.0
    return (s.t, s.x, s.v, th_s, w_s, th_g, w_g, ha.wrap(s.xi, p.phi), s.dw, F_act, F_c, T_c,
            s.loc, guard, ha.stage(s, p))


def simulate(p, t_end=None, dt_out=None):
    """
    Run the constant-force engagement; return (simulator, transitions, rows or None).

    Without ``dt_out`` the run jumps from event to event (fastest); with it, a row is kept
    every ``dt_out`` seconds and at every transition.
    """
    t_end = p.t_end if t_end is None else t_end
    sim = Simulator(p)
    if dt_out is None:
        return sim, sim.run(t_end), None
    F = p.F_act
    guard = 0
    rows = [row(sim.state, p, F, guard)]
    trans = []
    n = int(math.ceil(t_end / dt_out - 1e-9))
    for i in range(1, n + 1):
        for tr in sim.advance(min(i * dt_out, t_end) - sim.state.t, F, stop_when_done=True):
            guard = tr.guard
            trans.append(tr)
            rows.append(row(tr.state, p, F, guard))
        rows.append(row(sim.state, p, F, guard))
        if sim.state.loc == ha.L4 or sim.blocked:
            break
    return sim, trans, rows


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
        'peak_face_force_N': t.peak_face_force,
        'peak_side_torque_Nm': t.peak_side_torque,
        'time_in_location_s': {f'l{k}': v for k, v in t.time_in.items()},
    }


def human(summ, name=''):
    """Return a short text summary for people."""
    o = summ['outcome']
    head = f'engaged at {summ["t_engaged"]:.4f} s' if o == 'engaged' else \
        f'{o.replace("_", " ")} after {summ["t_end"]:.4f} s'
    guards = ' '.join(f'g{tr["guard"]}' for tr in summ['transitions'])
    tl = summ['time_in_location_s']
    return '\n'.join([
        f'{name}: {head}' if name else head,
        f'  face impacts {summ["face_impacts"]}, side impacts {summ["side_impacts"]}',
        f'  peak face force {summ["peak_face_force_N"] / 1e3:.1f} kN, '
        f'peak side torque {summ["peak_side_torque_Nm"] / 1e3:.2f} kN m',
        '  time in ' + ', '.join(f'{k} {v:.4f} s' for k, v in tl.items()),
        f'  transitions ({len(summ["transitions"])}): {guards or "none"}',
    ])


def write_csv(path, rows):
    """Write trajectory rows with the COLUMNS header."""
    with open(path, 'w', newline='', encoding='utf-8') as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        w.writerows(rows)


def write_plot(path, rows, p, title=''):
    """PNG in the layout of the paper's Fig. 13-15 (x_s, dw, F_c, T_c, l, g, stage)."""
    import matplotlib
    matplotlib.use('Agg')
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
    ax[2].plot(t, a[:, 10] / 1e3, 'k')
    ax[2].set_ylabel('F_c [kN]')
    ax[3].plot(t, a[:, 11] / 1e3, 'k')
    ax[3].set_ylabel('T_c [kN m]')
    for i, (col, lab) in enumerate(((12, 'l'), (13, 'g'), (14, 'stage')), start=4):
        ax[i].step(t, a[:, col], 'k', where='post')
        ax[i].set_ylabel(lab)
    ax[5].set_yticks(range(0, 11, 2))
    ax[-1].set_xlabel('t [s]')
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
