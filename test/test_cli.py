"""``dogclutch simulate`` as a user runs it: the console script in the environment."""
import csv
import json
import os
import re
import subprocess
import sys

from conftest import CONFIG
import pytest

EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')


def run(*args):
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=120)


def test_json_summary_case2():
    r = run('simulate', '--params', os.path.join(CONFIG, 'case2.yaml'), '--json')
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ('outcome', 't_engaged', 'transitions', 'face_impacts', 'side_impacts',
                'peak_face_force_N', 'peak_side_torque_Nm'):
        assert key in out
    assert out['outcome'] == 'engaged' and out['face_impacts'] == 0
    assert out['transitions'][0] == {'t': pytest.approx(0.0298, abs=1e-4), 'from': 1, 'to': 3,
                                     'guard': 2}
    assert out['transitions'][-1]['guard'] == 10
    assert out['t_engaged'] == out['transitions'][-1]['t']


def test_human_summary_csv_and_plot(tmp_path):
    c, png = tmp_path / 'c1.csv', tmp_path / 'c1.png'
    r = run('simulate', '--params', os.path.join(CONFIG, 'case1.yaml'), '--csv', str(c),
            '--plot', str(png))
    assert r.returncode == 0, r.stderr
    assert 'engaged at' in r.stdout and 'face impacts 3' in r.stdout
    with open(c) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ['t', 'x_s', 'v_s', 'theta_s', 'omega_s', 'theta_g', 'omega_g',
                             'xi_wrapped', 'dw', 'F_act', 'F_c', 'T_c', 'location', 'guard',
                             'stage']
    assert {r['guard'] for r in rows} >= {'1', '6', '2', '7', '3', '10'}
    assert rows[-1]['location'] == '4' and rows[-1]['stage'] == '4'
    times = [float(r['t']) for r in rows]
    assert times == sorted(set(times)), 'a time twice: a row repeated'    # the last was
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_missing_output_folders_are_made_as_sweep_out_makes_them(tmp_path, capsys):
    # the README's `--plot out/case2.png` on a fresh clone, where out/ does not exist yet
    fresh = tmp_path / 'fresh'
    args = ('simulate', '--params', os.path.join(CONFIG, 'case2.yaml'), '--t-end', '0.05')
    code, _, err = _in_process(capsys, *args, '--plot', str(fresh / 'out' / 'case2.png'),
                               '--csv', str(fresh / 'a' / 'b' / 't.csv'),
                               '--figures-csv', str(fresh / 'f' / 'f.csv'))
    assert code == 0, err
    assert {p.relative_to(fresh).as_posix() for p in fresh.rglob('*.*')} == {
        'out/case2.png', 'a/b/t.csv', 'f/f.csv'}
    code, _, err = _in_process(capsys, 'replay', _recording(tmp_path / 'bag'),
                               '--csv', str(tmp_path / 'r' / 'r.csv'))
    assert code == 0 and (tmp_path / 'r' / 'r.csv').exists(), err
    # a path through a file, or a folder, cannot be written: one line before any work
    (tmp_path / 'file').write_text('')
    for path, words in ((tmp_path / 'file' / 'x.png', 'is a file, not a folder'),
                        (tmp_path / 'r', 'a folder, not a file')):
        code, out, err = _in_process(capsys, *args, '--plot', str(path))
        assert code == 2 and words in err and not out and len(err.splitlines()) == 1, err


def test_t_end_limits_the_run():
    r = run('simulate', '--params', os.path.join(CONFIG, 'case1.yaml'), '--t-end', '0.05',
            '--json')
    out = json.loads(r.stdout)
    assert out['outcome'] == 'not_engaged' and out['t_end'] == pytest.approx(0.05)


@pytest.mark.parametrize('body,words', [
    ('sim_node:\n  ros__parameters:\n    m: -6.0\n', ["'m'", '-6', '>= 0.001']),
    ('sim_node:\n  ros__parameters:\n    Phi_b_deg: 90.0\n', ["'Phi_b_deg'", 'pitch']),
    ('sim_node:\n  ros__parameters:\n    dw0_rpm: .nan\n', ["'dw0_rpm'", 'not finite']),
    ('just text', ['ros__parameters']),
    ('/**:\n  ros__parameters:\n    muu: 0.2\n    m: 6.0\n', ["'muu'", "did you mean 'mu'"]),
])
def test_bad_parameter_file_is_one_clear_line(tmp_path, body, words):
    f = tmp_path / 'bad.yaml'
    f.write_text(body)
    r = run('simulate', '--params', str(f))
    assert r.returncode == 2
    assert 'Traceback' not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    for w in words:
        assert w in r.stderr


