"""``dogclutch``: the command line of the package (offline simulation)."""
import argparse
import json
import math
import os
import select
import signal
import sys

from . import report
from .bag import BagError
from .core.control import MODES
from .core.params import file_values, from_values, load_file, offline_t_end, ParameterError
from .core.simulator import ZenoError


# simulate, sweep and demo run a model: without --params, the shipped default (relative to
# the working folder, as the other paths); replay's and fit's --params are optional extras
DEFAULT_PARAMS = 'config/default.yaml'
PARAMS_HELP = f'ROS 2 parameter file (config/*.yaml; default {DEFAULT_PARAMS})'


def _parser():
    ap = argparse.ArgumentParser(prog='dogclutch', description=__doc__)
    sub = ap.add_subparsers(dest='cmd', required=True)
    s = sub.add_parser('simulate', help='simulate one engagement with constant force')
    s.add_argument('--params', default=DEFAULT_PARAMS, help=PARAMS_HELP)
    s.add_argument('--t-end', type=float, help='simulated time [s] (default: t_end of file)')
    s.add_argument('--csv', help='write the trajectory to this CSV file (-: standard output, '
                   'the summary then on stderr)')
    s.add_argument('--plot', help="write a plot in the layout of the paper's Fig. 13-15 to "
                   'exactly this path: PNG, or the format its extension names (.pdf, .svg)')
    s.add_argument('--dt-out', type=float, default=2e-5,
                   help='output sample period for --csv/--plot [s] (default 2e-5)')
    s.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    s.add_argument('--figures-csv', metavar='CSV',
                   help='write the shift-quality figures to this CSV file (one row; -: '
                   'standard output)')
    s.add_argument('--force-from', metavar='BAG',
                   help='apply the force history recorded in a sim_node bag, tick by tick')
    r = sub.add_parser('replay', help='summarise, plot or play back a sim_node recording')
    r.add_argument('bag', help='bag directory (or its .mcap file) written by sim_node')
    r.add_argument('--csv', help='write the recorded trajectory to this CSV file (-: standard '
                   'output, the summary then on stderr)')
    r.add_argument('--plot', help='write a plot like `simulate --plot`')
    r.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    r.add_argument('--params', help='the parameter file the bag was recorded with: the '
                   'figures that need masses and inertias (impulses, energy) use it')
    r.add_argument('--figures-csv', metavar='CSV',
                   help='write the shift-quality figures to this CSV file (one row; -: '
                   'standard output)')
    r.add_argument('--publish', action='store_true',
                   help='play the recorded topics back on ROS with their timing, and /clock')
    r.add_argument('--rate', type=float, default=1.0, help='playback speed factor (--publish)')
    r.add_argument('--delay', type=float, default=2.0,
                   help='seconds --publish waits for listeners to connect (default 2)')
    w = sub.add_parser('sweep', help='engagement statistics over a grid of parameters')
    w.add_argument('--params', default=DEFAULT_PARAMS, help=PARAMS_HELP)
    w.add_argument('--vary', action='append', default=[], metavar='NAME=A:B:N',
                   help='vary a parameter of the file over N values from A to B (its units; '
                   'repeatable: the grid is the product), e.g. --vary z=8:16:5')
    w.add_argument('--dw-rpm', help='mismatch speeds A:B:N [rpm]: --vary dw0_rpm=A:B:N')
    w.add_argument('--force', help='actuator forces A:B:N [N]: --vary F_act=A:B:N '
                   '(negative: --force=-50:50:3)')
    w.add_argument('--no-figures', action='store_true',
                   help='leave out the shift-quality figures (a tick-by-tick run each)')
    w.add_argument('--samples', type=int, default=36,
                   help='engagements per grid point, xi0 stratified over one pitch')
    w.add_argument('--t-end', type=float, help='simulated time of each engagement [s]')
    w.add_argument('--out', default='out/sweep', help='folder for sweep.csv and the plots')
    w.add_argument('--workers', type=int, help='local processes (default: all cores)')
    w.add_argument('--scheduler', help='Dask scheduler address (tcp://host:8786)')
    w.add_argument('--engine', default='batch', choices=('batch', 'scalar'),
                   help='batch: numpy across engagements (default); scalar: one at a time')
    w.add_argument('--mode', default='constant',
                   help='controller of each engagement: constant, synchronized, speed_sync, '
                   'recover or full_shift (constant: the '
                   'batch; the others the closed loop of the law)')
    w.add_argument('--json', action='store_true', help='print the results as JSON')
    b = sub.add_parser('bag-repair', help='complete a recording cut short by a crash (SIGKILL, '
                       'power loss) so that any MCAP or rosbag2 reader opens it')
    b.add_argument('bag', help='bag directory (or its .mcap file) written by sim_node')
    d = sub.add_parser('demo', help='sim_node + controller_node over DDS, recorded, replayed')
    d.add_argument('--params', default=DEFAULT_PARAMS, help=PARAMS_HELP)
    d.add_argument('--mode', default='constant', help=f'controller mode: {", ".join(MODES)}')
    d.add_argument('--out', default='out', help='folder for the bag and the plot')
    d.add_argument('--timeout', type=float, default=120.0, help='wall seconds before stopping')
    d.add_argument('--lockstep', action='store_true',
                   help='run the pair in lockstep: the recording depends on the parameters only')
    d.add_argument('--real-time-factor', type=float,
                   help="sim_node's real_time_factor (default: the file's; 0 = as fast as "
                   'possible)')
    f = sub.add_parser('fit', help='fit model parameters to rig bags (joint_states, force)')
    f.add_argument('bags', nargs='+', metavar='BAG', help='bag directories (or .mcap files)')
    f.add_argument('--free', required=True, help='parameters to fit, e.g. k,d,mu,d_t,J_s')
    f.add_argument('--params', help='start values and the fixed ones (config/*.yaml)')
    f.add_argument('--out', default='out/fit', help='folder for fit.json, fitted.yaml, plot')
    f.add_argument('--xi0-grid', type=int, default=48,
                   help="initial angles tried per bag before the fit (0: the file's xi0_deg)")
    f.add_argument('--torques', default='auto', metavar='SOURCE',
                   help='where the shaft torques T_s, T_g come from: applied (applied_inputs, '
                   'what sim_node held), commands (joint_commands as sent, each held from its '
                   'arrival), efforts (sleeve, gear efforts of joint_states), params (the '
                   'file); auto (default): applied, else commands, else params')
    f.add_argument('--quiet', action='store_true', help='no progress bar')
    f.add_argument('--json', action='store_true', help='print the result as one JSON object')
    return ap


