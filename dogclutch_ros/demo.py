"""
``dogclutch demo``: the main job.

sim_node and controller_node run as two processes over DDS in a namespace of their own
(``/dogclutch_<pid>``), recording a bag; when the plant
stops (engaged, a shift law's last phase done, or t_end) the replay summary is printed and
the plot written.
"""
import math
import os
import shutil
import signal
import subprocess
import sys
import time

from . import interface as ifc, replay, report
from .bag import BagError
from .bag_read import BagReader
from .core.control import (ForceLaw, MODES, plant_of, shift_config, SHIFT_MODES, SHIFT_SPECS,
                           ShiftLaw)
from .core.param_file import node_values
from .core.params import (check_value, file_values, from_values, load_file, NODE_SPEC,
                          ParameterError)

POLL = 0.05               # [s] how often the run looks at its two processes
GRACE = 10.0              # [s] a node gets to end on a Ctrl-C before it is sent another


def _exe(name):
    here = os.path.join(os.path.dirname(sys.executable), name)
    return here if os.path.exists(here) else name


def bag_path(out, mode):
    """Return the recording of a run started now: ``OUT/run-YYYYmmdd-HHMMSS-MODE``."""
    return os.path.join(out, f'run-{time.strftime("%Y%m%d-%H%M%S")}-{mode}')


def model(params, mode):
    """
    Model values of a run's file; ``(values, start_engaged added)``.

    A full shift starts in the old gear: with ``full_shift`` a file that does not set
    ``start_engaged`` starts engaged (l4).
    """
    vals = load_file(params)
    added = mode == 'full_shift' and 'start_engaged' not in vals
    if added:
        vals['start_engaged'] = True
    return vals, added


def prepare(params, bag, mode, lockstep=False, real_time_factor=None):
    """
    Check the inputs of a run recording to ``bag``; return (params, sim args, controller args).

    The args follow ``--ros-args``.  The controller's mode goes in a file beside the bag,
    written here, so a bag that exists already is refused first (it is never overwritten).
    ``dogclutch demo`` and launch/demo.launch.py start the nodes with these.
    """
    if mode not in MODES:
        raise ParameterError(f'--mode {mode!r} is not one of {", ".join(MODES)}')
    vals, engaged = model(params, mode)
    p = from_values(vals)
    if real_time_factor is not None:
        check_value('real_time_factor', real_time_factor, NODE_SPEC)
    if mode in SHIFT_MODES:             # the law's own refusals, before any process starts
        cvals = section_values(params, '/controller_node') or {}    # none: its defaults
        cfg = shift_config({s.name: cvals[s.name] for s in SHIFT_SPECS if s.name in cvals})
        ShiftLaw(mode, plant_of(p, tick_of(params)), cfg)
    if os.path.lexists(bag):
        raise BagError(f'recording {bag} already exists; refusing to overwrite it')
    os.makedirs(os.path.dirname(bag) or '.', exist_ok=True)
    lock = ['-p', 'lockstep:=true'] if lockstep else []
    rtf = [] if real_time_factor is None else ['-p', f'real_time_factor:={real_time_factor!r}']
    start = ['-p', 'start_engaged:=true'] if engaged else []
    if engaged:
        print(f'dogclutch: full_shift starts engaged (start_engaged: true; '
              f'{os.path.basename(params)} does not set it)')
    sim = ['--params-file', params, '-p', 'start_paused:=true', '-p', 'exit_on_engaged:=true',
           '-p', f'record:={bag}', *start, *lock, *rtf]
    # rcl ranks a file's node section above a -p rule (which is /**): the mode goes in a
    # later file of its own, or `/**/controller_node: mode` of the file would win
    mode_file = bag + '.controller.yaml'
    with open(mode_file, 'w') as f:
        f.write(f'/**/controller_node:\n  ros__parameters:\n    mode: {mode}\n')
    return p, sim, ['--params-file', params, '--params-file', mode_file, *lock]


def tick_of(params):
    """Return the plant's tick [s] in a run of the file ``params``: 1 / its ``rate_hz``."""
    return 1.0 / file_values(params).get('rate_hz', NODE_SPEC['rate_hz'].default)


