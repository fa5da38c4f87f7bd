"""dogclutch sweep: statistics, agreement with Eq. 12-13 and Bóka (Fig. 11), Dask."""
import json
import os
import subprocess
import sys

from conftest import case_params, CONFIG
from dogclutch_ros import sweep
from dogclutch_ros.core import ParameterError, Simulator
from dogclutch_ros.core.control import closed_loop, plant_of, shift_config, ShiftLaw
import pytest

EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')


def dw_F(dws, Fs):
    """Return the axes of the shorthands --dw-rpm and --force."""
    return [sweep.Axis('dw0_rpm', tuple(dws)), sweep.Axis('F_act', tuple(Fs))]


def test_grid():
    assert sweep.grid('0:500:3', 'x') == [0.0, 250.0, 500.0]
    assert sweep.grid('150', 'x') == [150.0]
    for bad in ('0:1', '0:1:2.5', 'a:b:c', '0:1:0'):
        with pytest.raises(ParameterError, match='A:B:N'):
            sweep.grid(bad, '--dw-rpm')


def test_sweep_engagement_equals_simulate(tmp_path):
    p = case_params('case2')
    K = 12
    points = ((200.0, 5), (500.0, 0), (30.0, 7))
    rows = sweep.run_chunk(p, [(dw, 150.0, j) for dw, j in points], K)
    for r, s in zip(rows, sweep.run_chunk(p, [(dw, 150.0, j) for dw, j in points], K, 'scalar')):
        assert r[:5] == s[:5] and r[5] == pytest.approx(s[5], abs=1e-12)
    for (dw, j), row in zip(points, rows):
        f = tmp_path / f'p{j}.yaml'
        text = open(os.path.join(CONFIG, 'case2.yaml')).read()
        text = text.replace('xi0_deg: 23.65', f'xi0_deg: {(j + 0.5) * 36.0 / K!r}')
        text = text.replace('dw0_rpm: 500.0', f'dw0_rpm: {dw!r}')
        f.write_text(text)
        r = subprocess.run([EXE, 'simulate', '--params', str(f), '--json'],
                           capture_output=True, text=True)
        s = json.loads(r.stdout)
        assert (row[2], row[3], row[4]) == (s['outcome'], s['face_impacts'], s['side_impacts'])
        assert row[5] == pytest.approx(s['t_engaged'], abs=1e-12)


def test_reproducible_and_independent_of_workers():
    p = case_params('case2')
    a = sweep.run(p, dw_F([100.0, 400.0], [150.0]), 8, workers=1, progress=False)
    b = sweep.run(p, dw_F([100.0, 400.0], [150.0]), 8, workers=2, progress=False, chunk=3)
    assert a == b                                        # exactly: members do not interact
    c = sweep.run(p, dw_F([100.0, 400.0], [150.0]), 8, workers=1, progress=False,
                  engine='scalar')
    for ra, rc in zip(a, c):                             # the scalar path: to rounding
        assert ra == pytest.approx(rc, abs=1e-12)


def test_no_face_impact_probability_agrees_with_eq_12_13():
    # Eq. 12-13 predict the overlap covered before a flank is met: the printed reading,
    # where a flank met inside the overlap is a face impact (g1)
    p = case_params('case2', contact='printed')
    K = 360
    for r in sweep.run(p, dw_F([100.0, 300.0, 500.0], [100.0, 200.0]), K, workers=2,
                       progress=False, figures=False):
        assert abs(r['p_engaged_free'] - r['p_free_analytic']) <= 1.5 / K, r


def test_a_flank_met_inside_the_overlap_is_no_face_impact():
    # the default geometry: such a sleeve is in a side contact, so more shifts engage
    # without a face impact than Eq. 12-13 predict
    p = case_params('case2')
    K = 120
    res = sweep.run(p, dw_F([100.0, 500.0], [100.0]), K, workers=2, progress=False,
                    figures=False)
    assert all(r['p_engaged_free'] >= r['p_free_analytic'] - 1.5 / K for r in res), res
    assert any(r['p_engaged_free'] > r['p_free_analytic'] + 5.0 / K for r in res), res


