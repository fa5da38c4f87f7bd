"""
The shift laws (speed_sync, recover, full_shift) in closed loop, and disengagement.

Each law runs offline against the plant with one command per 1 ms tick (closed_loop), as
controller_node and sim_node run in lockstep.
"""
import math

from conftest import case_params
from dogclutch_ros.core import automaton as ha, Simulator
from dogclutch_ros.core.automaton import L1, L2, L4, wrap
from dogclutch_ros.core.control import (closed_loop, ForceLaw, Output, plant_of, shift_config,
                                        SHIFT_MODES, SHIFT_SPECS, ShiftLaw)
from dogclutch_ros.core.params import from_values, ParameterError, RPM, to_values
import pytest

FULL = ['unload', 'pull_out', 'neutral', 'sync', 'push', 'land', 'reload']


class Recorder:
    """A law that remembers every observation and the command it answered it with."""

    def __init__(self, law):
        self.law, self.log = law, []

    def command(self, *obs):
        out = self.law.command(*obs)
        self.log.append((obs, out))
        return out

    def done(self, loc):
        return self.law.done(loc)


def shift(mode, name='default', cfg=None, t_end=2.0, **over):
    """Run ``mode`` on config/<name>.yaml with overrides: (sim, law, transitions, log)."""
    p = case_params(name, t_end=t_end, **over)
    sim = Simulator(p)
    law = ShiftLaw(mode, plant_of(p), shift_config(cfg))
    rec = Recorder(law)
    tr = closed_loop(sim, rec, t_end)
    return sim, law, tr, rec.log


def naive(name='default', **over):
    p = case_params(name, t_end=2.0, **over)
    sim = Simulator(p)
    closed_loop(sim, ForceLaw('constant', F=150.0), 2.0)
    return sim


CASES = [('default', m) for m in SHIFT_MODES] + [
    (c, m) for c in ('case1', 'case2', 'case3') for m in SHIFT_MODES
    if not (c == 'case3' and m == 'recover')]    # case 3 is never blocked: recover is naive


@pytest.mark.parametrize('name,mode', CASES)
def test_every_mode_engages(name, mode):
    sim, law, tr, log = shift(mode, name)
    assert sim.outcome() == 'engaged' and law.done(sim.state.loc)
    assert tr[-1].guard == 10
    cfg = law.cfg
    assert all(abs(F) <= cfg.max_force and abs(T) <= cfg.max_torque for _, (F, T) in log)
    assert all(isinstance(out, Output) for _, out in log)
    if mode != 'recover':                          # timed pushes: no impact at all
        assert sim.tally.face_impacts == 0 and sim.tally.side_impacts == 0


def test_case3_is_possible_for_the_timed_push_only():
    # the underdamped case 3 never engages with the naive push (docs/model.md, cases)
    assert naive('case3').outcome() == 'not_engaged'
    assert shift('speed_sync', 'case3')[0].outcome() == 'engaged'


@pytest.mark.parametrize('dw_rpm', [500.0, 50.0, -50.0, 0.0])
def test_speed_sync_reaches_its_target_before_pushing(dw_rpm):
    sim, law, tr, log = shift('speed_sync', dw0_rpm=dw_rpm)
    names = [ph.name for ph in law.phases]
    assert names == ['sync', 'push', 'land']
    t_push = law.phases[1].t0
    before = [(obs, out) for obs, out in log if obs[0] < t_push - 1e-12]
    assert all(out.F_act == 0.0 for _, out in before)          # no push while syncing
    first = next(obs for obs, _ in log if obs[0] >= t_push - 1e-12)
    target = law.cfg.sync_dw
    assert law.landable() > target                   # the default motor lands 20 rpm
    assert abs(abs(first[4]) - target) <= law.cfg.sync_tol
    if dw_rpm:
        assert math.copysign(1.0, first[4]) == math.copysign(1.0, dw_rpm)  # no pass through 0
    # held there through the push (a_rel = 0), then brought to ~0 for g10 on arrival
    at_x0 = next(obs for obs, _ in log if obs[1] > sim.p.x0)
    assert abs(at_x0[4] - first[4]) < 1e-9
    assert [t.guard for t in tr] == [10]


