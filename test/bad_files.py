"""
Parameter files a user or a hostile tester may hand to ``dogclutch`` and sim_node.

Each case: what the file holds, the exit code both tools give, words of their one line and
whether sim_node takes the same file the same way.
"""
import os
from typing import NamedTuple

P = '/**:\n  ros__parameters:\n'        # the section every node name and namespace gets


class Case(NamedTuple):
    """One file: its body (text, bytes, or DIR / MISSING / FIFO), exit code, words."""

    name: str
    body: object
    code: int
    words: tuple
    node: bool = True


DIR, MISSING, FIFO = object(), object(), object()

CASES = [
    Case('not_yaml', 'sim_node: [ros__parameters\n', 2, ('not valid YAML', 'line')),
    Case('yaml_list', '- m: 6.0\n- k: 3.0e9\n', 2, ('list', 'node sections')),
    Case('scalar', 'just text\n', 2, ('scalar',)),
    Case('no_ros_parameters', 'sim_node:\n  m: 6.0\n', 2, ("'m'", 'ros__parameters')),
    Case('ros_parameters_list', 'sim_node:\n  ros__parameters:\n    - m\n', 2,
         ('ros__parameters', 'mapping')),
    Case('ros_parameters_null', 'sim_node:\n  ros__parameters:\n', 2,
         ('ros__parameters', 'mapping')),
    Case('value_before_ros_parameters', '/**:\n  other: 3\n' + P[4:] + '    m: 6.0\n', 2,
         ("'other'", 'ros__parameters')),
    Case('directory', DIR, 2, ('a directory',)),
    Case('missing', MISSING, 2, ('cannot read', 'No such file')),
    Case('fifo', FIFO, 2, ('not a regular file',)),
    Case('binary', b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe', 2, ('not UTF-8',)),
    Case('latin1_comment', b'/**:\n  ros__parameters:\n    m: 6.0  # \xe9\n', 2,
         ('not UTF-8',)),
    Case('nul_byte', P + '    m: 6.0\x00\n', 2, ('not valid YAML',)),
    Case('alias', P + '    m: &a 6.0\n    J_s: *a\n', 2, ('alias', 'line 4')),
    Case('anchor_without_alias', P + '    m: &a 6.0\n', 0, ()),
    Case('wrong_node_key', 'other_node:\n  ros__parameters:\n    m: 6.0\n', 2,
         ('no section for /sim_node', '/other_node', "'/**:'")),
    Case('controller_only', '/**/controller_node:\n  ros__parameters:\n    F: 100.0\n', 2,
         ('no section for /sim_node',)),
    Case('other_namespace', 'a:\n  sim_node:\n    ros__parameters:\n      m: 6.0\n', 2,
         ('no section for /sim_node', '/a/sim_node')),
    Case('key_not_a_name', 'sim-node:\n  ros__parameters:\n    m: 6.0\n', 2,
         ("'sim-node'", 'not a node name')),
    Case('star_star_ok', P + '    m: 6.0\n', 0, ()),
    Case('slash_name_ok', '/sim_node:\n  ros__parameters:\n    m: 6.0\n', 0, ()),
    Case('star_ok', '/*:\n  ros__parameters:\n    m: 6.0\n', 0, ()),
    Case('empty', '', 2, ('empty',)),
    Case('comment_only', '# the values come later\n\n', 2, ('empty',)),
    Case('empty_ros_parameters', '/**:\n  ros__parameters: {}\n', 2, ('sets no parameter',)),
    Case('unknown_only', P + '    mass: 6.0\n', 2, ('sets no parameter', 'mass')),
    Case('unknown_key', P + '    m: 6.0\n    mass: 6.0\n', 2, ("has no parameter 'mass'",)),
    Case('quoted_number', P + '    m: "6.0"\n', 2, ("'m'", "'6.0'", 'text, not a number')),
    Case('single_quoted_number', P + "    m: '6.0'\n", 2, ("'m'", 'text, not a number')),
    Case('str_tag', P + '    m: !!str 6.0\n', 2, ("'m'", 'text, not a number')),
    Case('yaml11_exponent_ok', P + '    k: 3.0e9\n    m: 6\n', 0, ()),
    Case('nan', P + '    k: .nan\n', 2, ("'k'", 'not finite')),
    Case('inf', P + '    F_act: .inf\n', 2, ("'F_act'", 'not finite')),
    Case('overflow', P + '    k: 1e400\n', 2, ("'k'", 'not a number', 'overflows')),
    Case('underflow', P + '    x0: 1e-320\n', 2, ("'x0'", 'not a number', 'underflows')),
    Case('subnormal', P + '    chamfer_depth: 5e-324\n', 2, ("'chamfer_depth'", 'underflows')),
    Case('bool_for_number', P + '    m: yes\n', 2, ("'m'", 'not a number')),
    Case('null_for_number', P + '    m: null\n', 2, ("'m'", "'null'", 'not a number')),
    Case('empty_array', P + '    m: []\n', 2, ('array',)),
    Case('mixed_array', P + '    profile_t: [1, 2.0]\n', 2, ('array mixes types',)),
    Case('mass_negative', P + '    m: -6.0\n', 2, ("'m'", '-6', 'kg', '>= 0.001')),
    Case('k_1e50', P + '    k: 1.0e50\n', 2, ("'k'", 'N/m', '<= 1e+11')),
    Case('k_1e100', P + '    k: 1.0e100\n', 2, ("'k'", '<= 1e+11')),
    Case('k_1e308', P + '    k: 1.0e308\n', 2, ("'k'", '<= 1e+11')),
    Case('m_1e-12', P + '    m: 1.0e-12\n', 2, ("'m'", '>= 0.001')),
    Case('axial_frequency', P + '    k: 1.0e11\n    m: 0.001\n', 2,
         ("'k'", "'m'", 'natural frequency', '<= 1e+06 rad/s')),
    Case('side_frequency', P + '    k_t: 1.0e11\n    J_g: 1.0e-7\n', 2,
         ("'k_t'", "'J_g'", 'natural frequency')),
    Case('z_fraction', P + '    z: 2.5\n', 2, ("'z'", 'integer')),
    Case('backlash_over_pitch', P + '    Phi_b_deg: 40.0\n', 2, ("'Phi_b_deg'", 'pitch')),
    Case('contact_choice', P + '    contact: sticky\n', 2, ("'contact'", 'unilateral')),
    Case('node_setting_out_of_range', P + '    rate_hz: -5.0\n', 2, ("'rate_hz'", '>= 10')),
    Case('t_end_too_long', P + '    t_end: 1.0e10\n', 2, ("'t_end'", '<= 1e+09')),
    Case('second_document_list', P + '    m: 6.0\n---\n- 1\n', 2, ('list',)),
    Case('duplicate_parameter', P + '    m: 6.0\n    k: 3.0e9\n    m: 7.0\n', 2,
         ("'m'", 'twice', 'section for /**', 'line 5', 'line 3', 'duplicate_parameter.yaml')),
    Case('duplicate_dotted', P + '    a:\n      b: 1\n    a.b: 2\n', 2,
         ("'a.b'", 'twice', 'line 5', 'line 4')),
    Case('duplicate_section', P + '    m: 6.0\n' + P + '    k: 3.0e9\n', 2,
         ('second section for /**', 'line 5', 'line 2', 'duplicate_section.yaml')),
    Case('duplicate_section_spelled_two_ways', 'sim_node:\n  ros__parameters:\n    m: 6.0\n'
         '/sim_node:\n  ros__parameters:\n    k: 3.0e9\n', 2,
         ('second section for /sim_node', 'line 5', 'line 2')),
    Case('same_parameter_in_two_sections_ok', P + '    m: 6.0\n/*:\n  ros__parameters:\n'
         '    m: 7.0\n', 0, ()),
    Case('too_large', P + '    m: 6.0\n' + '#' * (1 << 20) + '\n', 2, ('bytes',)),
]


def make(tmp_path, case):
    """Write the case's file under ``tmp_path``; return its path."""
    path = str(tmp_path / f'{case.name}.yaml')
    if case.body is DIR:
        os.mkdir(path)
    elif case.body is FIFO:
        os.mkfifo(path)                 # root reads any file: a FIFO is what cannot be read
    elif case.body is not MISSING:
        with open(path, 'wb') as f:
            f.write(case.body if isinstance(case.body, bytes) else case.body.encode())
    return path
