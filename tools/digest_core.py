"""
Digest of the core's results, to show that a change of the stepping changes no number.

Run:  .venv/bin/python tools/digest_core.py [--draws 2000]    (in two trees, compare)
Steps the property tests' random engagements (test/engagements.py, seed 12345: every
knife-edge kind) at 1 ms, 0.7 ms and 40 ms ticks, and the paper's cases in one go, and hashes
every transition (time, locations, guard, state), every step's end state and peaks, and the
tallies, by their reprs: equal digests are bit-identical results.  Prints the number of
transitions and the SHA-256.
"""
import argparse
import hashlib
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'test'))

from conftest import case_params  # noqa: E402
from dogclutch_ros.core import Simulator  # noqa: E402
from dogclutch_ros.core.channel import ZenoError  # noqa: E402
import engagements  # noqa: E402

TICKS = (engagements.TICK, 0.7e-3, 40 * engagements.TICK)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--draws', type=int, default=2000, help='random engagements')
    n = ap.parse_args().draws
    h, count = hashlib.sha256(), 0

    def add(*values):
        h.update(repr(values).encode())

    for d in engagements.draws(12345, n):
        t_end = d.ticks * engagements.TICK
        for dt in TICKS:
            sim = Simulator(d.p)
            try:
                while sim.state.t < t_end - 1e-15:
                    for tr in sim.advance(min(dt, t_end - sim.state.t), d.u.F,
                                          T_s=d.u.T_s, T_g=d.u.T_g):
                        add(tr.t, tr.src, tr.dst, tr.guard, tuple(tr.state))
                        count += 1
                    add(tuple(sim.state), sim.step_peak_F, sim.step_peak_T)
            except ZenoError:
                add('zeno')
            add(vars(sim.tally))
    for case in ('case1', 'case2', 'case3'):
        for law in ('unilateral', 'printed'):
            sim = Simulator(case_params(case, contact=law))
            for tr in sim.run(sim.p.t_end):
                add(tr.t, tr.src, tr.dst, tr.guard, tuple(tr.state))
                count += 1
            add(tuple(sim.state), vars(sim.tally))
    print(count, h.hexdigest())


if __name__ == '__main__':
    main()