@pytest.mark.parametrize('dw_rpm', [500.0, 50.0, -50.0])
def test_speed_sync_sizes_the_push_to_meet_x0_mid_window(dw_rpm):
    sim, law, tr, log = shift('speed_sync', dw0_rpm=dw_rpm)
    p, t_push = sim.p, law.phases[1].t0
    (t0, x0_, v0, xi0, dw0, _), out = next((o, c) for o, c in log if o[0] >= t_push - 1e-12)
    F = out.F_act
    assert abs(F - law.cfg.F) < 0.2 * law.cfg.F and v0 == 0.0
    # the plant: a parabola from rest to x0, dw held (a_rel = 0) on the way
    t_arr = math.sqrt(2.0 * p.m * (p.x0 - x0_) / F)
    for (t, x, v, xi_w, dw, loc), _ in log:
        if t_push < t < t_push + t_arr:
            assert x == pytest.approx(x0_ + 0.5 * F / p.m * (t - t0) ** 2, abs=1e-12)
            assert dw == pytest.approx(dw0, abs=1e-9)
    # xi'+ at x0 is the middle of the window of Eq. 12-13
    t21 = (-math.sqrt(2.0 * F / p.m * (p.x0 - x0_)) + math.sqrt(
        2.0 * F / p.m * (p.x0 - x0_ + p.x_fed))) / (F / p.m)
    lo, hi = (0.0, p.Phi_b - dw0 * t21) if dw0 > 0 else (-dw0 * t21, p.Phi_b)
    mid = wrap(xi0 + dw0 * t_arr, p.phi)
    assert lo < mid < hi
    assert mid == pytest.approx(0.5 * (lo + hi), abs=2e-3 * p.Phi_b)


def test_speed_sync_beats_the_constant_push_on_the_default():
    sim = shift('speed_sync')[0]
    ref = naive()
    assert ref.tally.face_impacts >= 1 and ref.tally.side_impacts >= 1
    assert sim.state.t < 0.5 * ref.state.t


@pytest.mark.parametrize('dw_rpm,xi_deg', [(0.0, 33.0), (5.0, 33.0), (0.0, 10.0)])
def test_recover_frees_a_blocked_shift_the_naive_push_leaves_blocked(dw_rpm, xi_deg):
    assert naive(dw0_rpm=dw_rpm, xi0_deg=xi_deg).outcome() == 'blocked'
    sim, law, tr, log = shift('recover', dw0_rpm=dw_rpm, xi0_deg=xi_deg)
    assert sim.outcome() == 'engaged'
    assert [ph.name for ph in law.phases] == ['push', 'recover', 'land']
    # blocked for blocked_time first, then a pulse: the torque acts only from then on
    t_rec = law.phases[1].t0
    stuck = [obs for obs, _ in log if obs[0] < t_rec and obs[5] == L2 and obs[4] == 0.0]
    assert stuck and t_rec - stuck[0][0] == pytest.approx(law.cfg.blocked_time, abs=1e-9)
    assert all(out.T_s == 0.0 for obs, out in log if obs[0] < t_rec)
    assert any(abs(out.T_s) > 0.0 for obs, out in log if obs[0] >= t_rec)
    assert ha.G11 not in [t.guard for t in tr] and tr[-1].guard == 10


def test_recover_is_the_naive_push_while_not_blocked():
    sim = shift('recover')[0]
    ref = naive()
    assert sim.state.t == ref.state.t and sim.tally.face_impacts == ref.tally.face_impacts


def loaded_engaged(**over):
    """Realistic flank friction, engaged at the start, a motor driving against a drag."""
    return dict(name='realistic', start_engaged=True, T_s=20.0, T_g=-2.0, **over)


