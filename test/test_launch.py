"""
launch/demo.launch.py (issue 10): shutdown on sim_node's exit, its code passed on, the summary.

``launch`` and ``launch_ros`` are not installable here, so ``ros2 launch`` itself is not run.
What is tested instead: (1) the logic the launch file hands to launch
(dogclutch_ros.launch_demo) over real processes started with the command lines launch_ros
gives them, in the order launch runs them, and (2) the launch file's wiring, read statically.
"""
import ast
import importlib.util
import inspect
import os
import signal
import subprocess
import sys
import time

from dogclutch_ros import launch_demo
from dogclutch_ros.bag import BagError
from dogclutch_ros.core.params import ParameterError
import pytest
import rosutil

rosutil.isolate()
LAUNCH = os.path.join(rosutil.ROOT, 'launch', 'demo.launch.py')
PARAMS = os.path.join(rosutil.ROOT, 'config', 'default.yaml')
EXE = os.path.join(rosutil.BIN, 'dogclutch')


def node(exe, ros_arguments, log_dir):
    """
    Start ``exe`` as ``Node(executable=exe, name=exe, ros_arguments=...)`` does.

    launch_ros (jazzy, actions/node.py): ``[exe, '--ros-args', *ros_arguments, '--ros-args',
    '-r', '__node:=NAME']``; no namespace, no parameters argument.
    """
    return rosutil.Proc(exe, '--ros-args', *ros_arguments, '--ros-args', '-r',
                        f'__node:={exe}', log_dir=log_dir)


def clean(*procs):
    for pr in procs:
        out = pr.output()
        assert 'Traceback' not in out and 'not valid' not in out, out


def test_launch_plan_runs_the_demo_and_ends_with_its_summary(tmp_path):
    # what the launch does, step by step: both nodes, sim_node's exit, the summary, Shutdown
    # (SIGINT to the controller); lockstep as fast as possible, so the run is reproducible
    run = launch_demo.plan(PARAMS, 'synchronized', str(tmp_path / 'launch' / 'run1'), 'true',
                           '0')
    sim = node('sim_node', run.sim, str(tmp_path))
    ctl = node('controller_node', run.controller, str(tmp_path))
    try:
        code = sim.wait(120)
        assert launch_demo.check_exit('sim_node', code, shutting_down=False) is True
        summary = subprocess.run(run.summary, capture_output=True, text=True, timeout=120,
                                 cwd=rosutil.ROOT)
        assert launch_demo.check_exit('the summary', summary.returncode, False), \
            summary.stdout + summary.stderr
    finally:
        ctl_code = ctl.stop(signal.SIGINT)
        sim.stop()
    assert ctl_code in launch_demo.STOPPED
    # the launch argument mode:= reaches the controller over the file's
    # `/**/controller_node: mode: constant` (a launch_ros parameters dict is /** and lost)
    assert 'mode synchronized, in lockstep' in ctl.output()
    clean(sim, ctl)
    assert os.path.getsize(run.bag + '.png') > 0
    # the same summary as dogclutch demo of the same arguments (lockstep: the same run)
    demo = subprocess.run([EXE, 'demo', '--params', PARAMS, '--mode', 'synchronized',
                           '--lockstep', '--real-time-factor', '0', '--out',
                           str(tmp_path / 'demo')], capture_output=True, text=True,
                          timeout=180, cwd=rosutil.ROOT)
    assert demo.returncode == 0, demo.stdout + demo.stderr
    bag = next(str(p) for p in (tmp_path / 'demo').iterdir() if p.is_dir())

    def lines(out, bag):
        return [ln for ln in out.replace(bag, 'BAG').splitlines()   # the demo's namespace
                if not ln.startswith('dogclutch: sim_node and controller_node in namespace')]
    assert lines(summary.stdout, run.bag) == lines(demo.stdout, bag)
    assert 'engaged at' in summary.stdout and '  plot BAG.png' in lines(summary.stdout, run.bag)


