"""``dogclutch demo`` when a node refuses to run: one line, at once, nothing half-made left."""
import os
import signal
import subprocess
import sys

import pytest
import rosutil

rosutil.isolate()
EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')
DEFAULT = os.path.join(rosutil.ROOT, 'config', 'default.yaml')


def demo(*args, out):
    """Run ``dogclutch demo ARGS --out OUT`` (a hang fails it); return the CompletedProcess."""
    return subprocess.run([EXE, 'demo', '--timeout', '120', *args, '--out', str(out)],
                          capture_output=True, text=True, timeout=100, cwd=rosutil.ROOT)


def errors(r):
    """Return the error lines of a run's output (the nodes' INFO logs are on stderr too)."""
    return [ln for ln in (r.stdout + r.stderr).splitlines()
            if ': error:' in ln or '[ERROR]' in ln]


def with_force(tmp_path, F=None):
    """Write the default file with the controller's ``F`` [N], in its one section."""
    path = tmp_path / 'p.yaml'
    with open(DEFAULT) as f:
        text = f.read()
    if F is not None:
        assert '    F: 150.0 ' in text
        text = text.replace('    F: 150.0 ', f'    F: {F} ')
    path.write_text(text)
    return str(path)


def test_a_controller_refusing_its_parameters_stops_the_demo_at_once(tmp_path):
    # the controller's own table refuses F (sim_node is running by then, waiting for it)
    params = with_force(tmp_path, '1.0e+9')
    r = demo('--lockstep', '--params', params, out=tmp_path / 'out')
    assert r.returncode == 2, r.stdout + r.stderr
    lines = errors(r)
    assert len(lines) == 1 and lines[0].startswith('controller_node: error:'), lines
    assert 'F' in lines[0] and 'no /joint_states' not in r.stderr
    assert os.listdir(tmp_path / 'out') == []          # neither an empty bag nor the mode file


def test_full_shift_with_printed_contact_is_refused_before_any_node(tmp_path):
    params = with_force(tmp_path)
    with open(params) as f:
        text = f.read().replace('contact: unilateral', 'contact: printed')
    with open(params, 'w') as f:
        f.write(text)
    r = demo('--lockstep', '--mode', 'full_shift', '--params', params, out=tmp_path / 'out')
    assert r.returncode == 2
    lines = errors(r)
    assert len(lines) == 1 and "needs 'contact' unilateral" in lines[0], lines
    assert not os.path.exists(tmp_path / 'out') or os.listdir(tmp_path / 'out') == []


@pytest.mark.parametrize('arg,name', [('--real-time-factor=-1', 'real_time_factor'),
                                      ('--real-time-factor=nan', 'real_time_factor'),
                                      ('--timeout=nan', '--timeout'),
                                      ('--timeout=-5', '--timeout'),
                                      ('--timeout=inf', '--timeout')])
def test_a_bad_real_time_factor_or_timeout_is_one_line_and_leaves_nothing(tmp_path, arg, name):
    r = demo(arg, out=tmp_path / 'out')
    assert r.returncode == 2
    lines = errors(r)
    assert len(lines) == 1 and name in lines[0], lines
    assert r.stdout == '' and not os.path.exists(tmp_path / 'out')


def summary(out, text):
    """Return the summary lines of a demo's stdout, its paths and namespace line left out."""
    lines = [ln for ln in text.splitlines() if not ln.startswith('dogclutch: ')
             and str(out) not in ln]
    assert any('engaged at' in ln for ln in lines), text
    return lines


def test_two_demos_at_once_in_one_domain_each_give_the_summary_of_one_alone(tmp_path):
    # two laws on the plant of one file: the wrong plant's states would change either run
    runs = {'a': 'synchronized', 'b': 'speed_sync'}

    def cmd(k):
        return [EXE, 'demo', '--lockstep', '--mode', runs[k], '--real-time-factor', '0',
                '--timeout', '120', '--out', str(tmp_path / k)]

    alone = {}
    for k in runs:
        r = subprocess.run(cmd(k), capture_output=True, text=True, timeout=150,
                           cwd=rosutil.ROOT)
        assert r.returncode == 0, r.stdout + r.stderr
        ns = [ln for ln in r.stdout.splitlines() if 'in namespace /dogclutch_' in ln]
        assert len(ns) == 1 and r.stdout.startswith(ns[0]), r.stdout
        alone[k] = summary(tmp_path / k, r.stdout)
        os.rename(tmp_path / k, tmp_path / f'{k}-alone')
    both = {k: subprocess.Popen(cmd(k), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, cwd=rosutil.ROOT) for k in runs}
    for k, p in both.items():
        out, err = p.communicate(timeout=150)
        assert p.returncode == 0 and 'error' not in err, out + err
        assert summary(tmp_path / k, out) == alone[k]


def test_the_namespace_is_the_run_s_unless_the_file_names_the_nodes_at_the_top(tmp_path):
    from dogclutch_ros import demo as dm
    assert dm.namespace(DEFAULT) == f'/dogclutch_{os.getpid()}'
    exact = tmp_path / 'exact.yaml'
    with open(DEFAULT) as f:
        exact.write_text(f.read().replace('/**:', '/sim_node:', 1))
    assert dm.namespace(str(exact)) == ''        # a namespace would lose /sim_node's values