def test_default_law_flat_teeth_face_impact_only_on_arrival_and_high_speed_engages():
    # the default geometry: a sleeve that arrives at x0 over the gap is never a face impact,
    # one that lands on a face slides into the next gap and a flat flank cannot push it back
    # out, so P(no face impact) is the gap's share Phi_b / phi at every speed and all engage;
    # the printed law counts a flank met inside the overlap as a face impact and ratchets
    K = 144
    dws = [300.0, 1000.0]
    uni = sweep.run(case_params('case2'), dw_F(dws, [150.0]), K, workers=1, progress=False,
                    figures=False)
    p = case_params('case2', contact='printed')
    pr = sweep.run(p, dw_F(dws, [150.0]), K, workers=1, progress=False, figures=False)
    for u, q in zip(uni, pr):
        assert u['p_engaged_free'] == pytest.approx(p.Phi_b / p.phi, abs=1.0 / K), u
        assert u['p_engaged'] == 1.0, u
        assert q['p_engaged'] <= q['p_free_analytic'] + 2.0 / K, q        # only direct passes
        assert u['p_free_analytic'] == q['p_free_analytic'] < u['p_engaged_free'] - 5.0 / K


def _sweep_line(tmp_path, params, *more):
    r = subprocess.run([EXE, 'sweep', '--params', str(params), '--samples', '2', '--workers',
                        '1', '--no-figures', '--out', str(tmp_path / 'o'), *more],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines()[0]


def test_the_printed_line_says_eq_12_13_is_the_printed_laws_prediction(tmp_path):
    case2 = os.path.join(CONFIG, 'case2.yaml')
    line = _sweep_line(tmp_path, case2, '--dw-rpm', '1000')
    assert 'without face impact 0.000 (Eq. 12-13, for contact printed: 0.022)' in line, line
    printed = tmp_path / 'printed.yaml'
    printed.write_text(open(case2).read().replace('contact: unilateral', 'contact: printed'))
    line = _sweep_line(tmp_path, printed, '--dw-rpm', '1000')
    assert 'without face impact 0.000 (Eq. 12-13: 0.022)' in line, line


def test_an_engaged_start_shows_no_face_impact_figures(tmp_path):
    # it starts in l4: no face to meet, Eq. 12-13 (an approach from x_s_i) meaningless
    line = _sweep_line(tmp_path, os.path.join(CONFIG, 'back_taper.yaml'), '--force=-100')
    assert 'engaged 1.000  blocked 0.000' in line, line
    assert 'face impact' not in line and 'Eq. 12-13' not in line, line


def test_fig11_low_speed_probability_follows_boka():
    p = case_params('case1', t_end=3.0)
    K = 180
    res = sweep.run(p, dw_F([0.0, 6.0, 12.0, 18.0, 24.0], [150.0]), K, workers=2,
                    progress=False, figures=False)
    for r in res:
        # the face impact's own friction impulse (~1.3 rpm) puts the simulation slightly
        # below Bóka, whose friction is mu r F_act alone
        assert r['p_boka'] - 0.1 <= r['p_engaged'] <= r['p_boka'] + 1.0 / K, r
    assert res[0]['p_engaged'] == pytest.approx(p.Phi_b / p.phi, abs=1.0 / K)
    assert res[-1]['p_engaged'] == res[-1]['p_boka'] == 1.0


def test_dask_local_cluster_gives_the_same_results():
    from dask.distributed import Client, LocalCluster
    p = case_params('case2')
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        d = sweep.run(p, dw_F([100.0, 400.0], [150.0, 300.0]), 6, scheduler=client,
                      progress=False, chunk=4)
    assert d == sweep.run(p, dw_F([100.0, 400.0], [150.0, 300.0]), 6, workers=1, progress=False)


def test_cli_writes_csv_plot_and_heatmaps(tmp_path):
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                        '--dw-rpm', '100:500:3', '--force', '100:200:2', '--samples', '6',
                        '--out', str(tmp_path), '--workers', '2'],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert 'sweep [' in r.stderr and '36/36 engagements' in r.stderr
    rows = (tmp_path / 'sweep.csv').read_text().splitlines()
    assert rows[0].split(',') == list(sweep.FIELDS) and len(rows) == 7
    for f in ('probability.png', 'heatmap_p_engaged_free.png', 'heatmap_p_engaged.png'):
        assert (tmp_path / f).read_bytes()[:4] == b'\x89PNG'
    for args, words in ((('--dw-rpm', '100:500'), ("--dw-rpm '100:500'",)),
                        (('--dw-rpm', 'nan'), ('dw0_rpm', 'nan', 'not finite')),
                        (('--dw-rpm', '100', '--force', 'inf'), ('F_act', 'inf', 'not finite')),
                        (('--dw-rpm', '100', '--t-end', '0'),
                         ('--t-end 0 s', 'until stopped', '0 < t_end <= 10 s')),
                        (('--dw-rpm', '100', '--t-end', '-1'),      # not sim_node's range
                         ('--t-end -1 s', 'not a time to stop at', '0 < t_end <= 10 s'))):
        bad = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                              '--out', str(tmp_path), *args], capture_output=True, text=True)
        assert bad.returncode == 2 and 'Traceback' not in bad.stderr, bad.stderr
        assert all(w in bad.stderr for w in words), bad.stderr


