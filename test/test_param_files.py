"""Parameter files: ``dogclutch`` refuses every bad one with one line, reads them as rcl does."""
import math
import os
import subprocess
import sys

from bad_files import CASES, make
from conftest import CONFIG
from dogclutch_ros.core import load_file, ParameterError
from dogclutch_ros.core.params import NODE_SPECS, SPECS
import pytest
import rosutil

rosutil.isolate()                         # test_rcl_reads_... makes a node
EXE = os.path.join(os.path.dirname(sys.executable), 'dogclutch')


def simulate(*args):
    return subprocess.run([EXE, 'simulate', '--t-end', '0.01', '--json', *args],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('case', CASES, ids=[c.name for c in CASES])
def test_every_bad_file_is_one_line_and_exit_2(tmp_path, case):
    r = simulate('--params', make(tmp_path, case))
    assert r.returncode == case.code, r.stderr
    assert 'Traceback' not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == (1 if case.words else 0), r.stderr
    prefix = 'dogclutch: warning:' if case.code == 0 else 'dogclutch: error:'
    for w in case.words:
        assert w in r.stderr
    assert not lines or lines[0].startswith(prefix)


@pytest.mark.parametrize('dt_out', ['1e-300', '0', '-1', 'nan'])
def test_dt_out_bounded_by_the_number_of_rows(tmp_path, dt_out):
    r = simulate('--params', os.path.join(CONFIG, 'case1.yaml'), f'--dt-out={dt_out}',
                 '--csv', str(tmp_path / 'x.csv'))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert '--dt-out' in r.stderr and '1000000 output rows' in r.stderr
    assert not (tmp_path / 'x.csv').exists()


def test_every_number_has_a_finite_range_that_holds_its_default():
    for s in SPECS + NODE_SPECS:
        if s.choices or isinstance(s.default, (bool, str)):
            continue
        assert s.lo is not None and s.hi is not None and s.lo < s.hi, s.name
        assert s.lo <= s.default <= s.hi, s.name


def test_shipped_files_apply_to_any_name_and_namespace():
    for name in ('default', 'case1', 'case2', 'case3', 'realistic'):
        path = os.path.join(CONFIG, name + '.yaml')
        assert load_file(path) == load_file(path, '/a/b/sim_node') == load_file(path, '/other')


def test_node_name_matching_is_rclpy_s():
    # rclpy: '/*' is one name, '/**' any number; later sections win (see test_rcl_reads_...)
    from dogclutch_ros.core.param_file import Section
    s = {k: Section(k, {}, 1) for k in ('/**', '/*', '/sim_node', '/a/*', '/**/sim_node')}
    assert [k for k in s if s[k].applies_to('/sim_node')] == ['/**', '/*', '/sim_node',
                                                              '/**/sim_node']
    assert [k for k in s if s[k].applies_to('/a/sim_node')] == ['/**', '/a/*', '/**/sim_node']


# Scalars rcl types itself (rcl_yaml_param_parser), as in the file, and what it reads.
RCL_SCALARS = ['yes', 'Off', 'tRue', '010', '08', '0x1F', '+5', '5.', '.5', '3.0e9', '3e9',
               '1e-12', '1e400', '4.9e-324', '.NaN', '-.inf', 'inf', '1_000', 'null', '~',
               '"6.0"', "'7'", '!!str 6', '!!float 6', '9223372036854775808']


def test_rcl_reads_files_as_the_loader_does(tmp_path):
    """The loader against real rcl: every scalar gets the same type and value."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from dogclutch_ros.core.param_file import node_values
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    p0: 1\n' +
                 ''.join(f'    s{i}: {t}\n' for i, t in enumerate(RCL_SCALARS)) +
                 '/*:\n  ros__parameters:\n    p1: 2\n' +
                 'sim_node:\n  ros__parameters:\n    p0: 3\n')
    ctx = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(f)], context=ctx)
    try:
        node = Node('sim_node', context=ctx, automatically_declare_parameters_from_overrides=True)
        mine = node_values(str(f), '/sim_node')
        for name, v in mine.items():
            r = node.get_parameter(name).value
            assert type(r) is type(v), (name, r, v)
            assert r == v or (math.isnan(r) and math.isnan(v)), (name, r, v)
        node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_loader_errors_are_parameter_errors(tmp_path):
    with pytest.raises(ParameterError, match='no section for /a/sim_node'):
        f = tmp_path / 'old.yaml'
        f.write_text('sim_node:\n  ros__parameters:\n    m: 6.0\n')
        load_file(str(f), '/a/sim_node')
