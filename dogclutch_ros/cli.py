"""``dogclutch``: the command line of the package (offline simulation)."""
import argparse
import json
import os
import sys

from . import report
from .core.params import from_values, load_file, ParameterError


def _parser():
    ap = argparse.ArgumentParser(prog='dogclutch', description=__doc__)
    sub = ap.add_subparsers(dest='cmd', required=True)
    s = sub.add_parser('simulate', help='simulate one engagement with constant force')
    s.add_argument('--params', required=True, help='ROS 2 parameter file (config/*.yaml)')
    s.add_argument('--t-end', type=float, help='simulated time [s] (default: t_end of file)')
    s.add_argument('--csv', help='write the trajectory to this CSV file')
    s.add_argument('--plot', help="write a PNG in the layout of the paper's Fig. 13-15")
    s.add_argument('--dt-out', type=float, default=2e-5,
                   help='output sample period for --csv/--plot [s] (default 2e-5)')
    s.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    return ap


def _fail(msg):
    print(f'dogclutch: error: {msg}', file=sys.stderr)
    return 2


def simulate(args):
    p = from_values(load_file(args.params))
    if args.t_end is not None:
        if not args.t_end > 0.0:
            raise ParameterError(f'--t-end {args.t_end:g} s must be > 0')
        p = p.replace(t_end=args.t_end)
    if not args.dt_out > 0.0:
        raise ParameterError(f'--dt-out {args.dt_out:g} s must be > 0')
    want_rows = bool(args.csv or args.plot)
    sim, trans, rows = report.simulate(p, dt_out=args.dt_out if want_rows else None)
    summ = report.summary(sim, trans)
    if args.csv:
        report.write_csv(args.csv, rows)
    if args.plot:
        report.write_plot(args.plot, rows, p, title=os.path.basename(args.params))
    if args.json:
        print(json.dumps(summ))
    else:
        print(report.human(summ, os.path.basename(args.params)))
        for what, path in (('trajectory', args.csv), ('plot', args.plot)):
            if path:
                print(f'  {what} written to {path}')
    return 0


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        return {'simulate': simulate}[args.cmd](args)
    except (ParameterError, OSError) as e:
        return _fail(e)


if __name__ == '__main__':
    sys.exit(main())
