"""Parameters: defaults load, every bad value is refused with a message naming it."""
import math
import os

from conftest import CONFIG
from dogclutch_ros.core import from_values, load_file, ParameterError
from dogclutch_ros.core.params import check_value, DEG, did_you_mean, NODE_SPEC, RPM, SPEC, \
    SPECS, to_values
import pytest


def test_defaults_are_table_3():
    p = from_values({})
    assert p.z == 10 and p.m == 6.0 and p.k == 3e9 and p.F_act == 150.0
    assert p.phi == pytest.approx(36 * DEG)
    assert p.Phi_b == pytest.approx(5 * DEG)
    assert p.x_f == pytest.approx(0.015)


def test_round_trip_file_units():
    p = from_values({'dw0_rpm': 500.0, 'xi0_deg': 12.0})
    assert p.dw0 == pytest.approx(500 * RPM)
    assert from_values(to_values(p)) == p


@pytest.mark.parametrize('name,value,words', [
    ('m', -1.0, ["'m'", '-1', 'kg', '>= 0.001']),
    ('m', 0.0, ["'m'", '>= 0.001']),
    ('z', 2.5, ["'z'", 'integer']),
    ('z', 0, ["'z'", '>= 1']),
    ('Phi_b_deg', 40.0, ["'Phi_b_deg'", '40', 'pitch', '36']),
    ('x_fed', 0.006, ["'x_fed'", 'h_t']),
    ('x_s_i', 0.02, ["'x_s_i'", 'x0']),
    ('k', math.nan, ["'k'", 'not finite']),
    ('F_act', math.inf, ["'F_act'", 'not finite']),
    ('mu', -0.1, ["'mu'", '>= 0']),
    ('contact', 'sticky', ["'contact'", 'unilateral', 'printed']),
    ('J_s', 'heavy', ["'J_s'", 'not a number']),
    ('no_such', 1.0, ["'no_such'", 'unknown']),
])
def test_bad_value_names_parameter_and_range(name, value, words):
    with pytest.raises(ParameterError) as e:
        from_values({name: value})
    for w in words:
        assert w in str(e.value)


def test_every_spec_default_is_valid():
    for s in SPECS:
        from_values({s.name: s.default})


def test_config_files_load():
    for name in ('default', 'case1', 'case2', 'case3', 'realistic'):
        from_values(load_file(os.path.join(CONFIG, name + '.yaml')))


def test_bad_files(tmp_path):
    missing = tmp_path / 'nope.yaml'
    with pytest.raises(ParameterError, match='cannot read'):
        load_file(str(missing))
    broken = tmp_path / 'broken.yaml'
    broken.write_text('sim_node: [ros__parameters')
    with pytest.raises(ParameterError, match='not valid YAML'):
        load_file(str(broken))
    other = tmp_path / 'other.yaml'
    other.write_text('other_node:\n  ros__parameters:\n    m: 1.0\n')
    with pytest.raises(ParameterError, match='no section for /sim_node'):
        load_file(str(other))


def test_ros_style_numbers_in_files(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('/**:\n  ros__parameters:\n    k: 3.0e9\n    rate_hz: 1000.0\n')
    assert load_file(str(f)) == {'k': 3e9}


@pytest.mark.parametrize('name', ['tick_work_budget', 'figures_max_ticks', 'realtime_priority'])
def test_the_tables_counts_are_whole_numbers(name):
    with pytest.raises(ParameterError, match=f"'{name}' = 2.5 must be an integer"):
        check_value(name, 2.5, NODE_SPEC)
    assert check_value(name, 20.0, NODE_SPEC) == 20 and isinstance(
        check_value(name, 20.0, NODE_SPEC), int)


def test_an_unknown_name_gets_the_likely_one():
    assert did_you_mean('muu', SPEC) == " (did you mean 'mu'?)"
    assert did_you_mean('zzzzzzzz', SPEC) == ''


def test_a_unitless_value_is_named_without_a_unit():
    # the table writes no unit as '-': "'z' = 0 - is out of range" read as a minus
    for values, text in (({'z': 0}, "'z' = 0 is out of range"),
                         ({'mu': 5.0}, "'mu' = 5 is out of range"),
                         ({'m': 0.0}, "'m' = 0 kg is out of range")):
        with pytest.raises(ParameterError) as e:
            from_values(values)
        assert text in str(e.value), e.value
