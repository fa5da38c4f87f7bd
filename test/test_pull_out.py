"""
Frictionless engaged sleeves (mu_flank = 0) under pulls, zeros and pushes, ticked at 1 kHz.

A replayed force history (`dogclutch simulate --force-from`) ends its ticks on whole
milliseconds, t_stop - t per step: a pull-out (g11) met exactly at a tick's end then leaves
the sleeve at x0 exactly, where the stage boundary x0 was taken as crossed and not crossed
at once (issue: `more than 100000 events ... (location l4)`).
"""
import random

from conftest import case_params
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import Simulator
from dogclutch_ros.core.control import closed_loop, plant_of, shift_config, ShiftLaw
import pytest
from test_invariants import _work, violations

TICK = 1e-3


def ticks(forces):
    """Return an input history ``[(t0, t1, F, T_s, T_g)]`` on whole ms, as a recording gives it."""
    return [(k * 1_000_000 * 1e-9, (k + 1) * 1_000_000 * 1e-9, F, None, None)
            for k, F in enumerate(forces)]


def full_shift_forces(p):
    """Return the force commanded in each tick of the offline full_shift of ``p``."""
    law = ShiftLaw('full_shift', plant_of(p), shift_config())
    sim, seen = Simulator(p), []

    def step(dt, F, T_s, T_g):
        seen.append(F)
        return sim.advance(dt, F, T_s=T_s, T_g=T_g)
    closed_loop(sim, law, 1.0, advance=step)
    return seen


@pytest.fixture
def jumps(monkeypatch):
    """Count every jump the Simulator takes."""
    seen = []
    jump = ha.jump

    def counting(s, w, p, u, xp=ha.SCALAR):
        seen.append(int(w.tag))
        return jump(s, w, p, u, xp)
    monkeypatch.setattr(ha, 'jump', counting)
    return seen


def test_the_full_shift_force_history_replays_on_the_engaged_default(jumps):
    p = case_params('default', start_engaged=True)
    assert p.mu_flank == 0.0
    forces = ticks(full_shift_forces(p))
    del jumps[:]
    sim, trans, _ = report.simulate(p, forces=forces)
    assert [t.guard for t in trans] == [ha.G11, 10] and sim.outcome() == 'engaged'
    assert len(jumps) < 100                     # g11, the back stop's bounces, g10
    # the pull from rest is out at exactly 20 ms, a tick's end: 5 mm at 25 m/s^2
    assert trans[0].t == pytest.approx(0.02, abs=1e-12)


def run(sim, forces):
    """Step ``forces`` [N] one per tick to whole ms, as a replay does; the transitions."""
    out = []
    for F in forces:
        k = round(sim.state.t / TICK)
        out += sim.advance((k + 1) * TICK - sim.state.t, F)
    return out


def test_pull_zero_push_at_the_stop_makes_no_events(jumps):
    p = case_params('default', start_engaged=True)
    sim = Simulator(p)
    assert not run(sim, [20.0] * 5 + [0.0] * 5 + [150.0] * 5) and not jumps
    assert sim.state.x == p.x_f and sim.state.v == 0.0
    # a pull, let go, a push: the sleeve stops (v through 0) and is relocked on the stop
    assert not run(sim, [-150.0] * 5 + [0.0] * 2 + [150.0] * 20)
    assert jumps == [ha.AX_STICK, ha.L4_STOP] and sim.state.x == p.x_f
    # pulled out exactly at a tick's end (5 mm from rest at 25 m/s^2: 20 ms), then back
    del jumps[:]
    tr = run(sim, [-150.0] * 20 + [0.0] * 3 + [150.0] * 60)
    assert [t.guard for t in tr] == [ha.G11, 10] and tr[0].t == pytest.approx(0.062, abs=1e-12)
    assert len(jumps) < 12


def test_random_force_sequences_on_a_frictionless_engaged_sleeve():
    rng = random.Random(11)
    bad = []
    for case in range(400):
        p = case_params('default', start_engaged=True, xi0_deg=rng.uniform(0.0, 36.0),
                        mu_flank=0.0)
        T_s = rng.choice([0.0, 0.0, rng.uniform(-200.0, 200.0)])
        level = rng.choice([150.0, 100.0, rng.uniform(1.0, 300.0)])
        sim = Simulator(p)
        E0, W = ha.energy(sim.state, p), 0.0
        # runs of pulls, zeros and pushes: a pull of 150 N for 20 ticks from rest on the
        # stop is out exactly at a tick's end
        forces = []
        while len(forces) < 80:
            F = rng.choice([-level, -level, 0.0, level, -rng.uniform(0.0, 300.0)])
            forces += [F] * rng.choice([1, 3, 20, rng.randint(1, 30)])
        for k, F in enumerate(forces):
            u = ha.inputs(p, F, T_s, 0.0)
            prev = sim.state
            for tr in sim.advance((k + 1) * TICK - sim.state.t, F, T_s=T_s):
                W += _work(prev, tr.state, p, u)
                prev = tr.state
                bad += [f'{case} t={tr.t:.9f}: {v}' for v in violations(tr.state, p, E0, W, u)]
            W += _work(prev, sim.state, p, u)
            s = sim.state
            bad += [f'{case} t={s.t:.9f}: {v}' for v in violations(s, p, E0, W, u)]
    assert not bad, bad[:5]
