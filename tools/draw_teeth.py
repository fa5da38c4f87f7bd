"""
Draw the tooth geometry of docs/model.md (decisions 10, 11) as docs/teeth_geometry.png.

Run:  .venv/bin/python tools/draw_teeth.py [OUT.png]   (from the repository root)
The plane is the automaton's ``(x_s, r xi)`` (axial [mm], circumferential [mm]) around one
gap of the gear, with x0, h_t, Phi_b and r from config/back_taper.yaml; the taper is drawn
at 10 deg (the file's 3 deg is too small to see) and the vectors n, t are the ones
core/teeth.py uses for that angle.  The tips carry the bevels of config/chamfer.yaml (30 deg
to the face, 1 mm deep), with the normal core/bevel.py uses.
"""
import math
import os
import sys

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after the backend)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from dogclutch_ros.core import from_values, load_file  # noqa: E402,I100

BETA_DRAWN = 10.0      # deg


def main(out):
    """Write the drawing to ``out``."""
    p = from_values(load_file(os.path.join(ROOT, 'config', 'back_taper.yaml')))
    pc = from_values(load_file(os.path.join(ROOT, 'config', 'chamfer.yaml')))
    mm = 1e3
    c_b = pc.chamfer_depth * mm                  # bevel: axial depth, tangential width [mm]
    w_b = c_b / math.tan(pc.chamfer)
    x0, xf = p.x0 * mm, p.x_f * mm
    gap = p.r * p.Phi_b * mm                     # width of the gap at the face [mm]
    tb = math.tan(math.radians(BETA_DRAWN))
    fig, ax = plt.subplots(figsize=(7.5, 6.0))
    depth = xf - x0
    # gear teeth either side of the gap; the loaded flank (sg = +1: the torque turns the
    # sleeve tooth up) leans away with depth, the gap widening by tan(beta) per mm
    # (decision 11) with both tip corners beveled: the taper begins where the bevel ends
    lo = [(x0, -6.0), (x0, -w_b), (x0 + c_b, 0.0), (xf + 1, 0.0), (xf + 1, -6.0)]
    hi = [(x0, gap + w_b), (x0 + c_b, gap + tb * c_b), (xf + 1, gap + tb * (depth + 1)),
          (xf + 1, gap + 8), (x0, gap + 8)]
    for poly, lab in ((lo, 'gear tooth, chamfered tip'),
                      (hi, 'gear tooth (loaded flank, back-tapered)')):
        ax.fill(*zip(*poly), color='0.75', ec='k', lw=1, label=lab)
    # the engaged sleeve tooth (from the left), pressed on the loaded flank
    w = 0.6 * gap
    top = gap + tb * depth
    sl = [(x0 - 6, top - w), (xf, top - w), (xf, top), (x0 - 6, top - tb * 6)]
    ax.fill(*zip(*sl), color='tab:blue', alpha=0.45, ec='tab:blue', lw=1.5,
            label='sleeve tooth, engaged at x0 + h_t')
    c, s = math.cos(math.radians(BETA_DRAWN)), math.sin(math.radians(BETA_DRAWN))
    P = (x0 + 0.55 * depth, gap + tb * 0.55 * depth)
    n, t = (s, -c), (c, s)                       # teeth.py with sg = +1
    for v, lab, col in ((n, 'n: contact normal (force on the sleeve tooth)', 'tab:red'),
                        (t, "t: slide along the flank, xi' = tan(beta) x_s' / r",
                         'tab:green')):
        ax.annotate('', xy=(P[0] + 3 * v[0], P[1] + 3 * v[1]), xytext=P,
                    arrowprops={'arrowstyle': '->', 'color': col, 'lw': 2})
        ax.plot([], [], color=col, lw=2, label=lab)
    # the bevel's normal (bevel.py, side +1): the force -N n on a sleeve tooth meeting it
    ca, sa = math.cos(pc.chamfer), math.sin(pc.chamfer)
    B = (x0 + 0.5 * c_b, gap + tb * c_b + 0.5 * (w_b - tb * c_b))
    ax.annotate('', xy=(B[0] - 2.2 * ca, B[1] - 2.2 * sa), xytext=B,
                arrowprops={'arrowstyle': '->', 'color': 'tab:orange', 'lw': 2})
    ax.plot([], [], color='tab:orange', lw=2,
            label=f'-n: bevel force on the sleeve tooth (alpha = '
                  f'{math.degrees(pc.chamfer):g} deg): back out and into the gap')
    mid = (x0 + 0.2 * depth, top - 0.5 * w)     # the pull-in acts on the whole tooth
    ax.annotate('', xy=(mid[0] + 2.5, mid[1]), xytext=mid,
                arrowprops={'arrowstyle': '->', 'color': 'tab:purple', 'lw': 1.5, 'ls': '--'})
    ax.plot([], [], color='tab:purple', ls='--', label='pull-in N sin(beta) = T / r tan(beta)')
    ax.plot([x0 + 0.3 * depth, x0 + 0.3 * depth + 2.5], [gap + tb * 0.3 * depth] * 2, 'k:',
            lw=0.8)
    ax.text(x0 + 0.3 * depth + 2.6, gap + tb * 0.3 * depth + 0.05, 'beta', fontsize=8)
    for xv, name in ((x0, 'x0'), (x0 + c_b, 'x0 + c'), (xf, 'x0 + h_t')):
        ax.axvline(xv, color='k', ls=':', lw=0.8)
        ax.text(xv, -6.6, name, ha='center', fontsize=8)
    ax.text(x0 - 5.5, -0.8, "xi'+ = 0", fontsize=8)
    ax.text(x0 - 5.5, gap + 0.2, "xi'+ = Phi_b (flat: the paper)", fontsize=8)
    ax.set_xlabel('axial x_s [mm]')
    ax.set_ylabel('circumferential r xi [mm]')
    ax.set_title(f'Back-tapered flank (drawn at beta = {BETA_DRAWN:g} deg), engaged under '
                 f'torque;\nchamfered tips (c = {c_b:g} mm at alpha = '
                 f'{math.degrees(pc.chamfer):g} deg, config/chamfer.yaml)', fontsize=10)
    ax.set_xlim(x0 - 6.5, xf + 1)
    ax.set_ylim(-7, gap + 8)
    ax.legend(fontsize=7, loc='upper center', bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, 'docs', 'teeth_geometry.png'))