def test_vary_z_and_backlash_equals_separate_simulate_runs(tmp_path, capsys):
    from dogclutch_ros import cli
    from dogclutch_ros.quality import FIELDS as FIGURES
    K = 4
    cfg = os.path.join(CONFIG, 'case1.yaml')
    out = tmp_path / 'sw'
    assert cli.main(['sweep', '--params', cfg, '--vary', 'z=8:12:3', '--vary',
                     'Phi_b_deg=3:5:2', '--dw-rpm', '40', '--samples', str(K), '--workers',
                     '2', '--out', str(out), '--json']) == 0
    res = json.loads(capsys.readouterr().out)
    grid = [(z, b) for z in (8, 10, 12) for b in (3.0, 5.0)]
    assert [(r['z'], r['Phi_b_deg']) for r in res] == grid
    head = (out / 'sweep.csv').read_text().splitlines()[0].split(',')
    assert head[:4] == ['dw_rpm', 'F_act', 'z', 'Phi_b_deg']
    for f in ('heatmap_p_engaged.png', 'heatmap_t_face_s.png', 'probability.png'):
        assert (out / f).read_bytes()[:4] == b'\x89PNG'
    text = open(cfg).read()
    for z, b in ((8, 3.0), (12, 5.0)):
        r = next(r for r in res if (r['z'], r['Phi_b_deg']) == (z, b))
        runs = []
        for j in range(K):
            f = tmp_path / f'z{z}-{j}.yaml'
            f.write_text(text.replace('z: 10', f'z: {z}')
                         .replace('Phi_b_deg: 5.0', f'Phi_b_deg: {b!r}')
                         .replace('xi0_deg: 33.0', f'xi0_deg: {(j + 0.5) * 360.0 / z / K!r}')
                         .replace('dw0_rpm: 50.0', 'dw0_rpm: 40.0'))
            assert cli.main(['simulate', '--params', str(f), '--json']) == 0
            runs.append(json.loads(capsys.readouterr().out))
        assert r['p_engaged'] == sum(s['outcome'] == 'engaged' for s in runs) / K
        assert r['face_impacts_mean'] == sum(s['face_impacts'] for s in runs) / K
        assert r['side_impacts_mean'] == sum(s['side_impacts'] for s in runs) / K
        for key in FIGURES:
            assert r[key] == pytest.approx(sum(s['figures'][key] for s in runs) / K,
                                           rel=1e-12, abs=1e-15), key
    assert len({r['t_engage_median'] for r in res}) > 1        # the geometry mattered


def test_vary_a_shared_torque_batch_equals_scalar():
    p = case_params('case2')
    axes = [sweep.Axis('T_g', (-50.0, 0.0, 80.0)), sweep.Axis('dw0_rpm', (100.0, 300.0))]
    a = sweep.run(p, axes, 6, workers=1, progress=False, figures=False)
    b = sweep.run(p, axes, 6, workers=1, progress=False, figures=False, engine='scalar')
    for ra, rb in zip(a, b):
        assert ra == pytest.approx(rb, abs=1e-12)
    assert len({r['t_engage_median'] for r in a}) == len(a)   # the torque took effect


