"""
Break the shift laws one way at a time and show which tests of test_shift.py catch it.

Run:  .venv/bin/python tools/mutants_shift.py [NAME ...]   (from the repository root)
Each mutant replaces one line of core/control.py or core/automaton.py, runs
test/test_shift.py and test/test_control.py, prints the failing tests and restores the file.
A mutant no test catches prints "survived".
"""
import sys

import mutants

C = 'dogclutch_ros/core/control.py'
A = 'dogclutch_ros/core/automaton.py'
MUTANTS = (
    ('speed loop sign', C,
     'a = (dw_ref - dw) / self.cfg.sync_tau',
     'a = (dw - dw_ref) / self.cfg.sync_tau'),
    ('push not sized', C,
     "self.push_F = 2.0 * (P['x0'] - x) * P['m'] / (t_arr * t_arr)",
     'self.push_F = c.F + 0.0 * t_arr'),
    ('no landing', C,
     'return F, self.speed_loop(dw, 0.0)',
     'return F, self.T_free'),
    ('no pulse', C,
     'return c.F, self.speed_loop(dw, ref)',
     'return c.F, self.T_drive'),
    ('no neutral', C,
     "self._enter('neutral', t)",
     "self._enter('sync', t)"),
    ('no sync_tol check', C,
     "if si['sync_tol'] >= si['sync_dw']:",
     'if False:'),
    ('sync accept w/o speed', C,
     'if abs(dw - self.dw_t) <= self.sync_tol and abs(v) <= REST_V:',
     'if abs(v) <= REST_V:'),
    ('no torque clip', C,
     '        m = self.cfg.max_torque\n        return max(-m, min(m, T))',
     '        return T'),
    ('force law torque 0', C,
     'F, T_s = law.force(*obs), p.T_s',
     'F, T_s = law.force(*obs), 0.0'),
    ('engaged dw kept', A,
     'return State(0.0, p.x_f, 0.0, xi, 0.0 * dw0,',
     'return State(0.0, p.x_f, 0.0, xi, dw0,'),
    ('engaged xi not in gap', A,
     'xi = xi0 + (0.5 * p.Phi_b - w) * outside',
     'xi = xi0 + 0.0 * outside'),
    ('no unload ramp', C,
     '            T = self.T_free if abs(self.T_free - self.T_last) <= step else \\\n           '
     '     self.T_last + math.copysign(step, self.T_free - self.T_last)\n            if x <',
     '            T = self.T_last\n            if x <'),
    ('blocked time ignored', C,
     'if t - self.stuck_since >= c.blocked_time - 1e-12:',
     'if True:'),
    ('no reload', C,
     "            self._enter('reload', t)\n",
     '            self._enter(None, t)\n            self._done = True\n            return self.c'
     'fg.hold_force, self.T_last\n'),
    ('no finite check', C,
     '            if not math.isfinite(val):',
     '            if False:'),
    ('no landable cap', C,
     'target = min(c.sync_dw, self.landable())',
     'target = c.sync_dw'),
    ('start engaged ignored', C,
     "engaged = loc == L4 or P['start_engaged']",
     'engaged = False'),
    ('no pull-out without flank friction', A,
     '    return p.unilateral\n',
     '    return p.unilateral and p.mu_flank > 0.0\n'),
    ('phase loop off', C,
     'ref = math.copysign(math.sqrt(self.dw_t ** 2 + 2.0 * self.a_plan * go), self.dw_t)',
     'ref = self.dw_t'),
)


if __name__ == '__main__':
    sys.exit(mutants.run(MUTANTS, ['test/test_shift.py', 'test/test_control.py'], sys.argv[1:]))
