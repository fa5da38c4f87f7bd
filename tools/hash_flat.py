"""
Print one hash of every transition and state of flat-teeth runs, to compare two trees.

Run:  .venv/bin/python tools/hash_flat.py [TREE]   (TREE: a clone's root; default this one)
It steps 1,000 random engagements (test/engagements.py, seeds 0 and 1) in 1 ms ticks and in
one shot, and the shipped flat configs to their end, and hashes every transition (time,
locations, guard, state) and every end state.  Two trees that print the same hash step flat
teeth bit for bit alike (how chamfered tips were checked to leave them unchanged).
"""
import hashlib
import os
import sys

ROOT = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else \
    os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, 'test')]
from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402,I100
from engagements import draws, TICK  # noqa: E402,I100

CONFIGS = ('case1', 'case2', 'case3', 'default', 'realistic', 'back_taper')


def main():
    """Print the hash and the tree it was computed from."""
    h = hashlib.sha256()

    def feed(sim, trs):
        for t in trs:
            h.update(repr((t.t, t.src, t.dst, t.guard, tuple(t.state))).encode())
        h.update(repr(tuple(sim.state)).encode())
    for seed in (0, 1):
        for d in draws(seed, 500):
            sim, trs = Simulator(d.p), []
            for _ in range(d.ticks):
                trs += sim.advance(TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g)
            feed(sim, trs)
            sim = Simulator(d.p)
            feed(sim, sim.advance(d.ticks * TICK, d.u.F, T_s=d.u.T_s, T_g=d.u.T_g))
    for name in CONFIGS:
        p = case_params(name)
        sim = Simulator(p)
        feed(sim, sim.run(p.t_end))
    print(h.hexdigest(), ROOT)


if __name__ == '__main__':
    main()
