"""
Plot the back-taper's pull-in and pull-out forces from a `dogclutch sweep` run.

Run (from the repository root; README, "Tooth geometry", gives the sweep):
    .venv/bin/python tools/plot_teeth.py out/taper/sweep.csv [docs/back_taper.png]
The sweep varies back_taper_deg, F_act and mu_flank over config/back_taper.yaml (an engaged
start under torque, pulled with F_act < 0).  For each taper and mu_flank the plot shows the
largest pull that was held (p_engaged = 1: still in l4 at t_end) and the smallest that
pulled the sleeve out (g11), against core/teeth.py's pull_in (mu_flank 0) and pull_out.
"""
import csv
import math
import os
import sys

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after the backend)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from dogclutch_ros.core import automaton as ha  # noqa: E402,I100
from dogclutch_ros.core import from_values, load_file, teeth  # noqa: E402
from dogclutch_ros.core.params import DEG  # noqa: E402


def bounds(path):
    """Per (mu_flank, back_taper_deg): (largest pull held, smallest pull out) [N]."""
    out = {}
    for r in csv.DictReader(open(path, encoding='utf-8')):
        key = (float(r['mu_flank']), float(r['back_taper_deg']))
        F, held = -float(r['F_act']), float(r['p_engaged']) == 1.0
        lo, hi = out.get(key, (0.0, math.inf))
        out[key] = (max(lo, F), hi) if held else (lo, min(hi, F))
    return dict(sorted(out.items()))


def main(path, out):
    """Write the plot of the sweep ``path`` to ``out``."""
    base = from_values(load_file(os.path.join(ROOT, 'config', 'back_taper.yaml')))
    T = abs(base.J_red * ha.inputs(base, 0.0, base.T_s, base.T_g).a_rel)
    b = bounds(path)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for mu, col in zip(sorted({k[0] for k in b}), ('tab:blue', 'tab:red', 'tab:green')):
        rows = [(beta, lo, hi) for (m, beta), (lo, hi) in b.items() if m == mu]
        top = max(beta for beta, _, _ in rows)
        fine = [i * top / 200 for i in range(201)]
        p = base.replace(mu_flank=mu)
        curve = [teeth.pull_out(p.replace(back_taper=x * DEG), T) for x in fine]
        what = 'pull-in T / r tan(beta)' if mu == 0.0 else \
            f'pull-out T / r tan(beta + atan {mu:g})'
        ax.plot(fine, curve, '-', color=col, lw=1, label=f'{what} (core/teeth.py)')
        # flat frictionless teeth are the paper's lock (Inv(l4)): no pull-out to show
        shown = [r for r in rows if r[2] < math.inf]
        ax.plot([r[0] for r in shown], [r[1] for r in shown], 'v', color=col, ms=5,
                label=f'sweep, mu_flank {mu:g}: largest pull held')
        ax.plot([r[0] for r in shown], [r[2] for r in shown], '^', color=col, ms=5, mfc='none',
                label=f'sweep, mu_flank {mu:g}: smallest pull that pulled out (g11)')
    ax.set_xlabel('back_taper_deg [deg]')
    ax.set_ylabel('pull on the engaged sleeve -F_act [N]')
    ax.set_title(f'Engaged under T = {T:g} N m (config/back_taper.yaml)', fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == '__main__':
    args = sys.argv[1:]
    main(args[0], args[1] if len(args) > 1 else os.path.join(ROOT, 'docs', 'back_taper.png'))
