"""
``dogclutch demo``: the main job.

sim_node and controller_node run as two processes over DDS, recording a bag; when the plant
stops (engaged or t_end) the replay summary is printed and the plot written.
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


def main(args):
    """Run the two-node demo; return the exit code (1: the bag is damaged)."""
    if args.mode not in MODES:
        raise ParameterError(f'--mode {args.mode!r} is not one of {", ".join(MODES)}')
    params = os.path.abspath(args.params)
    p = from_values(load_file(params))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    stamp = time.strftime('%Y%m%d-%H%M%S')
    os.makedirs(args.out, exist_ok=True)
    bag = os.path.join(args.out, f'run-{stamp}-{args.mode}')    # a name from MODES only
    lock = ['-p', 'lockstep:=true'] if args.lockstep else []
    rtf = [] if args.real_time_factor is None else \
        ['-p', f'real_time_factor:={args.real_time_factor!r}']
    sim = subprocess.Popen([_exe('sim_node'), '--ros-args', '--params-file', params,
                            '-p', 'start_paused:=true', '-p', 'exit_on_engaged:=true',
                            '-p', f'record:={bag}', *lock, *rtf])
    # rcl ranks a file's node section above a -p rule (which is /**): the mode goes in a
    # later file of its own, or `/**/controller_node: mode` of the file would win
    mode = bag + '.controller.yaml'
    with open(mode, 'w') as f:
        f.write(f'/**/controller_node:\n  ros__parameters:\n    mode: {args.mode}\n')
    ctl = subprocess.Popen([_exe('controller_node'), '--ros-args', '--params-file', params,
                            '--params-file', mode, *lock])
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
    summ, rows, reader = replay.load(bag)
    png = bag + '.png'
    report.write_plot(png, rows, p, title=os.path.basename(bag))
    print(report.human(summ, f'{os.path.basename(args.params)}, controller {args.mode}'))
    print(f'  recording {bag}\n  plot {png}')
    if reader.damage:
        sys.stdout.flush()
        replay.warn(reader)
        return 1
    if not os.path.exists(os.path.join(bag, 'metadata.yaml')):
        raise BagError(f'{bag} was not closed cleanly')
    return 0
