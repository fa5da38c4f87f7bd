"""
Synthetic rig bags: the exact model at 1 kHz from known parameters, noisy encoders.

    python tools/synth_rig.py config/case1.yaml out/rig1 [--t-end 0.3] [--seed 0]
        [--noise-x 1e-6] [--step-x 1e-6] [--noise-v 1e-3] [--step-th 9.59e-5] [--noise-w 0.02]
        [--joint-commands]

Writes what sim_node records of a rig's signals (joint_states, actuator_force) without DDS,
and synth.json with the truth.  With --joint-commands the commands are joint_commands
(F_act and the file's T_s, T_g) instead of actuator_force.  `dogclutch fit` then fits it
back.
"""
import argparse
import sys

from dogclutch_ros.bag import BagError
from dogclutch_ros.core.params import from_values, load_file, ParameterError
from dogclutch_ros.rig import Noise, write_synthetic


def main(argv=None):
    d = Noise()
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('params', help='ROS 2 parameter file with the true values')
    ap.add_argument('out', help='bag directory to create')
    ap.add_argument('--t-end', type=float, help='recorded time [s] (default: t_end of file)')
    ap.add_argument('--seed', type=int, default=0, help='noise seed')
    for name, unit in (('x', 'm'), ('x_step', 'm'), ('v', 'm/s'), ('th', 'rad'),
                       ('th_step', 'rad'), ('w', 'rad/s'), ('w_step', 'rad/s')):
        flag = name.replace('_step', '').replace('_', '-')
        flag = f'--step-{flag}' if name.endswith('_step') else f'--noise-{flag}'
        ap.add_argument(flag, dest=name, type=float, default=getattr(d, name),
                        help=f'[{unit}] (default {getattr(d, name):.3g})')
    ap.add_argument('--joint-commands', action='store_true',
                    help='record joint_commands (F_act, T_s, T_g) instead of actuator_force')
    a = ap.parse_args(argv)
    try:
        p = from_values(load_file(a.params))
        noise = Noise(**{k: getattr(a, k) for k in Noise.__dataclass_fields__})
        if any(v < 0 for v in (noise.x, noise.x_step, noise.v, noise.th, noise.th_step,
                               noise.w, noise.w_step)):
            raise ParameterError('noise levels and steps must be >= 0')
        t_end = p.t_end if a.t_end is None else a.t_end
        if not t_end > 0:
            raise ParameterError(f'--t-end {t_end:g} s must be > 0')
        print(write_synthetic(a.out, p, t_end, noise, a.seed, commands=a.joint_commands))
    except (ParameterError, BagError, OSError) as e:
        print(f'synth_rig: error: {e}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
