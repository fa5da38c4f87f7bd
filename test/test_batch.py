"""The batch path gives each engagement the result the scalar Simulator gives it."""
import math

from conftest import case_params
from dogclutch_ros.core import batch, Simulator
from dogclutch_ros.core.params import RPM
from dogclutch_ros.core.simulator import ZenoError
import numpy as np
import pytest

VARIANTS = [('case1', {}), ('case2', {}), ('case3', {}), ('case1', {'contact': 'printed'}),
            ('case2', {'face_friction': 'printed'}),
            ('case2', {'contact': 'printed', 'face_friction': 'printed', 'mu': 0.3}),
            # critically damped face (d = 2 sqrt(k m)) and flank springs, no friction,
            # underdamped face with overdamped flank, a moving start
            ('case2', {'d': 2.0 * math.sqrt(3e9 * 6.0)}),
            ('case2', {'d_t': 2.0 * math.sqrt(6.711927e6 * 0.2 * 2.0 / 2.2)}),
            ('case2', {'mu': 0.0}), ('case2', {'d': 8e4, 'd_t': 3300.0}),
            ('case2', {'omega_s0_rpm': 1000.0, 'v_s0': 0.2}),
            # flank friction: the sleeve sticks and slips in every side contact, in an
            # underdamped case, with light flank damping (long slides)
            ('case2', {'mu_flank': 0.1}), ('case3', {'mu_flank': 0.3, 't_end': 0.2}),
            ('case2', {'mu_flank': 1.0, 'd_t': 60.0}),
            # shaft torques: a face stick that a load torque slips again is not an end
            ('case2', {'T_g': -50.0}), ('case2', {'T_s': 30.0, 'T_g': -10.0, 'mu_flank': 0.1})]


def scalar(p):
    sim = Simulator(p)
    tr = sim.run(p.t_end)
    return sim.outcome(), sim.tally.face_impacts, sim.tally.side_impacts, sim.state.t, tr


@pytest.mark.parametrize('name,over', VARIANTS)
def test_batch_equals_scalar_engagement_by_engagement(name, over):
    p = case_params(name, **over)
    K = 9
    dws, Fs = (0.0, 12.0, 150.0, 500.0, -300.0), (40.0, 150.0, 400.0)
    grid = [(dw, F, (j + 0.5) * p.phi / K) for dw in dws for F in Fs for j in range(K)]
    dw, F, xi0 = (np.array(v) for v in zip(*grid))
    res = batch.run(p, xi0, dw * RPM, F)
    outcomes = set()
    for i, (d, f, x) in enumerate(grid):
        out, face, side, t, _ = scalar(p.replace(dw0=d * RPM, F_act=f, xi0=x))
        assert (batch.OUTCOMES[res.outcome[i]], res.face_impacts[i], res.side_impacts[i]) == \
            (out, face, side), (d, f, x)
        assert res.t[i] == pytest.approx(t, abs=1e-12)
        outcomes.add(out)
    assert 'engaged' in outcomes


def test_batch_covers_all_outcomes_and_times():
    # resting on a face with dw = 0 is blocked; no push is never engaged (t = t_end); the
    # face comes to rest between events, so a blocked run goes on to t_end too
    p = case_params('case2', t_end=0.3)
    res = batch.run(p, [0.5 * p.phi, 0.5 * p.phi, p.xi0], [0.0, 0.0, p.dw0], [150.0, 0.0, 150.0])
    assert [batch.OUTCOMES[o] for o in res.outcome] == ['blocked', 'not_engaged', 'engaged']
    assert res.t[1] == 0.3 and res.t[0] == 0.3
    assert res.t[2] == pytest.approx(0.199, abs=1e-3)       # case 2 (docs/model.md)
    assert res.face_impacts[0] >= 1 and res.face_impacts[1] == 0


def test_batch_reports_chatter_like_the_scalar_path():
    p = case_params('case2')
    with pytest.raises(ZenoError, match='more than 3 events in engagement 0'):
        batch.run(p, [0.01], [500 * RPM], [150.0], max_events=3)


def test_batch_agrees_on_random_parameter_sets():
    # Long bouncing runs are chaotic: 1e-16 of rounding (np.exp vs math.exp) grows until the
    # impact counts differ, as between two step sizes of the scalar path (docs/model.md).
    # Outcomes agree; engaged runs agree in counts and time.
    rng = np.random.default_rng(7)
    for _ in range(12):
        k, d = 10 ** rng.uniform(7, 10), 10 ** rng.uniform(2, 6)
        p = case_params('case2', k=k, d=d, m=rng.uniform(1, 10), J_g=rng.uniform(0.05, 1),
                        J_s=rng.uniform(0.5, 3), mu=rng.uniform(0, 0.4),
                        z=int(rng.choice([6, 10, 24])), Phi_b_deg=rng.uniform(1, 5), t_end=0.3,
                        contact=str(rng.choice(['unilateral', 'printed'])),
                        face_friction=str(rng.choice(['coulomb', 'printed'])),
                        v_s0=rng.uniform(-0.1, 0.3), omega_s0_rpm=rng.uniform(-500, 500),
                        k_t=k * 0.0473 ** 2 * rng.uniform(0.3, 3),
                        d_t=d * 0.0473 ** 2 * rng.uniform(0.3, 3))
        xi0, dw0 = rng.uniform(-1, 1, 16), rng.uniform(-800, 800, 16) * RPM
        F = np.where(rng.random(16) < 0.5, 150.0, rng.uniform(-50, 500, 16))
        res = batch.run(p, xi0, dw0, F)
        for i in range(16):
            out, face, side, t, _ = scalar(p.replace(xi0=xi0[i], dw0=dw0[i], F_act=F[i]))
            assert batch.OUTCOMES[res.outcome[i]] == out
            if out == 'engaged':
                assert (res.face_impacts[i], res.side_impacts[i]) == (face, side)
                assert res.t[i] == pytest.approx(t, abs=1e-9)