def test_more_than_two_axes_give_a_table(tmp_path):
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                        '--vary', 'x_fed=0.0004:0.0006:2', '--dw-rpm', '100:200:2',
                        '--force', '150:300:2', '--samples', '2', '--workers', '1',
                        '--no-figures', '--out', str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / 'sweep.csv').read_text().splitlines()
    assert rows[0].split(',')[:3] == ['dw_rpm', 'F_act', 'x_fed'] and len(rows) == 9
    assert not list(tmp_path.glob('heatmap_*'))
    assert len([ln for ln in r.stdout.splitlines() if ln.startswith('x_fed ')]) == 8


@pytest.mark.parametrize('args,words', [
    (('--vary', 'zz=1:2:2'), ("unknown parameter 'zz'",)),
    (('--vary', 'z'), ("--vary 'z' must be NAME=A:B:N",)),
    (('--vary', 'z=8:12'), ("--vary z '8:12' must be A:B:N",)),
    (('--vary', 'z=8:9:3'), ("'z' = 8.5", 'integer')),
    (('--vary', 'z=0:4:3'), ("'z' = 0", 'out of range')),
    (('--vary', 'Phi_b_deg=-1:5:3'), ('Phi_b_deg', 'out of range')),
    (('--vary', 'contact=1:2:2'), ("'contact' is not a number",)),
    (('--vary', 'xi0_deg=0:10:2'), ('sampled over one pitch',)),
    (('--vary', 'F_act=100:200:2', '--force', '100'), ("'F_act' is varied twice",)),
    (('--vary', 'z=10:40:2', '--vary', 'Phi_b_deg=5:10:2'),
     ('grid point z=40, Phi_b_deg=10', 'pitch')),
    (('--vary', 'sync_dw_rpm=10:50:3'), ('shift law parameter', '--mode speed_sync')),
    (('--vary', 'sync_dw_rpm=-10:50:3', '--mode', 'speed_sync'),
     ("'sync_dw_rpm' = -10", 'out of range')),
    (('--vary', 'sync_dw_rpm=1:3:3', '--mode', 'speed_sync'), ('sync_tol_rpm', 'sync_dw_rpm')),
    (('--mode', 'profile'), ("--mode 'profile' is not one of",)),
])
def test_bad_vary_specs_are_one_line_and_exit_2(tmp_path, args, words):
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                        '--out', str(tmp_path / 'o'), *args], capture_output=True, text=True)
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert all(w in r.stderr for w in words), r.stderr
    assert not (tmp_path / 'o').exists()                 # refused before any work


def test_a_shift_law_parameter_is_swept_in_closed_loop(tmp_path):
    # each point is the scalar closed loop of the law with that parameter: one table, the
    # same columns (and figures) as a constant push
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'default.yaml'),
                        '--mode', 'speed_sync', '--vary', 'sync_dw_rpm=10:25:3', '--samples',
                        '3', '--workers', '1', '--out', str(tmp_path), '--json'],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert [row['sync_dw_rpm'] for row in res] == [10.0, 17.5, 25.0]
    header = (tmp_path / 'sweep.csv').read_text().splitlines()[0].split(',')
    assert header == list(sweep.FIELDS[:2]) + ['sync_dw_rpm'] + list(sweep.FIELDS[2:])
    p = case_params('default')
    for row in res:
        times, faces = [], 0
        for j in range(3):
            q = p.replace(xi0=(j + 0.5) * p.phi / 3)
            sim = Simulator(q)
            law = ShiftLaw('speed_sync', plant_of(q), shift_config(
                {'sync_dw_rpm': row['sync_dw_rpm']}))
            tr = closed_loop(sim, law, q.t_end)
            assert sim.outcome() == 'engaged'
            times.append(tr[-1].t)
            faces += sim.tally.face_impacts
        assert row['p_engaged'] == 1.0 and row['face_impacts_mean'] == faces / 3
        assert row['t_engage_median'] == pytest.approx(sorted(times)[1], abs=1e-12)
        assert row['face_impacts'] == 0.0 and row['energy_dissipated_J'] > 0.0
    assert len({row['t_engage_median'] for row in res}) > 1        # the target matters


