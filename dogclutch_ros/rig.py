"""
What a test rig measures, as sim_node records it, and synthetic rigs made from known values.

A rig has encoders and its commands, nothing else: ``joint_states`` (joints
``sleeve_axial``, ``sleeve``, ``gear``; position [m, rad, rad], velocity [m/s, rad/s,
rad/s], effort [N, N m, N m]), ``actuator_force`` (std_msgs/Float64 [N]) and, where the
shaft torques are commanded, ``joint_commands`` (efforts by name: F_act, T_s, T_g).
Location, guard and contact peaks are simulation outputs; a rig has none of them.

The shaft torques T_s, T_g are inputs like the force.  Where they come from
(:data:`TORQUE_SOURCES`), read by :class:`.replay.RecordedInputs` (the reader replay and
``simulate --force-from`` take them with): ``applied`` is sim_node's ``applied_inputs``,
what its plant held over each tick after its ``max_torque`` refusals, ``command_timeout``
and idle inputs; ``commands`` is ``joint_commands`` as sent, each held from its arrival (on
a rig, what its drives were told; on a sim_node bag, what the controller commanded, refused
ones included); ``efforts`` the ``sleeve``/``gear`` efforts of ``joint_states`` (a rig
that reports its motor and load torques there; sim_node reports the contact torques there,
so never by default); ``params`` the parameter file's.  ``auto``: applied, else commands
where they name a torque, else params.

:func:`joint_values` is the ``joint_states`` layout written once (ROS-free).
:func:`load` reads a bag into :class:`Record` arrays; :func:`write_synthetic` writes a bag
of the exact model sampled at 1 kHz with encoder noise and quantisation (no DDS).
"""
from dataclasses import asdict, dataclass
import json
import math
import os

import numpy as np

from . import interface as ifc
from .bag import BagError, BagWriter
from .bag_read import BagReader
from .core import automaton as ha
from .core.simulator import Simulator
from .interface import I_GEAR, I_SLEEVE, JOINTS
from .replay import held_index, RecordedInputs

# (recorded name, type) of sim_node's topics a rig has
JOINT_STATES = ('/' + ifc.JOINT_STATES.name, ifc.JOINT_STATES.type_name)
ACTUATOR_FORCE = ('/' + ifc.ACTUATOR_FORCE.name, ifc.ACTUATOR_FORCE.type_name)
JOINT_COMMANDS = ('/' + ifc.JOINT_COMMANDS.name, ifc.JOINT_COMMANDS.type_name)
APPLIED_INPUTS = ('/' + ifc.APPLIED_INPUTS.name, ifc.APPLIED_INPUTS.type_name)
# auto: applied_inputs (a sim_node bag), else joint_commands where they name a torque, else
# the parameter file
TORQUE_SOURCES = ('auto', 'applied', 'commands', 'efforts', 'params')


def joint_values(sim, F, T_s=0.0, T_g=0.0):
    """``(position, velocity, effort)`` of ``joint_states`` for a Simulator under F, T_s, T_g."""
    s, p = sim.state, sim.p
    th_s, w_s, th_g, w_g = ha.sleeve_gear(s, p)
    _, _, T_s = sim.outputs(F, T_s, T_g)
    return [s.x, th_s, th_g], [s.v, w_s, w_g], [F, T_s, -T_s]


