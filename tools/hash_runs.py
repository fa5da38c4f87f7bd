"""
Print one hash of every transition and state of a set of runs, to compare two trees.

Run:  .venv/bin/python tools/hash_runs.py [flat|chamfer] [TREE]   (default flat, this tree)
``flat``: 1,000 random engagements (test/engagements.py, seeds 0 and 1) and the shipped flat
configs.  ``chamfer``: 600 random chamfered engagements (test_chamfer.chamfer_draws, seeds 0
and 1) with ``mu_flank = 0``, and config/chamfer.yaml.  Each draw is stepped in 1 ms ticks
and in one shot, each config to its end, and every transition (time, locations, guard,
state) and every end state is hashed.  Two trees that print the same hash step those runs
bit for bit alike (how chamfered tips were checked to leave flat teeth unchanged, and
friction on the bevel to leave frictionless bevels unchanged).
"""
import hashlib
import os
import sys

KIND = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] in ('flat', 'chamfer') else 'flat'
_TREE = [a for a in sys.argv[1:] if a not in ('flat', 'chamfer')]
ROOT = os.path.abspath(_TREE[0]) if _TREE else \
    os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'test')]
from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402,I100
from engagements import draws, TICK  # noqa: E402,I100

CONFIGS = {'flat': ('case1', 'case2', 'case3', 'default', 'realistic', 'back_taper'),
           'chamfer': ('chamfer',)}


def _draws():
    """Return the random draws of KIND, each with ``p``, ``u`` and ``ticks``."""
    if KIND == 'flat':
        return [d for seed in (0, 1) for d in draws(seed, 500)]
    from test_chamfer import chamfer_draws
    return [d._replace(p=d.p.replace(mu_flank=0.0)) for seed in (0, 1)
            for d in chamfer_draws(seed, 300)]


def main():
    """Print the hash, the kind of runs and the tree it was computed from."""
    h = hashlib.sha256()

    def feed(sim, trs):
        for t in trs:
            h.update(repr((t.t, t.src, t.dst, t.guard, tuple(t.state))).encode())
        h.update(repr(tuple(sim.state)).encode())
    for d in _draws():
        sim, trs = Simulator(d.p), []
        for _ in range(d.ticks):
            trs += sim.advance(TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
        feed(sim, trs)
        sim = Simulator(d.p)
        feed(sim, sim.advance(d.ticks * TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g))
    for name in CONFIGS[KIND]:
        p = case_params(name)
        sim = Simulator(p)
        feed(sim, sim.run(p.t_end))
    print(h.hexdigest(), KIND, ROOT)


if __name__ == '__main__':
    main()
