"""
`dogclutch fit` on synthetic rigs: known parameters come back inside their intervals.

The rigs are the paper's cases stepped at 1 kHz like sim_node, with encoder noise and
quantisation (rig.Noise defaults), written offline with the bag writer.  Each fit frees
k, d, mu, d_t and J_s together, starts 10 % off the truth, and has one short bag
(fitcases.T_END) with its own xi0 and dw0 as nuisances.
"""
import io
import json
import math
import os
import subprocess
import sys
import time

from conftest import ROOT
from dogclutch_ros.bag import BagError, BagWriter
from dogclutch_ros.core.params import load_file, SPEC
from dogclutch_ros.interface import QoS
from dogclutch_ros.rig import Noise, write_synthetic
from fitcases import covered, FREE, synth_fit
import pytest

SEEDS = range(10)


@pytest.fixture(scope='module')
def fits(tmp_path_factory):
    cache = {}

    def get(case):
        if case not in cache:
            d = tmp_path_factory.mktemp(case)
            cache[case] = [synth_fit(case, seed, str(d)) for seed in SEEDS]
        return cache[case]
    return get


@pytest.mark.parametrize('case', ['case1', 'case2', 'case3'])
def test_truth_inside_the_intervals_in_9_of_10_seeds(fits, case):
    runs = fits(case)
    for name in FREE:
        hits = sum(covered(p, r, name) for p, r in runs)
        assert hits >= 9, f'{case}: {name} inside its 95 % interval in {hits} of 10 seeds'


def test_a_parameter_without_influence_is_reported_not_identifiable(fits):
    for p, r in fits('case2'):                 # case 2 never touches the face
        mu = r['free']['mu']
        assert not mu['identifiable'] and mu['reason'] == 'no influence on the features'
        # its interval is its whole range in the parameter table
        assert mu['ci95'] == [SPEC['mu'].lo, SPEC['mu'].hi] and mu['value'] == pytest.approx(0.11)
    hits = sum(r['free']['mu']['identifiable'] for p, r in fits('case1'))
    assert hits >= 9, f'case 1 (a long rest on the face): mu identified in {hits} of 10'


def _dogclutch(*args):
    return subprocess.run([sys.executable, '-m', 'dogclutch_ros.cli', *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=900)


def test_fit_end_to_end_writes_json_plot_and_a_params_file(tmp_path):
    bag = str(tmp_path / 'rig')
    p = load_file(os.path.join(ROOT, 'config', 'case2.yaml'))
    from conftest import case_params
    write_synthetic(bag, case_params('case2'), 0.08, seed=3)
    out = tmp_path / 'fit'
    r = _dogclutch('fit', bag, '--free', 'd_t,J_s', '--params', 'config/case2.yaml',
                   '--out', str(out), '--xi0-grid', '12', '--json')
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert set(res['free']) == {'d_t', 'J_s'}
    assert abs(res['free']['J_s']['value'] / p['J_s'] - 1) < 0.05
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith('fit [')]
    assert 2 <= len(lines) <= 12 and lines[-1].startswith('fit [' + '#' * 30)
    for f in ('fit.json', 'residuals.png', 'fitted.yaml'):
        assert (out / f).stat().st_size > 0
    fitted = load_file(str(out / 'fitted.yaml'))
    assert fitted['d_t'] == pytest.approx(res['free']['d_t']['value'])
    r = _dogclutch('simulate', '--params', str(out / 'fitted.yaml'), '--json', '--t-end', '0.05')
    assert r.returncode == 0, r.stderr


def _bag_with(path, topics):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    w = BagWriter(path)
    for topic in topics:
        if topic == '/joint_states':
            cid = w.add_topic(topic, 'sensor_msgs/msg/JointState', QoS().rosbag2())
            for i in range(20):
                w.write(cid, serialize_message(JointState(name=['sleeve_axial', 'sleeve'],
                                                          position=[0.0, 0.0],
                                                          velocity=[0.0, 0.0])), i * 1000000)
        else:
            cid = w.add_topic(topic, 'std_msgs/msg/Float64', QoS().rosbag2())
            w.write(cid, serialize_message(Float64(data=150.0)), 0)
    w.close()