@dataclass
class Record:
    """
    A bag's measured samples, one row per ``joint_states`` message (SI units).

    ``F[i]`` is the force [N] applied over ``(t[i-1], t[i]]`` (``t[-1] = 0``): the effort
    of the sleeve_axial joint where recorded, else the last ``actuator_force`` or
    ``joint_commands`` force.  ``T_s[i]``, ``T_g[i]`` [N m] are the shaft torques over the
    same tick (NaN in a tick before the first that names it: the parameters' then, as
    sim_node's idle inputs), or None where they come from the parameter file; ``torques``
    says which source of :data:`TORQUE_SOURCES` they come from.
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    th_s: np.ndarray
    w_s: np.ndarray
    th_g: np.ndarray
    w_g: np.ndarray
    F: np.ndarray
    extra: dict            # topics a rig has not, when present (report only): name -> count
    T_s: np.ndarray = None
    T_g: np.ndarray = None
    torques: str = 'params'


def load(path, torques='auto'):
    """Read a bag into a :class:`Record`; BagError (one line) when it cannot be fitted."""
    rows, cmds, jcmds, applied, extra = [], [], [], [], {}
    bag = BagReader(path)
    for topic, typ, t_ns, msg in bag.messages():
        entry = ifc.recorded(topic)                     # also recorded in a namespace
        if entry is ifc.JOINT_STATES and typ == entry.type_name:
            rows.append((t_ns * 1e-9, msg))
        elif entry is ifc.ACTUATOR_FORCE and typ == entry.type_name:
            cmds.append((t_ns * 1e-9, msg.data))
        elif entry is ifc.JOINT_COMMANDS and typ == entry.type_name:
            jcmds.append((t_ns * 1e-9, msg))
        elif entry is ifc.APPLIED_INPUTS and typ == entry.type_name:
            applied.append((t_ns * 1e-9, msg))
        else:
            key = '/' + topic.rsplit('/', 1)[-1]
            extra[key] = extra.get(key, 0) + 1
    if bag.damage:
        raise BagError(f'{bag.describe()}; a fit needs whole recordings')
    name = os.path.basename(os.path.normpath(path))
    if len(rows) < 10:
        raise BagError(f'{path} has {len(rows)} {JOINT_STATES[0]} messages: a fit needs the '
                       'sleeve and gear encoders (at least 10 samples)')
    rows.sort(key=lambda r: r[0])
    names = list(rows[0][1].name)
    if not all(j in names for j in JOINTS):
        raise BagError(f'{path}: {JOINT_STATES[0]} has joints {names}, a fit needs '
                       f'{", ".join(JOINTS)}')
    idx = [names.index(j) for j in JOINTS]
    t = np.array([r[0] for r in rows])
    try:
        pos = np.array([[r[1].position[i] for i in idx] for r in rows], dtype=float)
        vel = np.array([[r[1].velocity[i] for i in idx] for r in rows], dtype=float)
    except IndexError:
        raise BagError(f'{path}: {JOINT_STATES[0]} lacks positions or velocities of '
                       f'{", ".join(JOINTS)}') from None
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        raise BagError(f'{path}: {JOINT_STATES[0]} holds non-finite positions or velocities')
    t_start = np.concatenate(([0.0], t[:-1]))
    eff = [list(r[1].effort) for r in rows]
    jforce = [(tc, e[JOINTS[0]]) for tc, e in
              ((tc, dict(zip(m.name, m.effort))) for tc, m in jcmds) if JOINTS[0] in e]
    if all(len(e) > idx[0] for e in eff):
        F = np.array([e[idx[0]] for e in eff], dtype=float)
    elif cmds or jforce:
        F = _held(sorted(cmds + jforce, key=lambda c: c[0]), t_start)
    else:
        raise BagError(f'{path} has no applied force: neither {ACTUATOR_FORCE[0]}, a '
                       f'{JOINTS[0]} effort in {JOINT_COMMANDS[0]} nor one in '
                       f'{JOINT_STATES[0]}')
    if not np.all(np.isfinite(F)):
        raise BagError(f'{path}: the recorded force is not finite')
    T_s, T_g, source = _torques(path, torques, jcmds, applied, eff, idx, t_start)
    return Record(name, t, pos[:, 0], vel[:, 0], pos[:, 1], vel[:, 1], pos[:, 2], vel[:, 2],
                  F, extra, T_s, T_g, source)


def _torques(path, source, jcmds, applied, eff, idx, t_start):
    """Return ``(T_s, T_g, source)`` per tick (None, None where the parameters hold them)."""
    if source not in TORQUE_SOURCES:
        raise BagError(f"torques from '{source}': one of {', '.join(TORQUE_SOURCES)}")
    named = [(tc, m) for tc, m in jcmds          # a torque effort, not a name alone
             if any(n in JOINTS[1:] for n, _ in zip(m.name, m.effort))]
    if source == 'auto':
        source = 'applied' if applied else 'commands' if named else 'params'
    if source == 'params':
        return None, None, source
    if source == 'efforts':
        if not all(len(e) > max(idx[1], idx[2]) for e in eff):
            raise BagError(f'{path}: {JOINT_STATES[0]} lacks efforts of {JOINTS[1]} and '
                           f'{JOINTS[2]} (--torques efforts)')
        T = np.array([[e[idx[1]], e[idx[2]]] for e in eff], dtype=float)
        if not np.all(np.isfinite(T)):
            raise BagError(f'{path}: the recorded shaft torques are not finite')
        return T[:, 0], T[:, 1], source
    if source == 'applied':
        if not applied:
            raise BagError(f'{path} has no {APPLIED_INPUTS[0]} (what sim_node held; a rig '
                           'records none) (--torques applied)')
        which, got = ifc.APPLIED_INPUTS, applied
        values = [[m.effort[I_SLEEVE], m.effort[I_GEAR]]
                  if len(m.effort) > max(I_SLEEVE, I_GEAR) else [math.nan] for _, m in applied]
        what = f'{APPLIED_INPUTS[0]} holds shaft torques that are missing or not finite'
    else:
        if not named:
            raise BagError(f'{path} has no {JOINT_COMMANDS[0]} with {JOINTS[1]} or '
                           f'{JOINTS[2]} efforts (--torques commands)')
        which, got = ifc.JOINT_COMMANDS, named
        values = [[e for n, e in zip(m.name, m.effort) if n in JOINTS[1:]] for _, m in named]
        # sim_node refuses a non-finite torque; what a rig did with one its bag does not say
        what = 'the commanded shaft torques are not finite'
    if not all(math.isfinite(v) for vs in values for v in vs):
        raise BagError(f'{path}: {what}')
    inputs = RecordedInputs()
    for tc, m in sorted(got, key=lambda c: c[0]):
        inputs.take(which, tc, m)
    T = np.array([inputs.over(t0) for t0 in t_start], dtype=float)   # None: NaN
    return T[:, 0], T[:, 1], source


def _held(cmds, t_start):
    """Return the last command received at or before each tick start (0 before the first)."""
    cmds = sorted(cmds, key=lambda c: c[0])
    ct = [c[0] for c in cmds]
    cv = [0.0] + [c[1] for c in cmds]
    return np.array([cv[held_index(ct, t0) + 1] for t0 in t_start], dtype=float)


@dataclass(frozen=True)
class Noise:
    """Encoder noise (standard deviations) and quantisation steps of a synthetic rig."""

    x: float = 1e-6           # m
    x_step: float = 1e-6      # m
    v: float = 1e-3           # m/s
    th: float = 0.0           # rad
    th_step: float = 2 * np.pi / 2 ** 16    # rad: a 16-bit encoder
    w: float = 0.02           # rad/s
    w_step: float = 0.0       # rad/s


def _measure(val, sigma, step, rng):
    val = val + sigma * rng.standard_normal() if sigma else val
    return round(val / step) * step if step else val


def write_synthetic(path, p, t_end, noise=Noise(), seed=0, dt=1e-3, torque=None,
                    commands=False):
    """
    Write a rig bag: params ``p`` stepped at ``1/dt`` like sim_node, noisy encoders.

    Topics and layout are sim_node's (``joint_states`` at the end of each tick, the command
    at its start): ``actuator_force``, or with ``commands`` ``joint_commands`` holding F_act,
    T_s and T_g.  ``torque(t)`` gives ``(T_s, T_g)`` [N m] for the tick starting at t
    (default: the parameters').  ``synth.json`` beside the MCAP file keeps the truth.
    """
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    rng = np.random.default_rng(seed)
    bag = BagWriter(path)
    js_id = bag.add_topic(*JOINT_STATES, ifc.JOINT_STATES.qos.rosbag2())
    cmd = ifc.JOINT_COMMANDS if commands else ifc.ACTUATOR_FORCE
    cmd_id = bag.add_topic('/' + cmd.name, cmd.type_name, cmd.qos.rosbag2())
    sim = Simulator(p)
    sig = ((noise.x, noise.x_step), (noise.th, noise.th_step), (noise.th, noise.th_step))
    sig_v = ((noise.v, 0.0), (noise.w, noise.w_step), (noise.w, noise.w_step))
    msg = JointState(name=list(JOINTS))
    for i in range(1, int(round(t_end / dt)) + 1):
        F = p.F_act
        T_s, T_g = (p.T_s, p.T_g) if torque is None else torque(sim.state.t)
        t_cmd = int(round(sim.state.t * 1e9))
        if commands:
            cmd = JointState(name=list(JOINTS), effort=[F, T_s, T_g])
            cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(t_cmd, 1_000_000_000)
            bag.write(cmd_id, serialize_message(cmd), t_cmd)
        else:
            bag.write(cmd_id, serialize_message(Float64(data=F)), t_cmd)
        sim.advance(i * dt - sim.state.t, F, T_s=T_s, T_g=T_g)
        pos, vel, eff = joint_values(sim, F, T_s, T_g)
        ns = int(round(sim.state.t * 1e9))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        msg.position = [_measure(q, s, st, rng) for q, (s, st) in zip(pos, sig)]
        msg.velocity = [_measure(q, s, st, rng) for q, (s, st) in zip(vel, sig_v)]
        msg.effort = eff
        bag.write(js_id, serialize_message(msg), ns)
    bag.close()
    from .core.params import to_values
    with open(os.path.join(bag.path, 'synth.json'), 'w', encoding='utf-8') as f:
        json.dump({'truth': to_values(p), 'noise': asdict(noise), 'seed': seed,
                   'commands': JOINT_COMMANDS[0] if commands else ACTUATOR_FORCE[0],
                   'outcome': sim.outcome()}, f, indent=1)
    return bag.path
