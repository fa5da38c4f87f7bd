"""
The two kinds of numbers the automaton's definitions are evaluated on.

Guards, jumps and dynamics in :mod:`dogclutch_ros.core.automaton` and the event rules of
:mod:`dogclutch_ros.core.channel` are written once, with ``xp.where`` instead of ``if``, so
the same expressions serve one engagement (``SCALAR``: Python floats, what the node steps at
1 kHz) and a batch of them (``ARRAY``: numpy arrays, what a sweep steps).  Only the
operations used there are provided.  :func:`rule` compiles such a definition for floats.
"""
import ast
import functools
import inspect
import math
import operator
import textwrap
from types import SimpleNamespace

import numpy as np


def _where(cond, a, b):
    return a if cond else b


SCALAR = SimpleNamespace(where=_where, copysign=math.copysign, maximum=max, not_=operator.not_,
                         exp=math.exp, cos=math.cos, sin=math.sin, hypot=math.hypot,
                         atan2=math.atan2, floor=math.floor, log=math.log, ulp=math.ulp)
ARRAY = SimpleNamespace(where=np.where, copysign=np.copysign, maximum=np.maximum,
                        not_=np.logical_not, exp=np.exp, cos=np.cos, sin=np.sin, hypot=np.hypot,
                        atan2=np.arctan2, floor=np.floor, log=np.log, ulp=np.spacing)

# xp's operations on floats, as :func:`rule` writes them (where, not_, any, minimum, maximum:
# by _ForFloats)
_FLOAT_OPS = {'sqrt': 'math.sqrt', 'log': 'math.log',
              'exp': 'math.exp', 'copysign': 'math.copysign', 'floor': 'math.floor',
              'cos': 'math.cos', 'sin': 'math.sin', 'hypot': 'math.hypot',
              'atan2': 'math.atan2', 'ulp': 'math.ulp'}
# xp.minimum(a, b) as min(a, b) picks it, b only where b < a (a at a tie or a nan); maximum
# b where b > a.  Written as a comparison: the builtins' argument parsing cost ~0.1 us a call,
# some 550 calls in case 1's run (the search's bounds, horizon, nudge)
_PICK = {'minimum': ast.Gt, 'maximum': ast.Lt}
_RULES = set()                   # (module, name) of each rule, so a rule's call finds .scalar


class _ForFloats(ast.NodeTransformer):
    """
    ``xp.where(c, a, b)`` to ``a if c else b``, ``xp.not_`` to ``not``, the others to math's.

    And a mask's ``&``, ``|`` to ``and``, ``or``: on the definitions' bools they are the
    same, and short-circuit.  A name bound to ``xp.where`` (``w = xp.where``) is where.  A
    record (a NamedTuple of the module, ``Witness(a, b, c, tag)``) given all its fields is
    made by ``tuple.__new__``, as its own ``__new__`` makes it, without that Python frame
    (~0.2 us of ~0.4: some 300 records in case 1's run).
    """

    def __init__(self, module, scope, local):
        self.module = module
        self.scope, self.local = scope, local    # fn's globals and local names
        self.where = set()
        self.temps = 0                           # names of minimum's, maximum's operands

    def visit_FunctionDef(self, node):
        for st in ast.walk(node):                # the names bound to xp.where
            if isinstance(st, ast.Assign) and len(st.targets) == 1:
                pairs = ([(st.targets[0], st.value)] if not isinstance(st.value, ast.Tuple)
                         else zip(getattr(st.targets[0], 'elts', ()), st.value.elts))
                self.where |= {t.id for t, v in pairs if isinstance(t, ast.Name)
                               and _is_xp(v, 'where')}
        self.generic_visit(node)
        return node

    def visit_BinOp(self, node):
        self.generic_visit(node)
        op = {ast.BitAnd: ast.And, ast.BitOr: ast.Or}.get(type(node.op))
        return node if op is None else ast.BoolOp(op(), [node.left, node.right])

    def visit_Call(self, node):
        self.generic_visit(node)
        f = node.func
        if isinstance(f, ast.Name) and f.id in self.where:
            return ast.IfExp(*node.args)
        if isinstance(f, ast.Name) and (self.module, f.id) in _RULES:   # a rule calling one
            node.func = ast.Attribute(f, 'scalar', ast.Load())
            return node
        if isinstance(f, ast.Name) and self._whole_record(f.id, node):
            return ast.Call(ast.Attribute(ast.Name('tuple', ast.Load()), '__new__', ast.Load()),
                            [f, ast.Tuple(node.args, ast.Load())], [])
        if not _is_xp(f):
            return node
        if f.attr == 'where':
            return ast.IfExp(*node.args)
        if f.attr == 'any':                      # a float's own truth
            return node.args[0]
        if f.attr == 'not_':
            return ast.UnaryOp(ast.Not(), node.args[0])
        if f.attr in _PICK:                      # b if a > b else a: each operand once
            a, b = (f'_xp_{self.temps}', f'_xp_{self.temps + 1}')
            self.temps += 2
            test = ast.Compare(ast.NamedExpr(ast.Name(a, ast.Store()), node.args[0]),
                               [_PICK[f.attr]()],
                               [ast.NamedExpr(ast.Name(b, ast.Store()), node.args[1])])
            return ast.IfExp(test, ast.Name(b, ast.Load()), ast.Name(a, ast.Load()))
        node.func = ast.parse(_FLOAT_OPS[f.attr], mode='eval').body
        return node

    def _whole_record(self, name, call):
        """Tell whether ``call`` makes the module's NamedTuple ``name`` from all its fields."""
        cls = self.scope.get(name)
        return (name not in self.local and isinstance(cls, type) and issubclass(cls, tuple)
                and hasattr(cls, '_fields') and not call.keywords
                and len(call.args) == len(cls._fields)
                and not any(isinstance(a, ast.Starred) for a in call.args))


def _is_xp(node, attr=None):
    """Tell whether ``node`` is ``xp.<attr>`` (any attribute of xp without attr)."""
    return (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
            and node.value.id == 'xp' and attr in (None, node.attr))


def rule(fn):
    """
    Mark ``fn`` written with xp: one definition for rows (arrays) and for floats.

    ``fn.scalar`` is fn's own source compiled again with xp's calls replaced by Python's
    (:class:`_ForFloats`), so the Simulator's 1 kHz steps pay no ``where`` call and take
    only the branch they need, and both paths run the same definition.  The rule returned
    runs ``fn.scalar`` where its ``xp`` is SCALAR and fn itself for any other xp.  Inside
    ``fn.scalar`` xp is only passed on, to definitions that are not rules; ``&`` and ``|``
    there join bools only (they become ``and``, ``or``).  The module of ``fn`` imports math.
    """
    module = fn.__module__
    if fn.__globals__.get('math') is not math:
        raise ImportError(f'{module} must import math for its rules compiled for floats')
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    tree.body[0].decorator_list = []
    tree = ast.fix_missing_locations(
        _ForFloats(module, fn.__globals__, fn.__code__.co_varnames).visit(tree))
    ast.increment_lineno(tree, fn.__code__.co_firstlineno - 1)
    _RULES.add((module, fn.__name__))
    scope = {}
    exec(compile(tree, fn.__code__.co_filename, 'exec'), fn.__globals__, scope)
    scalar = scope[fn.__name__]
    at = list(inspect.signature(fn).parameters).index('xp')

    @functools.wraps(fn)
    def by_kind(*args, **kw):
        xp = args[at] if len(args) > at else kw.get('xp', SCALAR)
        return (scalar if xp is SCALAR else fn)(*args, **kw)
    by_kind.scalar = scalar
    return by_kind
