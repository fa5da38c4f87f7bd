"""The gear side held at constant speed (output: constant_speed): infinite load inertia."""
import math

from conftest import case_params
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
from dogclutch_ros.core import L1, L4, ParameterError, Simulator
from dogclutch_ros.core.control import closed_loop, plant_of, ShiftLaw
import pytest


def held(name='case1', **over):
    return case_params(name, output='constant_speed', **over)


def test_the_gear_keeps_its_speed_through_every_contact():
    p = held(T_s=5.0, T_g=-300.0)                # T_g is unused: the gear is an input
    w_g = p.omega_s0 + p.dw0
    sim = Simulator(p)
    tr = sim.run(0.3)
    assert [t.guard for t in tr][:5] == [1, 8, 1, 8, 1]       # face impacts, as case 1
    for t in tr:
        assert ha.sleeve_gear(t.state, p)[3] == w_g
    assert ha.sleeve_gear(sim.state, p)[3] == w_g


def test_free_flight_turns_the_sleeve_only():
    # dw' = -T_s / J_s: the sleeve's own inertia, whatever J_g and T_g
    p = held(T_s=5.0, T_g=40.0, J_g=1e-3)
    sim = Simulator(p)
    sim.advance(0.01, 0.0, T_s=5.0, T_g=40.0)
    assert sim.state.loc == L1
    assert sim.state.dw == pytest.approx(p.dw0 - 5.0 / p.J_s * 0.01, rel=1e-12)
    assert p.J_red == p.J_s


def test_it_is_the_limit_of_a_heavy_gear():
    # J_g -> infinity: the drag model with J_g = 1e4 kg m^2 (the table's largest) is close
    ref = Simulator(case_params('case1', J_g=1e4)).run(0.5)
    got = Simulator(held()).run(0.5)
    assert [t.guard for t in got] == [t.guard for t in ref]
    for a, b in zip(got, ref):
        assert a.t == pytest.approx(b.t, abs=2e-4)


def test_engaged_the_sleeve_runs_at_the_gear_speed_and_the_teeth_carry_T_s():
    p = held(mu_flank=0.1, start_engaged=True, omega_s0_rpm=100.0, dw0_rpm=50.0)
    s = ha.initial_state(p)
    _, w_s, _, w_g = ha.sleeve_gear(s, p)
    assert s.loc == L4 and w_s == w_g == pytest.approx(150.0 * 2 * math.pi / 60, rel=1e-15)
    u = ha.inputs(p, -10.0, T_s=100.0)
    assert ha.flank_normal(s, p, u) == pytest.approx(100.0 / p.r, rel=1e-12)
    sim = Simulator(p)
    assert not sim.advance(0.05, 20.0, T_s=100.0)            # held by the gear
    assert ha.sleeve_gear(sim.state, p)[1] == w_g


def test_energy_balance_counts_the_work_of_the_held_gear():
    # undamped and frictionless contacts dissipate nothing but at the lock (g10); the
    # figure's balance: W_F + W_Ts + omega_g (J_s dw_s - T_s dt) - dE
    lossless = held(d=0.0, d_t=0.0, mu=0.0, T_s=2.0, t_end=0.1)
    sim, tr, _ = report.simulate(lossless)
    assert tr and all(t.guard != 10 for t in tr)
    work = sim.figures['energy_dissipated_J']
    assert abs(work) < 1e-6 * lossless.J_s * (lossless.dw0 ** 2)
    damped = held()
    sim, tr, _ = report.simulate(damped)
    assert sim.tally.side_impacts > 0 and sim.figures['energy_dissipated_J'] > 0.0


def test_the_shift_laws_see_an_infinite_load_inertia():
    p = held('default', T_g=-50.0)
    P = plant_of(p)
    assert P['J_g'] == math.inf and P['T_g'] == 0.0
    sim = Simulator(p)
    law = ShiftLaw('speed_sync', P)
    closed_loop(sim, law, 1.0)
    assert sim.outcome() == 'engaged' and sim.tally.face_impacts == 0
    assert ha.sleeve_gear(sim.state, p)[3] == p.omega_s0 + p.dw0


def test_a_bad_output_is_refused_in_one_line():
    with pytest.raises(ParameterError, match="'output'"):
        case_params('default', output='brake')
