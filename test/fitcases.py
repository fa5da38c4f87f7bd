"""Synthetic-rig fits of the paper's cases: shared by test_fit.py and bench/bench_fit.py."""
import math
import os

from conftest import case_params
from dogclutch_ros import fit
from dogclutch_ros.rig import write_synthetic

FREE = ('k', 'd', 'mu', 'd_t', 'J_s')
# s: short bags; case 3 ends before its sleeve slides out of a flank contact (g9, 0.041 s):
# after it, where the faces are met again depends chaotically on the flank damping
T_END = {'case1': 0.2, 'case2': 0.12, 'case3': 0.04}
START = 1.1        # the fit starts this factor off the truth (k, mu, J_s up; d, d_t down)


def start_params(p):
    """Return the start of a fit: each free value 10 % off its truth, xi0 0.1 deg off."""
    return p.replace(k=p.k * START, d=p.d / START, mu=p.mu * START, d_t=p.d_t / START,
                     J_s=p.J_s * START, xi0=p.xi0 + 0.1 * math.pi / 180)


def synth_fit(case, seed, folder, bags=1, free=FREE):
    """Write ``bags`` noisy rig bags of a case (seeded) and fit them; return (truth, result)."""
    p = case_params(case)
    paths = []
    for b in range(bags):
        path = os.path.join(folder, f'{case}_s{seed}_b{b}')
        write_synthetic(path, p, T_END[case], seed=1000 * seed + b)
        paths.append(path)
    return p, fit.fit(start_params(p), list(free), paths, xi0_grid=0, progress=False)


def covered(p, result, name):
    """Tell whether the truth of ``name`` lies in the reported 95 % interval."""
    lo, hi = result['free'][name]['ci95']
    return lo <= getattr(p, name) <= hi