def test_missing_file():
    r = run('simulate', '--params', '/nonexistent/p.yaml')
    assert r.returncode == 2 and 'cannot read' in r.stderr


def _in_process(capsys, *args):
    from dogclutch_ros import cli
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_demo_mode_is_one_of_the_controller_modes_and_stays_in_out(tmp_path):
    r = run('demo', '--mode', 'constant/../../x', '--out', str(tmp_path / 'out'),
            '--timeout', '20')
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert '--mode' in r.stderr and 'synchronized' in r.stderr
    assert not (tmp_path / 'x').exists() and not (tmp_path / 'out').exists()


@pytest.mark.parametrize('cmd,key,typo,like', [
    ('demo', '    mode: constant', '    mdoe: constant', 'mode'),     # the controller's
    ('demo', '    mu: 0.1', '    muu: 0.1', 'mu'),                    # the plant's
    ('replay', '    mu: 0.1', '    muu: 0.1', 'mu')])
def test_a_typo_in_a_parameter_file_is_one_line_before_any_work(tmp_path, cmd, key, typo, like):
    """A name no table of the section's node knows: refused, with the name it is near."""
    f = tmp_path / 'typo.yaml'
    text = open(os.path.join(CONFIG, 'default.yaml')).read()
    assert key + ' ' in text or key + '\n' in text
    f.write_text(text.replace(key, typo, 1))
    args = (['demo', '--out', str(tmp_path / 'out')] if cmd == 'demo'
            else ['replay', str(tmp_path / 'nothing')])
    r = run(*args, '--params', str(f))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert repr(typo.split(':')[0].strip()) in r.stderr and f"did you mean '{like}'" in r.stderr
    assert not (tmp_path / 'out').exists()


def test_unknown_plot_format_is_one_line_before_any_work(tmp_path):
    c = tmp_path / 'c.csv'
    r = run('simulate', '--params', os.path.join(CONFIG, 'case2.yaml'), '--csv', str(c),
            '--plot', str(tmp_path / 'x.xyz'))
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and '.xyz' in r.stderr and '.png' in r.stderr
    assert not c.exists()