@pytest.mark.parametrize('make, words', [
    (lambda d: _bag_with(d, ['/actuator_force']), '0 /joint_states messages'),
    (lambda d: _bag_with(d, ['/joint_states', '/actuator_force']), 'needs sleeve_axial'),
    (lambda d: os.makedirs(d) or open(os.path.join(d, 'x.mcap'), 'wb').write(b'junk' * 9),
     'not an MCAP file'),
    (lambda d: None, 'no such bag'),
])
def test_a_bag_without_what_a_fit_needs_is_one_line_and_exit_2(tmp_path, make, words):
    bag = str(tmp_path / 'bad')
    make(bag)
    r = _dogclutch('fit', bag, '--free', 'k', '--quiet')
    assert r.returncode == 2
    assert r.stderr.count('\n') == 1 and words in r.stderr and 'Traceback' not in r.stderr


def test_synthetic_rig_is_what_the_model_gives_without_noise(tmp_path):
    from conftest import case_params
    from dogclutch_ros import fit
    p = case_params('case1')
    write_synthetic(str(tmp_path / 'b'), p, 0.05, Noise(0, 0, 0, 0, 0, 0, 0))
    bag = fit.prepare(str(tmp_path / 'b'), p)
    m = fit.simulate(p, bag)
    for a, b in ((bag.rec.x, m.x), (bag.rec.v, m.v), (bag.rec.w_g, m.w_g)):
        assert list(a) == pytest.approx(list(b), rel=1e-9, abs=1e-12)
    assert len(bag.rec.t) == 50 and bag.rec.t[0] == pytest.approx(1e-3)


def test_shaft_torques_in_joint_commands_are_replayed_with_the_force(tmp_path):
    """A bag of joint_states and joint_commands only (no actuator_force): T_s, T_g are inputs."""
    from conftest import case_params
    from dogclutch_ros import fit
    p = case_params('case2')                 # its file has T_s = T_g = 0

    def torque(t):                           # motor and drag, changed at 50 ms
        return (10.0, -1.0) if t < 0.05 - 1e-9 else (-5.0, 0.5)
    bag = write_synthetic(str(tmp_path / 'rig'), p, 0.12, seed=5, torque=torque,
                          commands=True)
    start = p.replace(d_t=p.d_t / 1.1, J_s=p.J_s * 1.1, xi0=p.xi0 + 0.1 * math.pi / 180)
    r = fit.fit(start, ['d_t', 'J_s'], [bag], xi0_grid=0, progress=False)
    assert r['bags'][0]['torques'] == 'commands'
    assert r['residual_variance'] < 3.0
    for name in ('d_t', 'J_s'):
        assert covered(p, r, name), (name, r['free'][name])
    # the same bag replayed with the parameter file's zero torques does not fit
    r = fit.fit(start, ['d_t', 'J_s'], [bag], xi0_grid=0, progress=False,
                torque_source='params')
    assert r['bags'][0]['torques'] == 'params' and r['residual_variance'] > 3.0


def test_torques_asked_from_a_bag_without_them_is_a_bag_error(tmp_path):
    from conftest import case_params
    from dogclutch_ros import rig
    from dogclutch_ros.bag import BagError
    bag = write_synthetic(str(tmp_path / 'rig'), case_params('case2'), 0.02)
    assert rig.load(bag).torques == 'params'
    with pytest.raises(BagError, match='no /joint_commands with sleeve or gear efforts'):
        rig.load(bag, 'commands')
    assert rig.load(bag, 'efforts').T_s is not None       # sim_node's contact torques


@pytest.mark.skipif('mu_flank' not in SPEC, reason='a core without flank friction')
def test_flank_friction_is_fitted_from_the_same_features(tmp_path):
    """mu_flank slows the sliding sleeve in each side contact: it shows in the axial samples."""
    from conftest import case_params
    from dogclutch_ros import fit
    p = case_params('case2', mu_flank=0.05)
    for seed in range(3):
        bag = write_synthetic(str(tmp_path / f'rig{seed}'), p, 0.12, seed=seed)
        start = p.replace(d_t=p.d_t / 1.1, mu_flank=0.055, xi0=p.xi0 + 0.1 * math.pi / 180)
        r = fit.fit(start, ['d_t', 'mu_flank'], [bag], xi0_grid=0, progress=False)
        v = r['free']['mu_flank']
        assert v['identifiable'] and covered(p, r, 'mu_flank'), (seed, v)
        assert v['ci95'][1] - v['ci95'][0] < 0.3 * p.mu_flank


MS = 1_000_000                   # ns