@pytest.mark.parametrize('T_s,T_g', [(20.0, -2.0), (500.0, -50.0)])
def test_full_shift_reports_every_phase(T_s, T_g):
    kw = loaded_engaged()
    kw.update(T_s=T_s, T_g=T_g)
    sim, law, tr, log = shift('full_shift', kw.pop('name'), **kw)
    assert [ph.name for ph in law.phases] == FULL
    assert law.phases[0].t0 == 0.0
    for a, b in zip(law.phases, law.phases[1:]):
        assert a.t1 == b.t0 and a.t1 >= a.t0             # contiguous, in order
    assert law.phases[-1].t1 is not None and law.done(sim.state.loc)
    times = law.phase_times()
    assert list(times) == FULL and sum(times.values()) == pytest.approx(law.phases[-1].t1)
    assert [t.guard for t in tr] == [ha.G11, 10]        # out of the gear, back in it
    assert log[-1][1].T_s == T_s                        # the drive torque reloaded
    # the pull is held until the unloading has brought mu_flank T / r below it
    p = sim.p
    out = next(obs for obs, _ in log if obs[1] < p.x_f)
    T_then = [o.T_s for obs, o in log if obs[0] < out[0]][-1]
    T_teeth = p.J_red * abs(T_g / p.J_g - T_then / p.J_s)
    assert p.mu_flank * T_teeth / p.r < law.cfg.pull_force
    T_before = p.J_red * abs(T_g / p.J_g - T_s / p.J_s)
    if p.mu_flank * T_before / p.r > law.cfg.pull_force:     # 500 N m: 192 N > 150 N
        assert times['unload'] > 5e-3
    assert sim.tally.face_impacts == 0 and sim.tally.side_impacts == 0
    # out at g11 while pulling, in neutral the motor already synchronizing
    t11 = tr[0].t
    assert law.phases[1].t0 <= t11 <= law.phases[2].t0


def test_full_shift_from_neutral_skips_the_pull_out():
    sim, law, tr, _ = shift('full_shift')
    assert [ph.name for ph in law.phases] == FULL[3:]
    assert sim.outcome() == 'engaged'


def test_full_shift_out_of_the_printed_lock_is_refused():
    p = case_params('default', start_engaged=True, contact='printed')
    with pytest.raises(ParameterError, match="needs 'contact' unilateral"):
        ShiftLaw('full_shift', plant_of(p))


def test_full_shift_runs_on_the_default_without_flank_friction():
    # frictionless flanks hold no pull: the pull-out starts at once, no unloading needed
    sim, law, tr, _ = shift('full_shift', 'default', start_engaged=True)
    assert sim.p.mu_flank == 0.0
    assert [ph.name for ph in law.phases] == FULL and law.done(sim.state.loc)
    assert [t.guard for t in tr] == [ha.G11, 10] and sim.outcome() == 'engaged'
    assert sim.tally.face_impacts == 0 and sim.tally.side_impacts == 0


def test_laws_are_deterministic_and_respect_their_limits():
    cfg = {'max_torque': 50.0, 'max_force': 120.0}
    a = shift('speed_sync', cfg=cfg, dw0_rpm=100.0)
    b = shift('speed_sync', cfg=cfg, dw0_rpm=100.0)
    assert a[3] == b[3] and a[0].state == b[0].state
    assert a[0].outcome() == 'engaged'
    assert max(abs(out.T_s) for _, out in a[3]) == 50.0
    assert max(abs(out.F_act) for _, out in a[3]) <= 120.0
    # a weaker motor synchronizes closer (it must land dw in the insertion) and longer
    assert abs(a[1].dw_t) == pytest.approx(a[1].landable()) and a[1].landable() < 2.0 * RPM
    assert a[1].phase_times()['sync'] > shift('speed_sync', dw0_rpm=100.0)[1].phase_times()[
        'sync']


