"""The controller's force laws, offline in closed loop (one tick of delay, as over DDS)."""
from conftest import case_params
from dogclutch_ros.core import Simulator
from dogclutch_ros.core.control import arrival, closed_loop, ForceLaw
import pytest


def plant(p):
    return {'x0': p.x0, 'x_fed': p.x_fed, 'Phi_b': p.Phi_b, 'phi': p.phi, 'm': p.m}


def face_impacts(mode, dw_rpm, n=12):
    hit = 0
    for i in range(n):
        p = case_params('case1', dw0_rpm=dw_rpm, xi0_deg=36.0 * i / n)
        sim = Simulator(p)
        closed_loop(sim, ForceLaw(mode, F=150.0, plant=plant(p), latency=0.0), 1.0)
        assert sim.outcome() == 'engaged'
        hit += sim.tally.face_impacts > 0
    return hit


@pytest.mark.parametrize('dw_rpm', [50.0, 500.0])
def test_synchronized_avoids_face_impacts_that_constant_hits(dw_rpm):
    assert face_impacts('synchronized', dw_rpm) == 0
    assert face_impacts('constant', dw_rpm) >= 9


def test_arrival_uses_the_real_speed():
    p = case_params('case2')
    t1, v1, t21 = arrival(150.0, p.m, p.x0 - p.x_s_i, p.x_fed)
    sim = Simulator(p)
    sim.advance(t1, 150.0)
    assert sim.state.x == pytest.approx(p.x0, abs=1e-12)
    assert sim.state.v == pytest.approx(v1)
    sim.advance(t21, 150.0)
    assert sim.state.x == pytest.approx(p.x0 + p.x_fed, abs=1e-12)


def test_ramp_profile_and_hold():
    r = ForceLaw('ramp', ramp_rate=1000.0, ramp_limit=150.0)
    assert [r.force(t, 0, 0, 0, 0, 1) for t in (0.0, 0.1, 0.2)] == [0.0, 100.0, 150.0]
    pr = ForceLaw('profile', profile=[(0.0, 0.0), (0.1, 100.0), (0.3, 50.0)])
    assert [pr.force(t, 0, 0, 0, 0, 1) for t in (0.0, 0.05, 0.2, 1.0)] == \
        pytest.approx([0.0, 50.0, 75.0, 50.0])
    assert pr.force(0.2, 0, 0, 0, 0, 4) == 20.0                  # engaged: hold force


def test_bad_laws():
    with pytest.raises(ValueError, match='not one of'):
        ForceLaw('bang-bang')
    with pytest.raises(ValueError, match='geometry'):
        ForceLaw('synchronized')


def test_a_sleeve_past_x0_in_l1_is_no_math_error():
    # a state the plan did not expect (another plant's, in one ROS domain): the laws answer
    from dogclutch_ros.core.control import plant_of, shift_config, ShiftLaw
    p = case_params('case1')
    assert arrival(150.0, p.m, -1e-3, p.x_fed)[:2] == (0.0, 0.0)
    obs = (0.0, p.x0 + 5e-4, 0.0, 0.01, 5.0, 1)
    F = ForceLaw('synchronized', F=150.0, plant=plant(p), latency=0.0).force(*obs)
    assert F == F
    out = ShiftLaw('speed_sync', plant_of(p), shift_config()).command(*obs)
    assert out.F_act == out.F_act and out.T_s == out.T_s
