"""
The two kinds of numbers the automaton's definitions are evaluated on.

Guards, jumps and dynamics in :mod:`dogclutch_ros.core.automaton` are written once, with
``xp.where`` instead of ``if``, so the same expressions serve one engagement (``SCALAR``:
Python floats, what the node steps at 1 kHz) and a batch of them (``ARRAY``: numpy arrays,
what a sweep steps).  Only the operations used there are provided.
"""
import math
import operator
from types import SimpleNamespace

import numpy as np


def _where(cond, a, b):
    return a if cond else b


SCALAR = SimpleNamespace(where=_where, copysign=math.copysign, maximum=max, not_=operator.not_,
                         exp=math.exp, cos=math.cos, sin=math.sin, hypot=math.hypot,
                         atan2=math.atan2, floor=math.floor, log=math.log)
ARRAY = SimpleNamespace(where=np.where, copysign=np.copysign, maximum=np.maximum,
                        not_=np.logical_not, exp=np.exp, cos=np.cos, sin=np.sin, hypot=np.hypot,
                        atan2=np.arctan2, floor=np.floor, log=np.log)