def test_a_sync_target_the_law_cannot_use_is_refused_naming_the_limit(tmp_path):
    # default.yaml lands at most 25.58 rpm (ShiftLaw.landable): 30, 40 and 50 rpm would run
    # as that one, bit-identical rows
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'default.yaml'),
                        '--mode', 'speed_sync', '--vary', 'sync_dw_rpm=10:50:5',
                        '--out', str(tmp_path / 'o')], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert '30 rpm is above 25.58 rpm' in r.stderr and 'landable' in r.stderr, r.stderr
    assert not (tmp_path / 'o').exists()


def test_params_default_to_the_shipped_file_and_a_law_shows_its_time_to_engage(tmp_path):
    args = ['--mode', 'speed_sync', '--samples', '2', '--workers', '1', '--no-figures']
    runs = [subprocess.run([EXE, 'sweep', *args, *more, '--out', str(tmp_path / k)],
                           capture_output=True, text=True, cwd=os.path.dirname(CONFIG))
            for k, more in (('a', ()), ('b', ('--params', os.path.join(CONFIG, 'default.yaml'))))]
    for r in runs:
        assert r.returncode == 0, r.stderr
    assert (tmp_path / 'a' / 'sweep.csv').read_text() == (tmp_path / 'b' / 'sweep.csv').read_text()
    line = runs[0].stdout.splitlines()[0]
    assert 'time to engage median' in line and 'Eq. 12-13' not in line, line
    const = subprocess.run([EXE, 'sweep', '--samples', '2', '--out', str(tmp_path / 'c')],
                           capture_output=True, text=True, cwd=os.path.dirname(CONFIG))
    assert const.returncode == 0 and 'Eq. 12-13' in const.stdout, const.stderr


# three shift-law axes of 1,000 values: 10^9 grid points, each a Params if it were built
HUGE_LAW_GRID = ('--mode', 'speed_sync', '--vary', 'sync_tau=0.001:0.01:1000', '--vary',
                 'phase_tol_deg=0.1:1:1000', '--vary', 'hold_force=10:30:1000')


def test_a_huge_grid_is_refused_before_any_point_is_built(tmp_path, monkeypatch, capsys):
    from dogclutch_ros import cli

    def built(*a):
        raise AssertionError('grid points built for a sweep it refuses')
    monkeypatch.setattr(sweep, 'points', built)
    code = cli.main(['sweep', '--params', os.path.join(CONFIG, 'default.yaml'), '--out',
                     str(tmp_path / 'o'), *HUGE_LAW_GRID])
    assert code == 2 and 'MAX_POINTS' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()


@pytest.mark.parametrize('args,words', [
    (('--samples', '100000000', '--dw-rpm', '0:10:100000'),
     ('100,000 points x 100,000,000 samples = 10,000,000,000,000 engagements',
      'more than the 10,000,000', 'MAX_ENGAGEMENTS')),
    (('--dw-rpm', '0:10:200000'), ("--dw-rpm '0:10:200000': 200,000 values", '100,000')),
    (('--dw-rpm', '0:10:1000', '--force', '100:200:1000'),
     ('1,000,000 points', 'more than the 100,000', 'MAX_POINTS')),
    (HUGE_LAW_GRID, ('1,000,000,000 points', 'more than the 100,000', 'MAX_POINTS'))])
def test_a_sweep_beyond_its_limits_is_refused_before_any_work(tmp_path, args, words):
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'default.yaml'),
                        '--no-figures', '--workers', '1', '--out', str(tmp_path / 'o'), *args],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert all(w in r.stderr for w in words), r.stderr
    assert not (tmp_path / 'o').exists()


def test_progress_starts_at_once(tmp_path):
    r = subprocess.run([EXE, 'sweep', '--params', os.path.join(CONFIG, 'case2.yaml'),
                        '--dw-rpm', '0:500:3', '--samples', '4', '--no-figures', '--workers',
                        '2', '--out', str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    bars = r.stderr.splitlines()
    assert bars[0].startswith('sweep [') and ' 0/12 engagements' in bars[0], r.stderr
    assert ' 12/12 engagements' in bars[-1]
