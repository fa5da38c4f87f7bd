"""``dogclutch simulate`` as a user runs it: the console script in the environment."""
import csv
import json
import os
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
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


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