@pytest.mark.parametrize('name,value,words', [
    ('sync_dw_rpm', math.nan, ['sync_dw_rpm', 'not finite']),
    ('sync_dw_rpm', 0.0, ['sync_dw_rpm', 'out of range', '> 0']),
    ('max_torque', -5.0, ['max_torque', 'N m', 'out of range']),
    ('max_torque', 2e5, ['max_torque', '<= 100000']),
    ('F', math.inf, ['F', 'not finite']),
    ('pull_force', '150', ['pull_force', 'text']),
    ('blocked_time', 0.0, ['blocked_time', '> 0']),
    ('sync_tol_rpm', 30.0, ['sync_tol_rpm', 'sync_dw_rpm = 20']),
    ('bogus', 1.0, ['unknown', 'bogus']),
])
def test_bad_parameters_are_refused_in_one_line(name, value, words):
    with pytest.raises(ParameterError) as e:
        shift_config({name: value})
    msg = str(e.value)
    assert '\n' not in msg
    for w in words:
        assert w in msg


def test_every_shift_default_is_valid_and_in_si():
    c = shift_config()
    for s in SHIFT_SPECS:
        shift_config({s.name: s.default})
    assert c.sync_dw == pytest.approx(20.0 * RPM)
    p = case_params('default')
    with pytest.raises(ParameterError, match="'sync_tau'.*tick"):
        ShiftLaw('speed_sync', plant_of(p, tick=2e-3), c)
    with pytest.raises(ParameterError, match="'max_torque' = 1 N m is too small"):
        ShiftLaw('speed_sync', plant_of(case_params('default', T_g=-1.0)),
                 shift_config({'max_torque': 1.0}))
    with pytest.raises(ValueError, match="plant's"):
        ShiftLaw('speed_sync', {'x0': 0.01})
    with pytest.raises(ValueError, match='not one of'):
        ShiftLaw('constant', plant_of(p))
    with pytest.raises(ValueError, match='use ShiftLaw'):
        ForceLaw('speed_sync')


# --- the plant: an engaged start, and the way out of l4 -----------------------------------

def test_start_engaged_is_l4_with_momentum_kept():
    p = case_params('realistic', start_engaged=True, omega_s0_rpm=100.0, dw0_rpm=50.0)
    s = ha.initial_state(p)
    assert s.loc == L4 and s.x == p.x_f and s.v == 0.0 and s.dw == 0.0
    _, w_s, _, w_g = ha.sleeve_gear(s, p)
    J = p.J_s + p.J_g
    assert w_s == w_g == pytest.approx((p.J_s * 100.0 + p.J_g * 150.0) * RPM / J)
    assert wrap(s.xi, p.phi) == pytest.approx(0.5 * p.Phi_b)   # 33 deg is on a tooth
    inside = ha.initial_state(case_params('realistic', start_engaged=True, xi0_deg=39.0))
    assert inside.xi == pytest.approx(39.0 * math.pi / 180)   # 3 deg: in the gap, kept
    assert ha.penetration(inside, p) == (0.0, 0.0)
    assert to_values(p)['start_engaged'] is True and from_values(to_values(p)) == p
    with pytest.raises(ParameterError, match='true or false'):
        from_values({'start_engaged': 1})


def test_an_engaged_start_stays_engaged_without_a_pull():
    p = case_params('realistic', start_engaged=True, T_s=100.0)
    sim = Simulator(p)
    assert not sim.advance(0.1, 20.0, T_s=100.0)
    assert sim.state.loc == L4 and sim.outcome() == 'engaged'


def limit(p, T_s):
    """Pull [N] flank friction holds engaged under T_s alone: mu_flank J_red T_s / (J_s r)."""
    return p.mu_flank * p.J_red * abs(T_s) / (p.J_s * p.r)


