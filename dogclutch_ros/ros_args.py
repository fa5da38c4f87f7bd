"""
The nodes' ``--ros-args`` inputs, checked before rcl sees them and against the parameter table.

rcl refuses a bad ``--params-file`` or ``-p`` rule inside ``rclpy.init`` with an ``RCLError``
(a traceback) and hangs on a FIFO; a file whose sections do not match the node's name is
silently skipped.  Here each file is read by the loader ``dogclutch`` uses, so both tools
refuse the same files with the same line.
"""
from dataclasses import dataclass
import re
import sys

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.impl.implementation_singleton import rclpy_implementation

from .core.param_file import read_sections, rule_value
from .core.params import check_value, did_you_mean, file_values, ParameterError, ROS_NAMES

RCLError = rclpy_implementation.RCLError      # what rcl raises on arguments it cannot use
_TAKES_VALUE = ('-r', '--remap', '-e', '--enclave', '--log-level', '--log-config-file',
                '--log-file-name')


@dataclass(frozen=True)
class Inputs:
    """Parameter files and ``-p`` overrides of the command line, in order."""

    files: tuple
    overrides: tuple          # (name, value) as rcl types the value


def inputs(argv):
    """Read the ``--ros-args`` sections of ``argv``; raise ParameterError on a bad one."""
    files, overrides = [], []
    ros, it = False, iter(argv or ())
    for tok in it:
        if tok == '--ros-args' or (tok == '--' and ros):
            ros = tok == '--ros-args'
            continue
        if not ros or tok not in ('--params-file', '-p', '--param') + _TAKES_VALUE:
            continue
        arg = next(it, None)
        if arg is None:
            raise ParameterError(f'{tok} needs a value')
        if tok == '--params-file':
            read_sections(arg)
            files.append(arg)
        elif tok in ('-p', '--param'):
            overrides.append(_rule(tok, arg))
    return Inputs(tuple(files), tuple(o for o in overrides if o is not None))


def _rule(tok, rule):
    name, sep, text = rule.partition(':=')
    if not sep or not re.fullmatch(r'[\w.:/]+', name):
        raise ParameterError(f'{tok} {rule!r} must be name:=value')
    if not text:
        raise ParameterError(f"{tok} {rule!r} has no value (an empty text is {name}:=\"''\")")
    try:
        value = rule_value(text)
    except ParameterError as e:
        why = str(e).removeprefix('line 1: ')
        raise ParameterError(f'{tok} {rule!r}: the value {why}') from None
    return None if ':' in name else (name, value)      # node:name rules: left to rcl


def check(inp, fqn, specs, warn):
    """Refuse files that give the node ``fqn`` nothing and values the table ``specs`` refuses."""
    for path in inp.files:
        for name, value in file_values(path, fqn, warn).items():
            if name in specs:
                check_value(name, value, specs)
    for name, value in inp.overrides:
        if name in specs:
            check_value(name, value, specs)
        else:
            unknown_override(name, fqn, specs, warn)


def unknown_override(name, fqn, known, warn):
    """Warn that ``-p name`` sets no parameter of ``fqn`` (none of ``known``'s): rcl ignores it."""
    if not name.startswith('qos_overrides.') and name not in ROS_NAMES:
        warn(f'-p {name}: {fqn} has no such parameter' +
             did_you_mean(name, [*known, *ROS_NAMES]) + ' (ignored)')


def descriptor(s, constraints=None):
    """ROS descriptor of a table entry: its range also as a range rcl enforces on set."""
    number = isinstance(s.default, (int, float)) and not isinstance(s.default, bool)
    d = ParameterDescriptor(description=f'{s.description} [{s.unit}]',
                            additional_constraints=constraints or s.range_text,
                            read_only=s.read_only,
                            dynamic_typing=number)         # -p m:=6 (an integer) is a double
    if number and s.lo is not None and s.hi is not None:
        if s.integer:
            d.integer_range = [IntegerRange(from_value=s.lo, to_value=s.hi, step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(s.lo),
                                                         to_value=float(s.hi))]
    return d


def fail(prog, e):
    """Print ``prog: error: ...`` on one line (rcl appends the C sources it passed); return 2."""
    text = re.sub(r'(, at /[^,]*)+$', '', ' '.join(str(e).split()))
    print(f'{prog}: error: {text}', file=sys.stderr)
    return 2