def push_timing(late, tick):
    """
    Say how a synchronized push ``late`` [s] (push_lateness) met its mark, ticks ``tick`` [s].

    The law starts its push on a tick and sizes the force for the rest, so a push on time
    is on its mark; a command that missed its tick is a whole tick or more off.  Half a tick
    tells the two apart at any rate (a fixed 0.5 ms would take a 10 kHz plant's push five
    ticks late for one on time).
    """
    if abs(late) < 0.5 * tick:
        return 'on time'
    return f'{abs(late) * 1e3:.{1 if tick >= 1e-3 else 2}f} ms {"late" if late > 0 else "early"}'


def push_lateness(rows, p):
    """
    How late [s] a synchronized push started for its window, from a recording's ``rows``.

    The law starts a push from rest so that the sleeve meets x0 mid-window (ForceLaw.wait_time,
    Eq. 12-13): from the state at the push's recorded start (the last row before F_act > 0)
    that wait is 0, or one pitch of rotation, for a push on time.  Positive: late (a command
    over DDS that reached the plant after its tick), negative: early.  None without a push or
    a mismatch.
    """
    col = {c: k for k, c in enumerate(report.COLUMNS)}
    i = next((k for k, r in enumerate(rows) if r[col['F_act']] > 0.0), None)
    if not i:
        return None
    s, F = rows[i - 1], rows[i][col['F_act']]
    dw = s[col['dw']]
    if dw == 0.0:
        return None
    law = ForceLaw('synchronized', F=F, plant=plant_of(p), latency=0.0)
    wait, period = law.wait_time(s[col['x_s']], s[col['xi_wrapped']], dw), p.phi / abs(dw)
    return period - wait if wait > 0.5 * period else -wait


def finish(bag, params, mode, p=None):
    """Print the summary of the recording ``bag`` and write its plot; return the exit code."""
    p = from_values(model(params, mode)[0]) if p is None else p
    summ, rows, reader = replay.load(bag, p)
    png, figures = bag + '.png', bag + '.figures.csv'
    report.write_plot(png, rows, p, title=os.path.basename(bag), spans=reader.spans)
    report.write_figures_csv(figures, summ['figures'])
    print(report.human(summ, f'{os.path.basename(params)}, controller {mode}'))
    late = push_lateness(rows, p) if mode == 'synchronized' else None
    if late is not None:             # its window is a few ms wide (README, Quick start)
        print(f'  synchronized push {push_timing(late, tick_of(params))} for its window' + (
            ' (met the face: a command over DDS came late; --lockstep pairs each command '
            'with its tick)' if summ['face_impacts'] else ''))
    print(f'  recording {bag}\n  plot {png}\n  figures {figures}')
    if reader.damage:
        sys.stdout.flush()
        replay.warn(reader)
        return 1
    if not os.path.exists(os.path.join(bag, 'metadata.yaml')):
        raise BagError(f'{bag} was not closed cleanly')
    return 0


def holds_states(bag):
    """Whether the recording ``bag`` holds a joint_states message (unreadable: kept, True)."""
    if not os.path.lexists(bag):
        return False
    try:
        return any(ifc.recorded(topic) is ifc.JOINT_STATES
                   for topic, _, _, _ in BagReader(bag).messages(raw=True))
    except (BagError, OSError):
        return True


def discard(bag):
    """Remove the half-made files of a failed run: its mode file, and a bag without data."""
    if os.path.exists(bag + '.controller.yaml'):
        os.remove(bag + '.controller.yaml')
    if os.path.isdir(bag) and not holds_states(bag):
        shutil.rmtree(bag)


def _wait(proc, seconds):
    """Wait up to ``seconds`` for ``proc`` to end (another Ctrl-C does not cut it short)."""
    end = time.monotonic() + seconds
    while proc.poll() is None and time.monotonic() < end:
        try:
            proc.wait(max(0.0, end - time.monotonic()))
        except (subprocess.TimeoutExpired, KeyboardInterrupt):
            pass