MAX_ROWS = 1_000_000       # --csv/--plot rows of one run: bounds the memory of --dt-out


def _check_outputs(args):
    """Refuse, before any work, output paths that cannot be written as given."""
    if getattr(args, 'plot', None) == report.STDOUT:
        raise ParameterError('--plot -: a plot is written to a file; give its path')
    if getattr(args, 'csv', None) == getattr(args, 'figures_csv', None) == report.STDOUT:
        raise ParameterError('--csv - and --figures-csv -: one CSV can go to standard output')
    for opt in ('csv', 'plot', 'figures_csv'):
        path = getattr(args, opt, None)
        name = f'--{opt.replace("_", "-")} {path}'
        if path == report.STDOUT and sys.stdout is None:                            # >&-
            raise ParameterError(f'{name}: standard output is closed')
        if not path or path == report.STDOUT:
            continue
        if os.path.isdir(path):
            raise ParameterError(f'{name}: a folder, not a file')
        # a missing folder is made when the file is written (report.made_folder); the
        # nearest one that exists must be a folder
        up = os.path.dirname(os.path.abspath(path))
        while not os.path.exists(up):
            up = os.path.dirname(up)
        if not os.path.isdir(up):
            raise ParameterError(f'{name}: {up} is a file, not a folder')
    if getattr(args, 'plot', None):
        report.image_format(args.plot)
    out = getattr(args, 'out', None)
    if out and os.path.exists(out) and not os.path.isdir(out):
        raise ParameterError(f'--out {out} is not a folder')


def _fail(msg):
    print(f'dogclutch: error: {msg}', file=sys.stderr)
    return 2


def _reader_gone(stream):
    """Whether ``stream`` is a pipe whose reader has closed it (``| head`` has read enough)."""
    try:
        poll = select.poll()
        poll.register(stream.fileno(), select.POLLOUT)
        return any(ev & select.POLLERR for _, ev in poll.poll(0))
    except (OSError, ValueError, AttributeError):      # closed, or not a file
        return False


def _closed_output(e):
    """
    End quietly on a closed stdout or stderr, as a Unix tool ends by SIGPIPE (exit 141).

    The stream is pointed at /dev/null, so that the interpreter's last flush of what is still
    buffered does not fail once more.  A broken pipe of anything else is an error.
    """
    gone = [s for s in (sys.stdout, sys.stderr) if _reader_gone(s)]
    if not gone:
        return _fail(e)
    null = os.open(os.devnull, os.O_WRONLY)
    for s in gone:
        os.dup2(null, s.fileno())
    os.close(null)
    return 128 + signal.SIGPIPE


def _params(path):
    """Params of a parameter file; a name no table knows (a typo) is an error."""
    return from_values(load_file(path))


