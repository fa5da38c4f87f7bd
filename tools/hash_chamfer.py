"""
Print one hash of every transition and state of frictionless chamfered runs, to compare trees.

Run:  .venv/bin/python tools/hash_chamfer.py [TREE]   (TREE: a clone's root; default this one)
It steps 600 random chamfered engagements (test_chamfer.chamfer_draws, seeds 0 and 1, with
``mu_flank = 0``) in 1 ms ticks and in one shot, and config/chamfer.yaml to its end, and
hashes every transition and end state: two trees that print the same hash step frictionless
bevels bit for bit alike (how friction on the bevel was checked to leave them unchanged).
"""
import hashlib
import os
import sys

ROOT = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else \
    os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'test')]
from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402,I100
from engagements import TICK  # noqa: E402,I100
from test_chamfer import chamfer_draws  # noqa: E402,I100


def main():
    """Print the hash and the tree it was computed from."""
    h = hashlib.sha256()

    def feed(sim, trs):
        for t in trs:
            h.update(repr((t.t, t.src, t.dst, t.guard, tuple(t.state))).encode())
        h.update(repr(tuple(sim.state)).encode())
    for seed in (0, 1):
        for d in chamfer_draws(seed, 300):
            p = d.p.replace(mu_flank=0.0)
            sim, trs = Simulator(p), []
            for _ in range(d.ticks):
                trs += sim.advance(TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
            feed(sim, trs)
            sim = Simulator(p)
            feed(sim, sim.advance(d.ticks * TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g))
    p = case_params('chamfer')
    sim = Simulator(p)
    feed(sim, sim.run(p.t_end))
    print(h.hexdigest(), ROOT)


if __name__ == '__main__':
    main()
