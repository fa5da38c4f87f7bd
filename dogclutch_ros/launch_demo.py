"""
What launch/demo.launch.py runs, here without launch, so that it is tested over real processes.

``plan`` turns the launch arguments into the nodes' ``--ros-args``, those of ``dogclutch demo``
(demo.prepare), and the command of the step after sim_node exits, ``python -m
dogclutch_ros.launch_demo BAG PARAMS MODE``: the summary and plot of ``dogclutch demo``
(demo.finish).  ``check_exit`` decides what a process's exit code means for the launch.

launch's ``LaunchService.run`` returns 0 whatever the exit codes of its processes, and 1 only
when an exception reached its event loop; so a failure is passed on as the exception
``ProcessFailed``, raised in the exit handler: launch logs its message, shuts down and
``ros2 launch`` returns 1 (the node's own code is in that message).
"""
import argparse
from dataclasses import dataclass
import math
import os
import signal
import sys

from . import demo
from .bag import BagError
from .core.control import MODES
from .core.params import ParameterError

# a process stopped by the signal of a shutdown (launch's SIGINT, then SIGTERM; or Ctrl-C in
# the terminal): no failure once the launch is shutting down
STOPPED = (0, -signal.SIGINT, -signal.SIGTERM, 128 + signal.SIGINT)


class ProcessFailed(RuntimeError):
    """A process of the launch ended with a failing exit code."""


@dataclass(frozen=True)
class Plan:
    """The processes of one launch: ``--ros-args`` of the nodes, the summary's command."""

    bag: str
    sim: list
    controller: list
    summary: list


def _flag(name, text):
    if text.lower() in ('true', '1'):
        return True
    if text.lower() in ('false', '0'):
        return False
    raise ParameterError(f'{name}:={text!r} must be true or false')


def plan(params, mode, record, lockstep, real_time_factor):
    """
    Check the launch arguments (strings, as launch gives them); return the Plan.

    ``record`` empty: ``out/run-YYYYmmdd-HHMMSS-MODE`` like ``dogclutch demo``.  A recording
    that exists already is refused here, before any process starts; ``real_time_factor``
    empty: the parameter file's.  Raise ParameterError or BagError.
    """
    if mode not in MODES:
        raise ParameterError(f'mode:={mode!r} is not one of {", ".join(MODES)}')
    rtf = None
    if real_time_factor.strip():
        try:
            rtf = float(real_time_factor)
        except ValueError:
            rtf = math.nan
        if not math.isfinite(rtf):
            raise ParameterError(f'real_time_factor:={real_time_factor!r} is not a number')
    params = os.path.abspath(params)
    bag = os.path.abspath(record or demo.bag_path('out', mode))
    _, sim, ctl = demo.prepare(params, bag, mode, _flag('lockstep', lockstep), rtf)
    return Plan(bag=bag, sim=sim, controller=ctl,
                summary=[sys.executable, '-m', 'dogclutch_ros.launch_demo', bag, params, mode])


def check_exit(name, returncode, shutting_down):
    """
    Raise ProcessFailed when the exit of ``name`` fails the launch; else say if the run goes on.

    Any code but 0 fails, except the codes in STOPPED once the launch is shutting down.
    True: ``name`` ended with 0 and the launch is not shutting down, so the next step runs.
    """
    if returncode != 0 and not (shutting_down and returncode in STOPPED):
        raise ProcessFailed(f'{name} ended with exit code {returncode}')
    return returncode == 0 and not shutting_down


def main(argv=None):
    """Run ``python -m dogclutch_ros.launch_demo BAG PARAMS MODE``: the summary of ``demo``."""
    ap = argparse.ArgumentParser(prog='python -m dogclutch_ros.launch_demo',
                                 description='the summary and plot of dogclutch demo, '
                                 'for launch/demo.launch.py once sim_node has ended')
    ap.add_argument('bag')
    ap.add_argument('params')
    ap.add_argument('mode')
    args = ap.parse_args(argv)
    try:
        return demo.finish(args.bag, args.params, args.mode)
    except (BagError, ParameterError, OSError) as e:
        print(f'dogclutch: error: {e}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:             # Ctrl-C while plotting: a shutdown, no traceback
        return 128 + signal.SIGINT


if __name__ == '__main__':
    sys.exit(main())