@pytest.mark.parametrize('cmd', ['replay', 'sweep'])
def test_bad_outputs_refused_before_any_work(tmp_path, capsys, cmd):
    (tmp_path / 'file').write_text('')
    args = ['replay', str(tmp_path / 'no-bag-needed'), '--plot', str(tmp_path / 'p.xyz')] \
        if cmd == 'replay' else ['sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                                 '--dw-rpm', '0:100:2', '--out', str(tmp_path / 'file')]
    code, _, err = _in_process(capsys, *args)
    assert code == 2 and ('.xyz' in err if cmd == 'replay' else 'not a folder' in err), err


def _recording(path):
    """Write a minimal sim_node-like bag: two ticks and one transition."""
    from dogclutch_ros.bag import BagWriter
    from dogclutch_ros.interface import QoS
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import UInt8
    w = BagWriter(str(path))
    cid = {t: w.add_topic(t, ty, QoS().rosbag2()) for t, ty in (
        ('/joint_states', 'sensor_msgs/msg/JointState'), ('/location', 'std_msgs/msg/UInt8'),
        ('/guard', 'std_msgs/msg/UInt8'))}
    for i in (1, 2):
        js = JointState(position=[0.001 * i, 0.0, 0.0], velocity=[0.1, 0.0, 0.0],
                        effort=[150.0])
        w.write(cid['/joint_states'], serialize_message(js), i * 1_000_000)
    w.write(cid['/location'], serialize_message(UInt8(data=3)), 2_000_000)
    w.write(cid['/guard'], serialize_message(UInt8(data=2)), 2_000_000)
    w.close()
    return str(path)


@pytest.mark.parametrize('name,magic', [('plotfile', b'\x89PNG'), ('fig.svg', b'<?xml'),
                                        ('fig.PNG', b'\x89PNG')])
def test_plot_is_written_at_exactly_the_given_path(tmp_path, capsys, name, magic):
    bag = _recording(tmp_path / 'bag')
    for cmd in (['simulate', '--params', os.path.join(CONFIG, 'case2.yaml'), '--t-end', '0.002'],
                ['replay', bag]):
        d = tmp_path / cmd[0]
        d.mkdir()
        code, _, err = _in_process(capsys, *cmd, '--plot', str(d / name))
        assert code == 0, err
        assert os.listdir(d) == [name] and (d / name).read_bytes().startswith(magic)


@pytest.mark.parametrize('t_end', [0.0, 60.0])
def test_a_file_sim_node_runs_is_taken_by_every_tool(tmp_path, capsys, t_end):
    # sim_node runs t_end 0 (until stopped) and 60 s; replay, fit and demo do not run the
    # model to t_end and take the file; simulate and sweep apply --t-end before checking
    text = open(os.path.join(CONFIG, 'case2.yaml')).read()
    for name, v in (('t_end', t_end), ('x_s_i', 0.0009125), ('v_s0', 0.075), ('dw0_rpm', 0.0)):
        text = re.sub(rf'\n    {name}: [^ \n]*', f'\n    {name}: {v!r}', text)  # _recording's
    params = tmp_path / 'node.yaml'
    params.write_text(text)
    code, out, err = _in_process(capsys, 'replay', _recording(tmp_path / 'bag'),
                                 '--params', str(params))
    assert code == 0 and 'side impacts 1' in out, err
    from dogclutch_ros import demo
    demo.prepare(str(params), str(tmp_path / 'out' / 'run'), 'constant')    # no refusal
    sweep = ('sweep', '--samples', '1', '--workers', '1', '--no-figures',
             '--out', str(tmp_path / 'sw'))
    for cmd in (('simulate',), sweep):
        code, out, err = _in_process(capsys, *cmd, '--params', str(params), '--t-end', '0.01')
        assert code == 0, err
        code, _, err = _in_process(capsys, *cmd, '--params', str(params))
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        why = 'run until stopped' if t_end == 0.0 else 'longer than an offline run goes'
        assert f'parameter t_end = {t_end:g} s in {params}' in err and why in err, err
        assert '0 < t_end <= 10 s' in err and 'pass --t-end S' in err, err


def test_a_closed_output_pipe_ends_quietly(tmp_path):
    # `dogclutch replay BAG | head -1`: the reader is gone before the output is written;
    # the command ends as a Unix tool ends by SIGPIPE (exit 141), with nothing on stderr
    bag = _recording(tmp_path / 'bag')
    sweep = ['sweep', '--params', os.path.join(CONFIG, 'case2.yaml'), '--samples', '1',
             '--workers', '1', '--no-figures', '--out', str(tmp_path / 'sw')]
    for args in (['replay', bag], ['simulate', '--t-end', '0.01'], sweep):
        r_out, w_out = os.pipe()
        os.close(r_out)                                 # closed before anything is written
        p = subprocess.Popen([EXE, *args], stdout=w_out, stderr=subprocess.PIPE)
        os.close(w_out)
        err = p.communicate(timeout=120)[1].decode()
        assert p.returncode == 141 and 'rror' not in err, (args, p.returncode, err)
    # both closed (2>&1 | head): the progress bar on stderr meets it first
    r_out, w_out = os.pipe()
    os.close(r_out)
    p = subprocess.Popen([EXE, *sweep], stdout=w_out, stderr=w_out)
    os.close(w_out)
    assert p.wait(timeout=120) == 141


def test_a_csv_to_standard_output_leaves_the_summary_to_stderr(tmp_path):
    # `--csv -`: the rows a file would hold on stdout, nothing else there; one dash at a time
    bag = _recording(tmp_path / 'bag')
    case2 = ('--params', os.path.join(CONFIG, 'case2.yaml'), '--t-end', '0.01')
    for cmd in (('simulate', *case2, '--dt-out', '1e-3'), ('replay', bag)):
        f = tmp_path / f'{cmd[0]}.csv'
        r = run(*cmd, '--csv', str(f))
        assert r.returncode == 0 and f'trajectory written to {f}' in r.stdout, r.stderr
        r = run(*cmd, '--csv', '-')
        assert r.returncode == 0 and r.stdout == f.read_text(), r.stderr
        assert 'side impacts' in r.stderr and 'written' not in r.stderr, r.stderr
        fig = tmp_path / f'{cmd[0]}.fig.csv'
        run(*cmd, '--figures-csv', str(fig))
        r = run(*cmd, '--figures-csv', '-', '--json')
        assert r.stdout == fig.read_text() and json.loads(r.stderr), r.stderr
        for bad, words in ((('--plot', '-'), 'a plot is written to a file'),
                           (('--csv', '-', '--figures-csv', '-'), 'one CSV')):
            r = run(*cmd, *bad)
            assert r.returncode == 2 and not r.stdout and words in r.stderr, r.stderr
            assert len(r.stderr.splitlines()) == 1 and not os.path.exists('-'), r.stderr


def test_replay_says_what_it_wrote(tmp_path, capsys):
    bag = _recording(tmp_path / 'bag')
    c, png, fig = tmp_path / 'r.csv', tmp_path / 'r.png', tmp_path / 'f.csv'
    code, out, err = _in_process(capsys, 'replay', bag, '--csv', str(c), '--plot', str(png),
                                 '--figures-csv', str(fig))
    assert code == 0, err
    for what, path in (('trajectory', c), ('plot', png), ('figures', fig)):
        assert f'  {what} written to {path}' in out.splitlines() and path.exists(), out


@pytest.mark.parametrize('option,value,words', [
    ('--rate', 'nan', 'not a positive, finite speed factor'),
    ('--rate', 'inf', 'not a positive, finite speed factor'),
    ('--rate', '0', 'not a positive, finite speed factor'),
    ('--delay', '-1', 'not a finite number of seconds >= 0'),
    ('--delay', 'nan', 'not a finite number of seconds >= 0')])
def test_replay_playback_options_are_checked_in_one_line(tmp_path, capsys, option, value,
                                                         words):
    code, out, err = _in_process(capsys, 'replay', _recording(tmp_path / 'bag'), '--publish',
                                 option, value)
    assert code == 2 and not out, err
    assert err.strip() == f'dogclutch: error: {option} {value} is {words}'


def test_force_from_names_itself_in_every_refusal(tmp_path, capsys):
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    (tmp_path / 'folder').mkdir()
    for bag in (tmp_path / 'missing', empty, tmp_path / 'folder'):
        code, out, err = _in_process(capsys, 'simulate', '--force-from', str(bag), '--params',
                                     os.path.join(CONFIG, 'case2.yaml'))
        assert code == 2 and not out and len(err.splitlines()) == 1, err
        assert err.startswith(f'dogclutch: error: --force-from: {bag}'), err


def test_a_csv_to_a_closed_standard_output_is_one_line(tmp_path):
    # `dogclutch simulate --csv - >&-`: no stdout at all (sys.stdout is None), refused up front
    case2 = ('--params', os.path.join(CONFIG, 'case2.yaml'), '--t-end', '0.01')
    for cmd in (('simulate', *case2), ('replay', _recording(tmp_path / 'bag'))):
        for opt in ('--csv', '--figures-csv'):
            r = subprocess.run([EXE, *cmd, opt, '-'], stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: os.close(1), timeout=120)
            assert r.returncode == 2, r.stderr
            assert r.stderr.splitlines() == [f'dogclutch: error: {opt} -: standard output is '
                                             'closed'], r.stderr


def test_a_closed_stderr_leaves_the_csv_alone_on_standard_output(tmp_path):
    # `--csv - 2>&-`: the summary (and a damaged bag's warning) is lost, not printed on stdout
    bag = _recording(tmp_path / 'bag')
    case2 = ('--params', os.path.join(CONFIG, 'case2.yaml'), '--t-end', '0.01')
    for cmd in (('simulate', *case2, '--dt-out', '1e-3'), ('replay', bag)):
        f = tmp_path / f'{cmd[0]}.csv'
        assert run(*cmd, '--csv', str(f)).returncode == 0
        r = subprocess.run([EXE, *cmd, '--csv', '-'], stdout=subprocess.PIPE, text=True,
                           preexec_fn=lambda: os.close(2), timeout=120)
        assert r.returncode == 0 and r.stdout == f.read_text(), r.stdout


@pytest.mark.parametrize('opt', ['--csv', '--figures-csv', '--plot'])
def test_an_output_on_a_full_disk_is_named_in_one_line(opt):
    # /dev/full takes the open and fails the write (ENOSPC), as a full disk does
    r = run('simulate', '--t-end', '0.01', opt, '/dev/full')
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert r.stderr.splitlines() == [
        "dogclutch: error: [Errno 28] No space left on device: '/dev/full'"]


def test_a_sweep_or_fit_output_on_a_full_disk_is_named(tmp_path, capsys):
    out = tmp_path / 'sw'
    out.mkdir()
    (out / 'sweep.csv').symlink_to('/dev/full')
    code, _, err = _in_process(capsys, 'sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                               '--samples', '1', '--workers', '1', '--no-figures',
                               '--t-end', '0.01', '--out', str(out))
    assert code == 2 and err.splitlines()[-1] == (
        f"dogclutch: error: [Errno 28] No space left on device: '{out / 'sweep.csv'}'"), err
    from dogclutch_ros import fit
    from dogclutch_ros.core.params import defaults, from_values
    with pytest.raises(OSError, match="No space left on device: '/dev/full'"):
        fit.write_params('/dev/full', from_values(defaults()),
                         {'free': {}, 'params_si': {}, 'bags': []})