def test_launch_plan_runs_the_full_shift_as_the_demo_does(tmp_path, capsys):
    # mode:=full_shift on the default: engaged at the start, as dogclutch demo starts it
    run = launch_demo.plan(PARAMS, 'full_shift', str(tmp_path / 'run1'), 'true', '0')
    assert 'full_shift starts engaged' in capsys.readouterr().out
    assert run.sim[run.sim.index('start_engaged:=true') - 1] == '-p'
    sim = node('sim_node', run.sim, str(tmp_path))
    ctl = node('controller_node', run.controller, str(tmp_path))
    try:
        assert launch_demo.check_exit('sim_node', sim.wait(120), shutting_down=False)
        summary = subprocess.run(run.summary, capture_output=True, text=True, timeout=120,
                                 cwd=rosutil.ROOT)
        assert summary.returncode == 0, summary.stdout + summary.stderr
    finally:
        ctl.stop(signal.SIGINT)
        sim.stop()
    clean(sim, ctl)
    # the summary step reads the bag with the same engaged start: out (g11), in (g10), every
    # phase of the law down to the reload, and the figures with the initial l4 as engaged
    out = summary.stdout
    assert 'transitions (2): g11 g10' in out and 'engaged at' in out
    shift = next(ln for ln in out.splitlines() if ln.startswith('  shift: '))
    assert [part.split()[0] for part in shift[9:].split(', ')] == [
        'unload', 'pull_out', 'neutral', 'sync', 'push', 'land', 'reload']
    engaged = next(ln for ln in out.splitlines() if ln.startswith('  phases: '))
    assert float(engaged.split('engaged ')[1].split()[0]) > 0.02     # 20 ms before g11


@pytest.mark.parametrize('params,mode,added', [
    ('default.yaml', 'full_shift', True), ('shift.yaml', 'full_shift', False),
    ('default.yaml', 'constant', False), ('default.yaml', 'speed_sync', False)])
def test_full_shift_starts_engaged_unless_the_file_says(tmp_path, capsys, params, mode, added):
    path = os.path.join(rosutil.ROOT, 'config', params)
    run = launch_demo.plan(path, mode, str(tmp_path / 'run1'), 'true', '')
    assert ('start_engaged:=true' in run.sim) == added
    assert ('starts engaged' in capsys.readouterr().out) == added


def test_a_second_launch_with_the_same_record_fails_before_starting_anything(tmp_path):
    rec = str(tmp_path / 'run1')
    first = launch_demo.plan(PARAMS, 'constant', rec, 'false', '')
    os.makedirs(first.bag)                                  # what sim_node records
    with open(first.bag + '.controller.yaml') as f:
        before = f.read()
    t0 = time.monotonic()
    with pytest.raises(BagError, match='already exists; refusing to overwrite'):
        launch_demo.plan(PARAMS, 'synchronized', rec, 'false', '')
    assert time.monotonic() - t0 < 5
    with open(first.bag + '.controller.yaml') as f:
        assert f.read() == before                           # the first run's file is kept


def test_sim_node_refusing_its_record_ends_the_launch_at_once(tmp_path):
    # if sim_node refuses the recording all the same (made between plan and start), its exit
    # code fails the launch, whose shutdown stops the controller waiting for the plant
    run = launch_demo.plan(PARAMS, 'constant', str(tmp_path / 'run1'), 'false', '')
    os.makedirs(run.bag)
    sim = node('sim_node', run.sim, str(tmp_path))
    ctl = node('controller_node', run.controller, str(tmp_path))
    try:
        code = sim.wait(30)
        assert code != 0 and 'refusing to overwrite' in sim.output()
        with pytest.raises(launch_demo.ProcessFailed, match=f'sim_node ended with exit code '
                           f'{code}'):
            launch_demo.check_exit('sim_node', code, shutting_down=False)
        t0 = time.monotonic()
        ctl.p.send_signal(signal.SIGINT)                    # launch's Shutdown
        ctl_code = ctl.wait(20)
        assert time.monotonic() - t0 < 10                   # not the 30 s wait for the plant
    finally:
        ctl.stop()
        sim.stop()
    launch_demo.check_exit('controller_node', ctl_code, shutting_down=True)
    clean(ctl)


