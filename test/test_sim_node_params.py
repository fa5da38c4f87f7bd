"""sim_node's parameter files, -p values and ranges, through real processes over DDS."""
import os
import signal

from bad_files import CASES, make
from conftest import CONFIG
import pytest
import rosutil
from rosutil import Probe, Proc, spin_until

rosutil.isolate()

# The most distinct cases: what rcl ended in a traceback, what it skipped silently, values.
NODE_CASES = [c for c in CASES if c.name in {
    'not_yaml', 'yaml_list', 'no_ros_parameters', 'directory', 'missing', 'fifo', 'binary',
    'alias', 'wrong_node_key', 'empty', 'comment_only', 'unknown_only', 'quoted_number',
    'nan', 'k_1e308', 'm_1e-12', 'axial_frequency', 'node_setting_out_of_range',
    'value_before_ros_parameters', 'mixed_array', 'empty_array', 'duplicate_parameter',
    'duplicate_section'}]
RUN_SHORT = ('-p', 't_end:=0.01', '-p', 'real_time_factor:=0.0')


def one_line(proc):
    try:
        proc.wait(60)
    finally:
        proc.stop(signal.SIGKILL)            # never left running when it hangs (old code)
    out = proc.output()
    assert 'Traceback' not in out and 'RCLError' not in out and '[rcl]' not in out, out
    return out.strip().splitlines()


@pytest.mark.parametrize('case', NODE_CASES, ids=[c.name for c in NODE_CASES])
def test_bad_file_is_one_line_and_exit_2(tmp_path, case):
    proc = Proc('sim_node', '--ros-args', '--params-file', make(tmp_path, case),
                log_dir=str(tmp_path))
    lines = one_line(proc)
    assert proc.p.returncode == 2 and len(lines) == 1, lines
    assert lines[0].startswith('sim_node: error:')
    for w in case.words:
        assert w in lines[0]


def test_unknown_key_is_a_warning_naming_it(tmp_path):
    case = next(c for c in CASES if c.name == 'unknown_key')
    proc = Proc('sim_node', '--ros-args', '--params-file', make(tmp_path, case), *RUN_SHORT,
                log_dir=str(tmp_path))
    assert proc.wait(60) == 0, proc.output()
    warn = [ln for ln in proc.output().splitlines() if 'WARN' in ln]
    assert len(warn) == 1 and "has no parameter 'mass' (ignored)" in warn[0]


def test_unknown_p_is_a_warning_with_the_name_it_is_likely_a_typo_of(tmp_path):
    proc = Proc('sim_node', '--ros-args', '-p', 'muu:=0.1', *RUN_SHORT, log_dir=str(tmp_path))
    assert proc.wait(60) == 0, proc.output()
    warn = [ln for ln in proc.output().splitlines() if 'WARN' in ln]
    assert len(warn) == 1 and warn[0].endswith(
        "-p muu: /sim_node has no such parameter (did you mean 'mu'?) (ignored)"), warn


@pytest.mark.parametrize('rule,words', [
    ('record:=', ["'record:='", 'no value']),
    ('rate_hz:=-5', ["'rate_hz'", '-5', '>= 10']),
    ('rate_hz:=-5.0', ["'rate_hz'", '-5', '>= 10']),
    ('k:=1e308', ["'k'", '<= 1e+11']),
    ('m:={a: 1}', ["'m:={a: 1}'"]),
    ('m:="6"', ["'m'", 'text, not a number']),
    ('figures_max_ticks:=2.5', ["'figures_max_ticks'", '2.5', 'integer']),
])
def test_bad_p_value_is_one_line_and_exit_2(tmp_path, rule, words):
    proc = Proc('sim_node', '--ros-args', '-p', rule, log_dir=str(tmp_path))
    lines = one_line(proc)
    assert proc.p.returncode == 2 and len(lines) == 1, lines
    for w in words:
        assert w in lines[0]