def _offline(p, args):
    """
    Params ``p`` with ``--t-end`` applied, refused in one line if an offline run cannot go to it.

    The file's t_end may be one sim_node runs (0: until stopped, or a long run): the file is
    accepted, and only its use here needs ``--t-end``.
    """
    if args.t_end is not None:
        p = p.replace(t_end=offline_t_end(args.t_end, '--t-end'))   # not sim_node's range
    return p.replace(t_end=offline_t_end(p.t_end, f'in {args.params}'))


def simulate(args):
    p = _offline(_params(args.params), args)
    if not args.dt_out >= p.t_end / MAX_ROWS:           # also NaN
        raise ParameterError(f'--dt-out {args.dt_out:g} s must be >= t_end / {MAX_ROWS} = '
                             f'{p.t_end / MAX_ROWS:g} s (at most {MAX_ROWS} output rows)')
    want_rows = bool(args.csv or args.plot)
    if args.force_from:
        if want_rows:
            raise ParameterError('--force-from gives the summary only (no --csv/--plot)')
        from .replay import force_history
        try:
            forces = force_history(args.force_from, p, args.params)
        except BagError as e:
            raise BagError(f'--force-from: {e}') from None
        sim, trans, rows = report.simulate(forces.p, forces=forces.ticks)
    else:
        sim, trans, rows = report.simulate(p, dt_out=args.dt_out if want_rows else None)
    summ = report.summary(sim, trans)
    if args.csv:
        report.write_csv(args.csv, rows)
    if args.figures_csv:
        report.write_figures_csv(args.figures_csv, summ['figures'])
    if args.plot:
        report.write_plot(args.plot, rows, p, title=os.path.basename(args.params),
                          spans=sim.spans)
    out = report.summary_stream(args)
    if args.json:
        print(json.dumps(summ), file=out)
    else:
        print(report.human(summ, os.path.basename(args.params)), file=out)
        report.print_written(args, out)
    return 0


def sweep(args):
    from . import sweep as sw
    p = _params(args.params)
    if not any(v.partition('=')[0].strip() == 't_end' for v in args.vary):
        p = _offline(p, args)             # a varied t_end: each value (sweep.axis)
    elif args.t_end is not None:
        raise ParameterError('--t-end and --vary t_end: give one')
    if args.samples < 1:
        raise ParameterError(f'--samples {args.samples} must be >= 1')
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f'--workers {args.workers} must be >= 1')
    axes = [sw.axis(name, text, opt) for name, text, opt in
            (('dw0_rpm', args.dw_rpm, '--dw-rpm'), ('F_act', args.force, '--force'))
            if text is not None]
    axes = sorted(axes, key=lambda a: a.name != 'dw0_rpm') + [sw.vary(v) for v in args.vary]
    res = sw.run(p, axes, args.samples, workers=args.workers, scheduler=args.scheduler,
                 engine=args.engine, figures=not args.no_figures, mode=args.mode)
    os.makedirs(args.out, exist_ok=True)
    sw.write_csv(os.path.join(args.out, 'sweep.csv'), res, axes)
    plots = sw.write_plots(args.out, res, axes, p)
    if args.json:
        print(json.dumps(res))
    else:
        names = [a.name for a in axes if a.name not in sw.PER_ENGAGEMENT]
        for r in res:
            print(sw.line(r, p, args.mode, names))
        print(f"  written: {os.path.join(args.out, 'sweep.csv')}, " + ', '.join(plots))
    return 0


def replay(args):
    from . import replay as rp
    if not 0.0 < args.rate < math.inf:                            # nan too
        raise ParameterError(f'--rate {args.rate:g} is not a positive, finite speed factor')
    if not 0.0 <= args.delay < math.inf:
        raise ParameterError(f'--delay {args.delay:g} is not a finite number of seconds >= 0')
    return rp.main(args)


def bag_repair(args):
    from .bag import repair
    print(repair(args.bag))
    return 0


def main(argv=None):
    if sys.stderr is None:      # 2>&-: its lines are lost, not printed on stdout (file=None)
        sys.stderr = open(os.devnull, 'w', encoding='utf-8')
    args = _parser().parse_args(argv)
    try:
        _check_outputs(args)
        if args.cmd == 'demo':
            from . import demo
            from .controller_node import SPEC as CONTROLLER
            if demo.section_values(args.params, '/controller_node') is not None:   # typos
                file_values(args.params, '/controller_node', known=CONTROLLER)
            return demo.main(args)
        if args.cmd == 'fit':
            from . import fit
            return fit.main(args)
        return {'simulate': simulate, 'replay': replay, 'sweep': sweep,
                'bag-repair': bag_repair}[args.cmd](args)
    except BrokenPipeError as e:            # an OSError: the reader of our output is gone
        return _closed_output(e)
    except (ParameterError, BagError, OSError, ZenoError) as e:
        return _fail(e)
    except KeyboardInterrupt:
        print('dogclutch: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