def test_ctrl_c_stops_both_nodes_without_traceback_and_closes_the_bag(tmp_path):
    # Ctrl-C in the terminal: SIGINT to every process of the launch at once; launch itself
    # then only waits (SIGTERM after sigterm_timeout, 5 s: sim_node stops at once on it too)
    run = launch_demo.plan(PARAMS, 'constant', str(tmp_path / 'run1'), 'false', '0.02')
    sim = node('sim_node', run.sim, str(tmp_path))
    ctl = node('controller_node', run.controller, str(tmp_path))
    try:
        rosutil.wait_output(sim, 'stepping at')         # its start-up is over
        rosutil.wait_output(ctl, 'commanding at')
        # after start-up: a SIGINT during the imports or ControllerNode.__init__ is the nodes'
        # (README, "ros2 launch")
        time.sleep(1.0)                                     # unpaused, stepping
        assert sim.p.poll() is None, sim.output()
        for pr in (sim, ctl):
            pr.p.send_signal(signal.SIGINT)
        codes = sim.wait(20), ctl.wait(20)
    finally:
        ctl.stop()
        sim.stop()
    for name, code in zip(('sim_node', 'controller_node'), codes):
        assert code in launch_demo.STOPPED, (name, code)
        assert launch_demo.check_exit(name, code, shutting_down=True) is False  # no summary
    clean(sim, ctl)
    assert os.path.exists(os.path.join(run.bag, 'metadata.yaml'))


def test_check_exit():
    assert launch_demo.check_exit('sim_node', 0, False) is True       # the summary follows
    assert launch_demo.check_exit('sim_node', 0, True) is False       # Ctrl-C: shutting down
    assert launch_demo.check_exit('sim_node', -signal.SIGINT, True) is False
    for code, shutting_down in ((2, False), (1, True), (-signal.SIGINT, False), (-9, True)):
        with pytest.raises(launch_demo.ProcessFailed, match=f'exit code {code}$'):
            launch_demo.check_exit('sim_node', code, shutting_down)


@pytest.mark.parametrize('args, what', [
    (('bogus', '', 'false', ''), 'mode'),
    (('constant/../../x', '', 'false', ''), 'mode'),
    (('constant', '', 'yes', ''), 'lockstep'),
    (('constant', '', 'false', 'fast'), 'real_time_factor'),
    (('constant', '', 'false', 'nan'), 'real_time_factor'),
])
def test_bad_launch_arguments_are_refused_before_any_file(tmp_path, monkeypatch, args, what):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ParameterError, match=what):
        launch_demo.plan(PARAMS, *args)
    assert os.listdir(tmp_path) == []


def test_plan_arguments(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run = launch_demo.plan(PARAMS, 'ramp', '', 'True', '0.5')
    assert os.path.dirname(run.bag) == str(tmp_path / 'out')    # like dogclutch demo
    assert os.path.basename(run.bag).startswith('run-') and run.bag.endswith('-ramp')
    assert run.sim[-4:] == ['-p', 'lockstep:=true', '-p', 'real_time_factor:=0.5']
    assert f'record:={run.bag}' in run.sim and run.sim[:2] == ['--params-file', PARAMS]
    assert run.controller == ['--params-file', PARAMS, '--params-file',
                              run.bag + '.controller.yaml', '-p', 'lockstep:=true']
    assert run.summary == [sys.executable, '-m', 'dogclutch_ros.launch_demo', run.bag, PARAMS,
                           'ramp']


def test_summary_step_refuses_a_missing_bag_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, '-m', 'dogclutch_ros.launch_demo',
                        str(tmp_path / 'none'), PARAMS, 'constant'], capture_output=True,
                       text=True, timeout=60, cwd=rosutil.ROOT)
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# -- ros2 launch itself, where launch and the built package are installed ---------------

def _installed_launch_file():
    if not all(importlib.util.find_spec(m) for m in ('launch', 'launch_ros', 'ros2launch')):
        return None
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
    try:
        path = os.path.join(get_package_share_directory('dogclutch_ros'), 'launch',
                            'demo.launch.py')
    except PackageNotFoundError:
        return None
    return path if os.path.exists(path) else None


INSTALLED = _installed_launch_file()
needs_ros2_launch = pytest.mark.skipif(
    INSTALLED is None, reason='needs launch, launch_ros, ros2launch and the package built '
    '(colcon build; source install/setup.bash): not installable in this environment')


