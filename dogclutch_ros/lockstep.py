"""
The stamped command interface of sim_node and its lockstep gate, without ROS.

``joint_commands`` (sensor_msgs/JointState) carries efforts by joint name: ``sleeve_axial``
the actuator force F_act [N], ``sleeve`` the motor torque T_s [N m], ``gear`` the load torque
T_g [N m] (Eq. 22-24).  Its header stamp names the tick it answers: the stamp of the
joint_states message the controller computed it from.
"""
from dataclasses import dataclass
import math

from .interface import AXIAL, GEAR, JOINTS, SLEEVE


@dataclass(frozen=True)
class Command:
    """Inputs held over the next ticks: F_act [N], T_s, T_g [N m]; ``t`` sim time received."""

    F: float
    T_s: float
    T_g: float
    t: float


class CommandError(ValueError):
    """A command the plant refuses (and counts); the last valid one holds."""


def _checked(what, value, unit, limit):
    if not math.isfinite(value) or abs(value) > limit:
        raise CommandError(f'{what} {value!r} {unit}: must be finite and |value| <= '
                           f'{limit:g} {unit}')
    return float(value)


def force_command(F, held, t, max_force):
    """Command of an ``actuator_force`` value: F only, the torques of ``held`` kept."""
    return Command(_checked('actuator_force', F, 'N', max_force), held.T_s, held.T_g, t)


def joint_command(names, efforts, held, t, max_force, max_torque):
    """
    Command of a joint_commands message: the named efforts replace those of ``held``.

    Joints it does not name keep their held value.  Raise CommandError if the message pairs
    names and efforts ambiguously (not one effort per name, a name twice), names a joint the
    plant does not have, names none, or a value is out of range.
    """
    if len(efforts) != len(names):
        raise CommandError(f'joint_commands with {len(names)} names and {len(efforts)} '
                           'efforts: must be one effort per name')
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CommandError(f'joint_commands naming {", ".join(twice)} more than once')
    unknown = [n for n in names if n not in JOINTS]
    if unknown:
        raise CommandError(f'joint_commands naming {", ".join(repr(n) for n in unknown)}: '
                           f'the joints are {", ".join(JOINTS)}')
    if not names:
        raise CommandError(f'joint_commands with no effort for {", ".join(JOINTS)}')
    got = dict(zip(names, efforts))
    return Command(_checked(f'{AXIAL} effort', got.get(AXIAL, held.F), 'N', max_force),
                   _checked(f'{SLEEVE} effort', got.get(SLEEVE, held.T_s), 'N m', max_torque),
                   _checked(f'{GEAR} effort', got.get(GEAR, held.T_g), 'N m', max_torque), t)


class Gate:
    """
    Lockstep: after the state of tick k is out, the plant waits for the command stamped k.

    Stamps are integer nanoseconds.  ``timeout`` [wall s] bounds the wait; a wait that ends
    by it is a miss (the last command holds).
    """

    def __init__(self, timeout):
        self.timeout = timeout
        self.misses = 0
        self.stale = 0                 # answers to a tick no longer awaited (dropped)
        self.reset()

    def reset(self):
        """Nothing published: the current state goes out first."""
        self.awaiting, self.since, self.answered = None, None, False

    def published(self, stamp_ns, now):
        self.awaiting, self.since, self.answered = stamp_ns, now, False

    def restart(self, now):
        """Wall time stood still (paused): the wait starts again from ``now``."""
        self.since = now

    def answers(self, stamp_ns):
        """Whether a command stamped ``stamp_ns`` answers the awaited tick (first one only)."""
        if self.awaiting is None or self.answered or stamp_ns != self.awaiting:
            self.stale += 1
            return False
        self.answered = True
        return True

    def may_advance(self, now):
        """Whether the plant may advance: answered, or the timeout passed (a miss)."""
        if self.answered:
            return True
        if self.awaiting is not None and now - self.since >= self.timeout:
            self.misses += 1
            return True
        return False