def test_a_failed_run_keeps_a_bag_with_data_and_removes_the_rest(tmp_path):
    from dogclutch_ros import demo as dm, interface as ifc, rig
    from dogclutch_ros.bag import BagWriter
    from conftest import case_params
    full = rig.write_synthetic(str(tmp_path / 'full'), case_params('case2'), 0.02)
    empty = BagWriter(str(tmp_path / 'empty'))
    empty.add_topic('/actuator_force', ifc.ACTUATOR_FORCE.type_name,
                    ifc.ACTUATOR_FORCE.qos.rosbag2())
    empty.close()
    for bag in (full, empty.path):
        with open(bag + '.controller.yaml', 'w') as f:
            f.write('x')
        dm.discard(bag)
        assert not os.path.exists(bag + '.controller.yaml')
    assert os.path.isdir(full) and not os.path.exists(empty.path)


def test_ctrl_c_ends_the_demo_quietly_and_keeps_the_recording(tmp_path, ros):
    """A terminal's Ctrl-C reaches the demo and both nodes: no traceback, the bag is kept."""
    params = with_force(tmp_path, '0.0')
    with open(params) as f:
        text = f.read()
    assert '    t_end: 0.5\n' in text
    with open(params, 'w') as f:                 # F 0 never engages: on until Ctrl-C
        f.write(text.replace('    t_end: 0.5\n', '    t_end: 10.0\n'))
    out = tmp_path / 'out'
    proc = subprocess.Popen([EXE, 'demo', '--params', params, '--out', str(out), '--timeout',
                             '120'], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=rosutil.ROOT, start_new_session=True)
    probe = rosutil.Probe(namespace=f'/dogclutch_{proc.pid}')    # the demo's namespace
    try:
        # Ctrl-C once the plant has stepped 50 ms
        rosutil.spin_until(probe.node, lambda: any(
            rosutil.stamp_s(m.header.stamp) >= 0.05 for m in probe.msgs['joint_states']), 60)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        probe.destroy()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, stdout + stderr
    assert 'Traceback' not in stderr + stdout, stderr
    bag = next(d for d in out.glob('run-*') if d.is_dir())
    assert f'dogclutch: interrupted; the recording so far: {bag}' in stderr, stderr
    rep = subprocess.run([EXE, 'replay', str(bag)], capture_output=True, text=True,
                         cwd=rosutil.ROOT)
    assert rep.returncode == 0, rep.stderr


@pytest.mark.parametrize('mode', ['constant', 'speed_sync'])
def test_a_file_without_a_controller_section_runs_its_defaults(tmp_path, mode):
    """What ``dogclutch fit`` writes pairs as it is, in the demo's own namespace."""
    from dogclutch_ros.core import from_values, load_file
    from dogclutch_ros.fit import write_params
    path = str(tmp_path / 'fitted.yaml')
    write_params(path, from_values(load_file(DEFAULT)), {'params_si': {}, 'bags': [],
                                                         'free': {}})
    r = demo('--lockstep', '--real-time-factor', '0', '--mode', mode, '--params', path,
             out=tmp_path / 'out')
    assert r.returncode == 0 and not errors(r), r.stdout + r.stderr
    assert 'engaged at' in r.stdout and 'global namespace' not in r.stdout, r.stdout


@pytest.mark.parametrize('late', [0.0, 0.013, -0.004])
def test_the_summary_measures_how_late_the_synchronized_push_came(late):
    # a 13 ms command delay over DDS (the tester's loaded machine) put the push past its
    # window: the recording's rows give the delay (the sleeve waits at rest until the push)
    from conftest import case_params
    from dogclutch_ros import demo, report
    from dogclutch_ros.core import automaton as ha, Simulator
    from dogclutch_ros.core.control import ForceLaw, plant_of
    p = case_params('default')
    law = ForceLaw('synchronized', F=p.F_act, plant=plant_of(p), latency=0.0)
    wait = law.wait_time(p.x_s_i, ha.wrap(p.xi0, p.phi), p.dw0)
    n_push = round((wait + late) / 1e-3)                    # the tick the push starts on
    sim = Simulator(p)
    rows = [report.row(sim.state, p, 0.0, 0)]
    for k in range(n_push + 5):
        F = p.F_act if k >= n_push else 0.0
        sim.advance(1e-3, F)
        rows.append(report.row(sim.state, p, F, 0))
    assert demo.push_lateness(rows, p) == pytest.approx(n_push * 1e-3 - wait, abs=1e-9)
    assert demo.push_lateness(rows[:n_push], p) is None      # no push yet


@pytest.mark.parametrize('rate_hz,late,said', [
    (1000.0, 0.0003, 'on time'), (1000.0, 0.013, '13.0 ms late'),
    (1000.0, -0.004, '4.0 ms early'),
    (10000.0, 0.0003, '0.30 ms late'),          # three 0.1 ms ticks late: not on time
    (10000.0, 0.00004, 'on time'),
    (250.0, 0.0015, 'on time'),                 # within half a 4 ms tick of its mark
    (250.0, 0.004, '4.0 ms late')])
def test_on_time_is_within_half_a_tick_at_the_files_rate(tmp_path, rate_hz, late, said):
    from dogclutch_ros import demo
    with open(DEFAULT) as f:
        text = f.read()
    head = '/**:                    # the plant: sim_node under any name or namespace, ' \
        'and dogclutch\n  ros__parameters:\n'
    assert head in text
    path = tmp_path / 'rate.yaml'               # the plant's rate in its own section
    path.write_text(text.replace(head, head + f'    rate_hz: {rate_hz}\n'))
    assert demo.push_timing(late, demo.tick_of(str(path))) == said