@pytest.mark.parametrize('args,words', [
    (('--params-file', 'alias'), ['alias']),
    (('--params-file', 'directory'), ['a directory']),
    (('-p', 'F:='), ["'F:='", 'no value']),
    (('-p', 'rate_hz:=-5'), ["'rate_hz'", '-5', '> 0']),
])
def test_controller_node_bad_input_is_one_line_and_exit_2(tmp_path, args, words):
    if args[0] == '--params-file':
        args = (args[0], make(tmp_path, next(c for c in CASES if c.name == args[1])))
    proc = Proc('controller_node', '--ros-args', *args, log_dir=str(tmp_path))
    lines = one_line(proc)
    assert proc.p.returncode == 2 and len(lines) == 1, lines
    assert lines[0].startswith('controller_node: error:')
    for w in words:
        assert w in lines[0]


@pytest.mark.parametrize('remap,fqn', [('__ns:=/a', '/a/sim_node'), ('__node:=other', '/other')])
def test_old_node_keyed_file_under_another_name_is_an_error(tmp_path, remap, fqn):
    f = tmp_path / 'old.yaml'
    f.write_text('sim_node:\n  ros__parameters:\n    dw0_rpm: 500.0\n')
    proc = Proc('sim_node', '--ros-args', '--params-file', str(f), '-r', remap,
                log_dir=str(tmp_path))
    lines = one_line(proc)
    assert proc.p.returncode == 2 and len(lines) == 1, lines
    assert f'no section for {fqn}' in lines[0] and "'/**:'" in lines[0]


@pytest.fixture(scope='module')
def probe():
    import rclpy
    rclpy.init()
    pr = Probe('param_probe')
    yield pr
    pr.destroy()
    rclpy.shutdown()


def _get(probe, node, names, proc):
    from rcl_interfaces.srv import GetParameters
    return probe.call(GetParameters, f'{node}/get_parameters',
                      GetParameters.Request(names=names), proc).values


def test_shipped_file_applies_under_a_namespace(probe, tmp_path):
    proc = Proc('sim_node', '--ros-args', '--params-file', os.path.join(CONFIG, 'case2.yaml'),
                '-r', '__ns:=/a', '-p', 'start_paused:=true', log_dir=str(tmp_path))
    try:
        vals = _get(probe, '/a/sim_node', ['dw0_rpm', 'xi0_deg'], proc)
        assert [v.double_value for v in vals] == [500.0, 23.65]      # case 2, not defaults
    finally:
        proc.stop()


def test_ranges_are_descriptor_ranges_enforced_on_set(probe, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, SetParameters
    from std_srvs.srv import Trigger
    proc = Proc('sim_node', '--ros-args', '--params-file', os.path.join(CONFIG, 'case2.yaml'),
                '-p', 'start_paused:=true', '-p', 'm:=6', log_dir=str(tmp_path))
    try:
        d = probe.call(DescribeParameters, '/sim_node/describe_parameters',
                       DescribeParameters.Request(names=['k', 'z']), proc).descriptors
        assert (d[0].floating_point_range[0].from_value,
                d[0].floating_point_range[0].to_value) == (1e3, 1e11)
        assert (d[1].integer_range[0].from_value, d[1].integer_range[0].to_value) == (1, 1000)
        assert _get(probe, '/sim_node', ['m'], proc)[0].integer_value == 6   # -p m:=6 taken

        def setp(name, value):
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            req = SetParameters.Request(parameters=[Parameter(name=name, value=v)])
            return probe.call(SetParameters, '/sim_node/set_parameters', req, proc).results[0]
        for name, value in (('k', 1e50), ('k', 1e308), ('m', 1e-12)):
            r = setp(name, value)
            assert not r.successful and f'{name} out of range' in r.reason
        r = setp('k', 1e11)                  # in range, but sqrt(k/m) = 1.3e5: fine
        assert r.successful
        r = setp('m', 0.001)                 # now sqrt(k/m) = 1e7 rad/s
        assert not r.successful and 'natural frequency' in r.reason
        res = probe.call(Trigger, '/sim_node/reset', Trigger.Request(), proc)
        assert res.success                   # the node steps on, with accepted values only
        spin_until(probe.node, lambda: proc.p.poll() is None)
    finally:
        proc.stop()
