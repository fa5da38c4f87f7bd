"""
Break the tapered flanks in free flight one way at a time; show the first test to catch it.

Run:  .venv/bin/python tools/mutants_taper.py [NAME ...]   (from the repository root)
Each mutant replaces one line of core/taper.py, core/automaton.py or core/channel.py, runs
test/test_taper_sides.py and test/test_teeth.py up to the first failure, prints it and
restores the file.  A mutant no test catches prints "survived".
"""
import sys

import mutants

T = 'dogclutch_ros/core/taper.py'
C = 'dogclutch_ros/core/channel.py'
A = 'dogclutch_ros/core/automaton.py'
MUTANTS = (
    ('no hold at the root', T,
     'if 2.0 * p.m * -s.v < f.down * T_KINK and holds(at, p, u):',
     'if False:'),
    ('held without the incline', T,
     'return f.down > 0.0 and f.up <= 0.0',
     'return f.up <= 0.0'),
    ('the incline does not pull in', T,
     'return fr.Incline(-sb, cb, p.k_t * w, p.d_t * w, p.x0)',
     'return fr.Incline(0.0 * sb, cb, p.k_t * w, p.d_t * w, p.x0)'),
    ('flank lines below x0 on a tick', T,
     'if s.loc == ha.L1 and p.x0 <= s.x < p.x_f and (s.x > p.x0 or s.v > 0.0):',
     'if s.loc == ha.L1 and p.x0 <= s.x < p.x_f:'),
    ('the root crossed at rest by rounding', T,
     'if s.ax_on or (x == xf and s.v == 0.0',
     'if s.ax_on or (False'),
    ("a crawl up from the hold left to the stop's press", T,
     'return ha.settle(_up(s) if f.up > 0.0 else flat(s), p, u)',
     'return ha.settle(flat(s), p, u)'),
    ('a short bounce off the stop below the root taken', T,
     'return (at._replace(loc=L7, v=0.0), G15) if f.hold else (_up(at), 0)',
     'return (at._replace(loc=L7, v=0.0), G15) if f.hold else '
     '(_down(s._replace(x=p.x_f), p, u), G15)'),
    ('the root armed under a pressed stop', T,
     'if s.ax_on or (x == xf and s.v == 0.0',
     'if (x == xf and s.v == 0.0'),
    ('a stop pressed for good let go by rounding', A,
     'w(on, w(held, 0, AX_RELEASE) if uni else 0,',
     'w(on, AX_RELEASE if uni else 0,'),
    ('a dip in the rounding dropped on the monotone path', C,
     'xp.where(xp.not_(rises) & (back <= lim), back, math.inf))',
     'math.inf)'),
)


if __name__ == '__main__':
    sys.exit(mutants.run(MUTANTS, ['test/test_taper_sides.py', 'test/test_teeth.py'],
                         sys.argv[1:], first=True))
