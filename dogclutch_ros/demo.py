"""
``dogclutch demo``: the main job.

sim_node and controller_node run as two processes over DDS, recording a bag; when the plant
stops (engaged, a shift law's last phase done, or t_end) the replay summary is printed and
the plot written.
"""
import os
import signal
import subprocess
import sys
import time

from . import replay, report
from .bag import BagError
from .core.control import MODES
from .core.params import from_values, load_file, ParameterError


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


def finish(bag, params, mode, p=None):
    """Print the summary of the recording ``bag`` and write its plot; return the exit code."""
    p = from_values(model(params, mode)[0]) if p is None else p
    summ, rows, reader = replay.load(bag, p)
    png, figures = bag + '.png', bag + '.figures.csv'
    report.write_plot(png, rows, p, title=os.path.basename(bag), spans=reader.spans)
    report.write_figures_csv(figures, summ['figures'])
    print(report.human(summ, f'{os.path.basename(params)}, controller {mode}'))
    print(f'  recording {bag}\n  plot {png}\n  figures {figures}')
    if reader.damage:
        sys.stdout.flush()
        replay.warn(reader)
        return 1
    if not os.path.exists(os.path.join(bag, 'metadata.yaml')):
        raise BagError(f'{bag} was not closed cleanly')
    return 0


def main(args):
    """Run the two-node demo; return the exit code (1: the bag is damaged)."""
    params = os.path.abspath(args.params)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    bag = bag_path(args.out, args.mode)
    p, sim_args, ctl_args = prepare(params, bag, args.mode, args.lockstep,
                                    args.real_time_factor)
    sim = subprocess.Popen([_exe('sim_node'), '--ros-args', *sim_args])
    ctl = subprocess.Popen([_exe('controller_node'), '--ros-args', *ctl_args])
    try:
        code = sim.wait(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        sim.send_signal(signal.SIGINT)
        code = sim.wait(30)
    finally:
        if ctl.poll() is None:
            ctl.send_signal(signal.SIGINT)
            ctl.wait(30)
    if code != 0:
        print(f'dogclutch: error: sim_node ended with exit code {code}', file=sys.stderr)
        return code or 1
    return finish(bag, params, args.mode, p)
