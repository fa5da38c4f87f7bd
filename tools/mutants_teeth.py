"""
Break the back-taper one way at a time and show the first test of test_teeth.py that catches it.

Run:  .venv/bin/python tools/mutants_teeth.py [NAME ...]   (from the repository root)
Each mutant replaces one line of core/teeth.py, core/automaton.py, core/params.py or
report.py, runs test/test_teeth.py up to its first failure, prints it and restores the file.
A mutant no test catches prints "survived".
"""
import sys

import mutants

T = 'dogclutch_ros/core/teeth.py'
A = 'dogclutch_ros/core/automaton.py'
P = 'dogclutch_ros/core/params.py'
R = 'dogclutch_ros/report.py'
MUTANTS = (
    ('xi does not ride the flank', T,
     'return Lock(N, acc_x, sg * (s / c) * acc_x / p.r)',
     'return Lock(N, acc_x, 0.0 * acc_x)'),
    ('friction pushes', T,
     'acc_x = (F + N * s - mu * abs(N) * sx * c) / p.m',
     'acc_x = (F + N * s + mu * abs(N) * sx * c) / p.m'),
    ('no pull-in', T,
     'acc_x = (F + N * s - mu * abs(N) * sx * c) / p.m',
     'acc_x = (F - mu * abs(N) * sx * c) / p.m'),
    ('normal force of the flat lock', T,
     'N_on = b / (mob.w0 - mu * sx * mob.w1)',
     'N_on = b / (mob.w0 + 0.0 * sx * mob.w1)'),
    ('pull-out formula without friction', T,
     'return abs(T) / p.r * math.tan(p.back_taper + math.atan(p.mu_flank))',
     'return abs(T) / p.r * math.tan(p.back_taper)'),
    ('never pulled back in', T,
     'into = lock(p, a_rel, F, 1.0, xp).acc_x > 0.0',
     'into = lock(p, a_rel, F, 1.0, xp).acc_x > 1e300'),
    ('relative speed kept at rest', A,
     'new = new._replace(dw=w(rest & (new.loc == L4), 0.0, new.dw))',
     'new = new._replace(dw=new.dw)'),
    ('relative speed not carried', A,
     'rel = rel._replace(p1=w(slide4, dw, rel.p1), p2=w(slide4, 0.5 * lk.acc_xi, rel.p2))',
     'rel = rel._replace(p1=rel.p1, p2=w(slide4, 0.5 * lk.acc_xi, rel.p2))'),
    ('no taper at rest', A,
     'slip = xp.where(s.loc == L4, teeth.rest_slip(p, u.a_rel, F, xp), slip)',
     'slip = slip'),
    ('torque reversal not projected', A,
     'return teeth.onto_flank(s, p, u.a_rel)',
     'return s'),
    ('no wedge check', P,
     'if p.back_taper > 0.0 and teeth.wedged(p):',
     'if False:'),
    ('engaged start stops at once', R,
     'if (sim.state.loc == ha.L4 and (tr_engaged or not p.start_engaged)) or blocked:',
     'if (sim.state.loc == ha.L4) or blocked:'),
)


if __name__ == '__main__':
    sys.exit(mutants.run(MUTANTS, ['test/test_teeth.py'], sys.argv[1:], first=True))