def ros2_launch(*arguments, cwd, timeout=180):
    """``ros2 launch dogclutch_ros demo.launch.py ARGS``: the function ros2launch runs for it."""
    code = ('import sys\n'
            'from ros2launch.api import launch_a_launch_file\n'
            'sys.exit(launch_a_launch_file(launch_file_path=sys.argv[1], '
            'launch_file_arguments=sys.argv[2:], noninteractive=True))')
    return subprocess.run([sys.executable, '-c', code, INSTALLED, *arguments], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


@needs_ros2_launch
def test_ros2_launch_ends_with_the_summary_then_refuses_the_same_record(tmp_path):
    r = ros2_launch('mode:=synchronized', 'record:=run1', 'lockstep:=true',
                    'real_time_factor:=0', cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'default.yaml, controller synchronized: engaged at' in r.stdout, r.stdout
    assert f'  plot {tmp_path}/run1.png' in r.stdout and (tmp_path / 'run1.png').exists()
    t0 = time.monotonic()
    again = ros2_launch('record:=run1', cwd=tmp_path, timeout=60)
    assert again.returncode == 1 and time.monotonic() - t0 < 20, again.stdout + again.stderr
    assert 'already exists; refusing to overwrite' in again.stdout + again.stderr


@needs_ros2_launch
def test_ros2_launch_fails_when_sim_node_fails(tmp_path):
    t0 = time.monotonic()
    r = ros2_launch('record:=run1', 'real_time_factor:=-1', cwd=tmp_path, timeout=60)
    out = r.stdout + r.stderr
    assert r.returncode == 1 and 'sim_node ended with exit code 2' in out, out
    assert time.monotonic() - t0 < 30 and 'Traceback' not in out, out


# -- the launch file, read (launch is not installed here) --------------------------------

def _tree():
    with open(LAUNCH) as f:
        return ast.parse(f.read())


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and (
        getattr(n.func, 'id', None) == name or getattr(n.func, 'attr', None) == name)]


def _kw(call, key):
    return next(k.value for k in call.keywords if k.arg == key)


def test_launch_file_declares_the_arguments_plan_takes():
    tree = _tree()
    declared = [c.args[0].value for c in _calls(tree, 'DeclareLaunchArgument')]
    arguments = next(ast.literal_eval(n.value) for n in ast.walk(tree)
                     if isinstance(n, ast.Assign) and getattr(n.targets[0], 'id', '') ==
                     'ARGUMENTS')
    assert declared == list(arguments) == list(inspect.signature(launch_demo.plan).parameters)
    assert {c.args[0].value: ast.unparse(_kw(c, 'default_value'))
            for c in _calls(tree, 'DeclareLaunchArgument')}['lockstep'] == "'false'"
    # every argument reaches plan, performed in the OpaqueFunction
    plan = _calls(tree, 'plan')[0]
    assert 'LaunchConfiguration(a).perform(context)' in ast.unparse(plan)
    assert [ast.unparse(_kw(c, 'function')) for c in _calls(tree, 'OpaqueFunction')] == \
        ['_processes']


def test_launch_file_shuts_down_on_sim_node_exit_after_the_summary():
    tree = _tree()
    nodes = {_kw(c, 'executable').value: c for c in _calls(tree, 'Node')}
    assert ast.unparse(_kw(nodes['sim_node'], 'ros_arguments')) == 'run.sim'
    assert ast.unparse(_kw(nodes['controller_node'], 'ros_arguments')) == 'run.controller'
    assert [ast.unparse(_kw(c, 'cmd')) for c in _calls(tree, 'ExecuteProcess')] == \
        ['run.summary']
    variables = {n.targets[0].id: n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                 and isinstance(n.targets[0], ast.Name)}
    assert variables['sim'] is nodes['sim_node'] and variables['ctl'] is nodes['controller_node']
    handlers = {}
    for reg in _calls(tree, 'RegisterEventHandler'):
        (on_exit,) = reg.args
        assert getattr(on_exit.func, 'id', None) == 'OnProcessExit'
        target = ast.unparse(_kw(on_exit, 'target_action'))
        handler = _kw(on_exit, 'on_exit')
        assert handler.func.id == '_exited'
        handlers[target] = [ast.unparse(a) for a in handler.args]
    assert handlers['sim'][:2] == ["'sim_node'", '[summary]']
    assert handlers['summary'][0] == "'the summary'"
    assert handlers['summary'][1].startswith('[Shutdown(')
    assert handlers['ctl'] == ["'controller_node'", 'None']
    # the exit handler passes the code on by check_exit (an exception: launch returns 1)
    exited = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and
                  n.name == '_exited')
    assert 'launch_demo.check_exit(name, event.returncode, context.is_shutdown)' in \
        ast.unparse(exited)