def _stop(proc):
    """SIGINT ``proc`` if it runs and wait up to 30 s for it; then kill it."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        _wait(proc, 30.0)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode


def run_pair(sim_args, ctl_args, timeout):
    """
    Run sim_node and controller_node until sim_node ends; return ``(name, code)``.

    ``name`` is the node that failed first (None: sim_node ended with 0).  A node ending with
    an error stops the other at once; at ``timeout`` wall seconds sim_node is stopped.
    """
    procs = {'sim_node': subprocess.Popen([_exe('sim_node'), '--ros-args', *sim_args]),
             'controller_node': subprocess.Popen([_exe('controller_node'), '--ros-args',
                                                  *ctl_args])}
    sim, ctl = procs['sim_node'], procs['controller_node']
    end = time.monotonic() + timeout
    ended, timed_out = [], False                 # the nodes that ended by themselves
    try:
        while sim.poll() is None and ctl.poll() in (None, 0):
            if time.monotonic() > end:
                timed_out = True
                _stop(sim)
                break
            time.sleep(POLL)
        ended = [n for n, proc in procs.items() if proc.poll() is not None
                 and not (n == 'sim_node' and timed_out)]
    except KeyboardInterrupt:
        # a terminal's Ctrl-C reached the nodes too: a second SIGINT could cut sim_node's
        # bag mid-write, so they get a moment to end on the first
        for proc in procs.values():
            _wait(proc, GRACE)
        raise
    finally:
        for proc in procs.values():
            _stop(proc)
    # the first to fail by itself; a node this stopped may end on its own SIGINT handler
    # (130) or by the signal, whichever its start had reached: neither is its failure
    for name in ended:
        if procs[name].returncode != 0:
            return name, procs[name].returncode
    for name in ('sim_node', 'controller_node'):
        if name not in ended and procs[name].returncode not in (0, -signal.SIGINT, 130):
            return name, procs[name].returncode
    return None, 0


def section_values(params, fqn):
    """Values the file ``params`` gives the node ``fqn``; None without a section for it."""
    try:
        return node_values(params, fqn)
    except ParameterError:
        return None


def namespace(params):
    """
    Return the namespace of this run's two nodes: ``/dogclutch_<pid>``, unique on the host.

    '' (the global one) when the file gives a node in it other values than at the top level
    (a section ``/sim_node:`` rather than ``/**:``), so that the nodes run what it says.
    """
    ns = f'/dogclutch_{os.getpid()}'
    for node in ('sim_node', 'controller_node'):
        if section_values(params, f'{ns}/{node}') != section_values(params, f'/{node}'):
            return ''
    return ns


def main(args):
    """Run the two-node demo; return the exit code (1: the bag is damaged)."""
    if not 0.0 < args.timeout < math.inf:                         # nan too
        raise ParameterError(f'--timeout {args.timeout:g} is not a positive, finite '
                             'number of wall seconds')
    params = os.path.abspath(args.params)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    bag = bag_path(args.out, args.mode)
    p, sim_args, ctl_args = prepare(params, bag, args.mode, args.lockstep,
                                    args.real_time_factor)
    # the pair's own namespace: two demos in one ROS domain do not take each other's nodes
    ns = namespace(params)
    domain = f'ROS_DOMAIN_ID {os.environ.get("ROS_DOMAIN_ID", "0")}'
    if ns:
        print(f'dogclutch: sim_node and controller_node in namespace {ns} ({domain})',
              flush=True)
    else:
        print(f'dogclutch: sim_node and controller_node in the global namespace ({domain}): '
              f'{os.path.basename(params)} names them there (use /** sections for a namespace '
              'of their own)', flush=True)
    remap = ['-r', f'__ns:={ns}'] if ns else []
    try:
        failed, code = run_pair([*sim_args, *remap], [*ctl_args, *remap], args.timeout)
    except KeyboardInterrupt:                # the nodes got it too, and closed the bag
        discard(bag)
        kept = os.path.isdir(bag)
        print('dogclutch: interrupted' + (f'; the recording so far: {bag}' if kept else ''),
              file=sys.stderr)
        return 130
    if failed is not None:
        discard(bag)
        if code != 2:                    # 2: the node printed its own one-line error
            print(f'dogclutch: error: {failed} ended with exit code {code}', file=sys.stderr)
        return code if code > 0 else 1
    return finish(bag, params, args.mode, p)