def _sim_node_bag(path, commands, applied, ticks=12):
    """
    Write a recording in sim_node's layout: 1 ms ticks, ``joint_states`` at each tick's end.

    ``commands``: (t [ns], F, T_s, T_g) on joint_commands, recorded when taken;
    ``applied``: (stamp [ns], F, T_s, T_g) on applied_inputs, what the plant held from the
    tick beginning at the stamp (sim_node publishes a change only).
    """
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    w = BagWriter(path)
    cid = {t: w.add_topic(t, 'sensor_msgs/msg/JointState', QoS().rosbag2())
           for t in ('/joint_states', '/joint_commands', '/applied_inputs')}
    joints = ['sleeve_axial', 'sleeve', 'gear']
    msgs = []
    for topic, rows in (('/joint_commands', commands), ('/applied_inputs', applied)):
        for t, *effort in rows:
            m = JointState(name=joints, effort=[float(e) for e in effort])
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
            msgs.append((t, topic, m))
    for i in range(1, ticks + 1):
        msgs.append((i * MS, '/joint_states', JointState(
            name=joints, position=[1e-5 * i, 0.01 * i, 0.0], velocity=[0.01, 10.0, 0.0],
            effort=[150.0, 0.0, 0.0])))
    for t, topic, m in sorted(msgs, key=lambda m: m[0]):      # in log-time order
        w.write(cid[topic], serialize_message(m), t)
    w.close()
    return path


def test_a_sim_node_bag_is_fitted_on_the_torques_its_plant_held_not_the_commands(tmp_path):
    """A refused and a timed-out command: the fit takes applied_inputs, as replay does."""
    from dogclutch_ros import replay, rig
    # 10 N m taken at 0; 20000 N m at 4 ms refused (over max_torque 1e4: 10 held); the last
    # command times out (command_timeout 7.5 ms), the idle inputs (0 N m) hold from 8 ms
    bag = _sim_node_bag(str(tmp_path / 'sim'),
                        commands=[(0, 150, 10, -1), (4 * MS, 150, 2e4, -1)],
                        applied=[(0, 150, 10, -1), (8 * MS, 0, 0, 0)])
    rec = rig.load(bag)
    held = [10.0] * 8 + [0.0] * 4                      # over the ticks from 0, 1, ... 11 ms
    assert rec.torques == 'applied'
    assert list(rec.T_s) == held and list(rec.T_g) == [-1.0] * 8 + [0.0] * 4
    # the one reader of recorded torques (replay, simulate --force-from) takes the same
    assert [h[3] for h in replay.force_history(bag).ticks] == held
    # what the controller commanded, when asked for
    rec = rig.load(bag, 'commands')
    assert rec.torques == 'commands' and list(rec.T_s) == [10.0] * 4 + [2e4] * 8
    # a rig's bag has no applied_inputs: asked for them, one line says so
    rig_bag = _sim_node_bag(str(tmp_path / 'rig'), commands=[(0, 150, 10, -1)], applied=[])
    assert rig.load(rig_bag).torques == 'commands'
    with pytest.raises(BagError, match='no /applied_inputs'):
        rig.load(rig_bag, 'applied')
    r = _dogclutch('fit', rig_bag, '--free', 'k', '--torques', 'applied', '--quiet')
    assert r.returncode == 2 and r.stderr.count('\n') == 1 and 'no /applied_inputs' in r.stderr


def test_the_progress_bar_ends_at_the_runs_made_not_the_budget():
    from dogclutch_ros import fit
    # a fit that converges before its budget said '2121/2121 model runs' having run 415
    stream = io.StringIO()
    tick = fit._progress_bar(2121, time.monotonic(), stream)
    for n in (1, 213, 415):
        tick(n)
    tick(415, done=True)
    last = stream.getvalue().splitlines()[-1]
    assert '415/415 model runs' in last and '#' * 30 in last, stream.getvalue()
    assert '2121/2121' not in stream.getvalue()


def test_commands_naming_the_shafts_without_their_efforts_leave_the_files_torques(tmp_path):
    # a rig commanding the force alone, its message naming all three joints
    bag = _sim_node_bag(str(tmp_path / 'rig'), commands=[(0, 150)], applied=[])
    from dogclutch_ros import rig
    assert rig.load(bag).torques == 'params'


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_progress_bar_on_a_terminal_clears_what_a_longer_line_left():
    from dogclutch_ros import fit
    stream = _Terminal()
    tick = fit._progress_bar(2121, time.monotonic(), stream)
    tick(213)
    tick(415, done=True)
    assert stream.getvalue().endswith('/s\x1b[K\n'), repr(stream.getvalue())