def test_a_loaded_clutch_holds_a_small_pull_and_comes_out_once_unloaded():
    p = case_params('realistic', start_engaged=True)
    sim = Simulator(p)
    T0, F = 100.0, -10.0                       # holds below 19.2 N at 100 N m
    assert limit(p, T0) > -F
    for _ in range(50):                         # held: not a micrometre
        assert not sim.advance(1e-3, F, T_s=T0)
    assert sim.state.x == p.x_f and sim.state.loc == L4
    # unload at 1000 N m/s: the sleeve breaks loose in the first tick below the limit
    T, tr, moved_at = T0, [], None
    while not tr:
        T -= 1.0
        tr = sim.advance(1e-3, F, T_s=T)
        if moved_at is None and sim.state.x < p.x_f:
            moved_at = T
            assert limit(p, T) < -F <= limit(p, T + 1.0)
    assert [(t.src, t.dst, t.guard) for t in tr] == [(L4, L1, ha.G11)]
    assert tr[0].state.x == pytest.approx(p.x0) and tr[0].state.v < 0.0
    assert tr[0].state.dw == 0.0                 # leaves with the speeds it was locked at


def test_a_pull_out_then_a_push_engages_again():
    p = case_params('realistic', start_engaged=True)
    sim = Simulator(p)
    tr = sim.advance(0.2, -150.0)
    assert [t.guard for t in tr] == [ha.G11] and sim.state.loc == L1
    closed_loop(sim, ForceLaw('constant', F=150.0), sim.state.t + 1.0)
    assert sim.outcome() == 'engaged'


def test_closed_loop_gives_a_force_law_the_plants_torques():
    # sim_node's inputs while a command names no torque are the parameters' T_s, T_g
    p = case_params('default', T_s=3.0, T_g=-1.0, dw0_rpm=0.0, xi0_deg=2.0)
    sim = Simulator(p)
    closed_loop(sim, ForceLaw('constant', F=0.0), 0.01)
    ref = Simulator(p)
    ref.advance(0.01, 0.0, T_s=3.0, T_g=-1.0)
    assert sim.state.dw == pytest.approx(ref.state.dw, rel=1e-12)
    assert sim.state.dw == pytest.approx((-1.0 / p.J_g - 3.0 / p.J_s) * 0.01, rel=1e-9)


def test_the_shipped_shift_file_runs_the_whole_shift():
    import os
    from conftest import CONFIG
    from dogclutch_ros.core.param_file import node_values
    path = os.path.join(CONFIG, 'shift.yaml')
    assert node_values(path, '/controller_node')['mode'] == 'full_shift'
    p = case_params('shift')
    assert p.start_engaged and p.mu_flank > 0.0 and p.T_g < 0.0
    sim, law, tr, _ = shift('full_shift', 'shift')
    assert [ph.name for ph in law.phases] == FULL and sim.outcome() == 'engaged'


def test_a_non_finite_observation_is_refused_not_answered():
    p = case_params('default')
    law = ShiftLaw('speed_sync', plant_of(p))
    law.command(0.0, p.x_s_i, 0.0, 0.1, 5.0, L1)
    with pytest.raises(ValueError, match='dw = nan rad/s is not finite'):
        law.command(1e-3, p.x_s_i, 0.0, 0.1, math.nan, L1)
    with pytest.raises(ValueError, match='x = inf m'):
        law.command(1e-3, math.inf, 0.0, 0.1, 5.0, L1)
    assert [ph.name for ph in law.phases] == ['sync']


@pytest.mark.parametrize('dw_rpm', [0.0, 5.0, 50.0, 500.0])
def test_speed_sync_beats_the_naive_push_over_a_pitch(dw_rpm):
    # bench_shift's claim on 6 angles: fewer face impacts, no blocked shift, shorter time
    n, naive_t, sync_t, naive_face, naive_blocked = 6, [], [], 0, 0
    for i in range(n):
        over = {'dw0_rpm': dw_rpm, 'xi0_deg': 36.0 * i / n}
        ref = naive(**over)
        sim = shift('speed_sync', **over)[0]
        assert sim.outcome() == 'engaged' and sim.tally.face_impacts == 0
        naive_face += ref.tally.face_impacts
        naive_blocked += ref.outcome() == 'blocked'
        sync_t.append(sim.state.t)
        if ref.outcome() == 'engaged':
            naive_t.append(ref.state.t)
    assert naive_face > 0
    if dw_rpm < 50.0:
        assert naive_blocked >= n // 2
    else:
        assert sorted(sync_t)[n // 2] < sorted(naive_t)[n // 2]
