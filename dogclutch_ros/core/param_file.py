"""
ROS 2 parameter files read the way rcl and rclpy read them, for ``dogclutch`` and the nodes.

rcl (``rcl_yaml_param_parser``) types every unquoted scalar itself: ``yes``/``on`` are bools,
``010`` is octal, ``3e9`` and ``.nan`` are doubles, ``null`` is the text "null"; a quoted
scalar or ``!!str`` is a string.  It refuses aliases, keys that are not names and values
outside ``ros__parameters``.  rclpy applies the sections whose key matches the node's fully
qualified name (``/*`` one name, ``/**`` any number), in file order.  Reading files here the
same way lets the nodes refuse a bad file with one line before rcl sees it.
"""
from dataclasses import dataclass
import math
import os
import re
import stat
import sys

import yaml


class ParameterError(ValueError):
    """A parameter value is missing, of the wrong type or out of its allowed range."""


MAX_BYTES = 1 << 20             # a parameter file is a few kB; refuse to slurp a disk image
_TRUE = {'y', 'Y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'}
_FALSE = {'n', 'N', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'}
_INT = re.compile(r'[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)')          # strtol, base 0
_FLOAT = re.compile(r'[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|[+-]?\.?(inf|infinity|nan)', re.I)
_TOKEN = re.compile(r'\w+|\*|\*\*')
_STR_TAG = 'tag:yaml.org,2002:str'


@dataclass(frozen=True)
class Section:
    """One ``<node key>: ros__parameters:`` block: its key (with a leading /) and values."""

    key: str
    values: dict
    line: int

    def applies_to(self, fqn):
        """Return whether rclpy gives this section to the node ``fqn`` (``/*``: one name)."""
        return re.fullmatch(self.key.replace('/*', r'(/\w+)'), fqn) is not None


class _Bad(Exception):
    pass


class _Loader(yaml.SafeLoader):
    """Keeps explicit tags only (rcl types plain scalars itself) and refuses aliases."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            line = self.peek_event().start_mark.line + 1
            raise _Bad(f'uses a YAML alias (line {line}), which ROS does not support')
        return super().compose_node(parent, index)

    def compose_scalar_node(self, anchor):
        tag = self.peek_event().tag
        node = super().compose_scalar_node(anchor)
        node.tag = tag or ''
        return node


def scalar(text, quoted=False):
    """Value of one YAML scalar as rcl types it (bool, int, float or str)."""
    if quoted:
        return text
    if text in _TRUE or text in _FALSE:
        return text in _TRUE
    if _INT.fullmatch(text):
        body = text.lstrip('+-')
        v = int(body, 8 if body[0] == '0' and body[1:2] not in ('x', 'X', '') else 0)
        v = -v if text.startswith('-') else v
        if -2 ** 63 <= v < 2 ** 63:
            return v
    if _FLOAT.fullmatch(text):
        if out_of_double(text):
            return text                      # strtod over- or underflows: rcl keeps the text
        return float(text.replace('.', '', 1) if re.search('[iInN]', text) else text)
    return text


def out_of_double(text):
    """Tell whether ``text``, a YAML float, over- or underflows a double (also to a subnormal)."""
    if not _FLOAT.fullmatch(text) or re.search('[iInN]', text):
        return False
    v = float(text)
    return math.isinf(v) or (abs(v) < sys.float_info.min
                             and re.search('[1-9]', re.sub(r'[eE].*', '', text)) is not None)


def _value(node):
    if isinstance(node, yaml.ScalarNode):
        return scalar(node.value, node.style in ('"', "'") or node.tag == _STR_TAG)
    if isinstance(node, yaml.SequenceNode):
        if not node.value or not all(isinstance(n, yaml.ScalarNode) for n in node.value):
            raise _Bad(f'line {node.start_mark.line + 1}: a parameter array must hold '
                       'values of one type (not empty, not nested)')
        vals = [_value(n) for n in node.value]
        if len({type(v) for v in vals}) > 1:
            raise _Bad(f'line {node.start_mark.line + 1}: array mixes types {vals!r}')
        return vals
    raise _Bad(f'line {node.start_mark.line + 1}: a value must be a scalar or an array, '
               'not a mapping')


def rule_value(text):
    """Value of a ``-p name:=value`` rule as rcl reads it (YAML, one scalar or array)."""
    try:
        node = yaml.compose(text, Loader=_Loader)
        if node is None:
            raise _Bad('has no value')
        return _value(node)
    except yaml.YAMLError as e:
        raise ParameterError(f'is not a YAML value: {_yaml_message(e)}') from None
    except _Bad as e:
        raise ParameterError(str(e)) from None


def _key(node):
    if not isinstance(node, yaml.ScalarNode):
        raise _Bad(f'line {node.start_mark.line + 1}: a key must be a name, not a '
                   f'{"list" if isinstance(node, yaml.SequenceNode) else "mapping"}')
    return node.value


def _params(node, prefix, out, lines, ns):
    """
    Flatten ``ros__parameters`` (nested mappings give dotted names, as in ROS).

    A name given twice (``a.b`` also as ``a: {b: ...}``) is refused: rcl would take the last
    without a word, and which one the author meant is a guess.
    """
    for k, v in node.value:
        name, line = prefix + _key(k), k.start_mark.line + 1
        if isinstance(v, yaml.MappingNode):
            _params(v, name + '.', out, lines, ns)
            continue
        if name in lines:
            raise _Bad(f"line {line}: parameter '{name}' is given twice in the section for "
                       f'{ns} (first on line {lines[name]})')
        out[name], lines[name] = _value(v), line
    return out


def _sections(node, ns, out):
    for k, v in node.value:
        key, line = _key(k), k.start_mark.line + 1
        if key == 'ros__parameters':
            if not ns:
                raise _Bad(f'line {line}: ros__parameters outside a node section')
            if not isinstance(v, yaml.MappingNode):
                raise _Bad(f'line {line}: ros__parameters of {ns} must be a mapping of names '
                           'to values')
            first = next((s.line for s in out if s.key == ns), None)
            if first is not None:          # rcl would merge them: a pasted block's leftover
                raise _Bad(f'line {line}: a second section for {ns} (the first on line '
                           f'{first}): give each node its parameters in one section')
            out.append(Section(ns, _params(v, '', {}, {}, ns), line))
            continue
        tokens = key.strip('/').split('/')
        if not all(_TOKEN.fullmatch(t) for t in tokens):
            raise _Bad(f"line {line}: '{key}' is not a node name (letters, digits, _, "
                       '/* or /**)')
        if not isinstance(v, yaml.MappingNode):
            raise _Bad(f"line {line}: '{key}' must hold 'ros__parameters:' (a node section), "
                       'not a value')
        _sections(v, ns + '/' + '/'.join(tokens), out)
    return out


def _yaml_message(e):
    mark = getattr(e, 'problem_mark', None)
    if getattr(e, 'problem', None):
        return e.problem + (f' (line {mark.line + 1})' if mark else '')
    return ' '.join(str(e).split())


def read_sections(path):
    """All node sections of a parameter file, in file order.  Raise ParameterError."""
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            kind = 'a directory' if stat.S_ISDIR(st.st_mode) else 'not a regular file'
            raise ParameterError(f'parameter file {path} is {kind}')
        if st.st_size > MAX_BYTES:
            raise ParameterError(f'parameter file {path} is {st.st_size} bytes: not a '
                                 f'parameter file (at most {MAX_BYTES})')
        with open(path, 'rb') as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as e:
        raise ParameterError(f'cannot read parameter file {path}: {e.strerror}') from None
    try:
        text = data.decode('utf-8-sig')
    except UnicodeDecodeError as e:
        raise ParameterError(f'parameter file {path} is not UTF-8 text (byte {e.start}): '
                             'binary data?') from None
    out = []
    try:
        for doc in yaml.compose_all(text, Loader=_Loader):
            if doc is None:
                continue
            if not isinstance(doc, yaml.MappingNode):
                raise _Bad(f'line {doc.start_mark.line + 1}: holds a YAML '
                           f'{"list" if isinstance(doc, yaml.SequenceNode) else "scalar"}, '
                           'not node sections (<node>: ros__parameters: ...)')
            _sections(doc, '', out)
    except yaml.YAMLError as e:
        raise ParameterError(f'parameter file {path} is not valid YAML: '
                             f'{_yaml_message(e)}') from None
    except _Bad as e:
        raise ParameterError(f'parameter file {path}: {e}') from None
    if not out:
        raise ParameterError(f'parameter file {path} is empty: it has no '
                             '<node>: ros__parameters: section')
    return out


def node_values(path, fqn):
    """Values a file gives the node ``fqn``, merged as rclpy does; error if none applies."""
    sections = read_sections(path)
    vals = {}
    for sect in sections:
        if sect.applies_to(fqn):
            vals.update(sect.values)
    if not any(s.applies_to(fqn) for s in sections):
        keys = ', '.join(s.key for s in sections)
        raise ParameterError(f'parameter file {path} has no section for {fqn} (it has '
                             f"{keys}): key it '/**:' or '{fqn}:'")
    return vals
