"""
Break the chamfered tips one way at a time; show the first test to catch it.

Run:  .venv/bin/python tools/mutants_chamfer.py [NAME ...]   (from the repository root)
Each mutant replaces one line of core/bevel.py, core/bevel_friction.py, core/simulator.py or
core/params.py, runs test/test_bevel_friction.py, test/test_chamfer.py,
test/test_chamfer_reach.py and test/test_chamfer_narrow.py up to the first failure, prints it
and restores the file.  A mutant no test catches prints "survived".
"""
import sys

import mutants

B = 'dogclutch_ros/core/bevel.py'
F = 'dogclutch_ros/core/bevel_friction.py'
S = 'dogclutch_ros/core/simulator.py'
P = 'dogclutch_ros/core/params.py'
MUTANTS = (
    ('no bevel in the band', B,
     'if loc == ha.L1 and p.x0 <= s.x < p.x0 + p.chamfer_depth:',
     'if False:'),
    ('the bevel does not turn the sleeve', B,
     'kxi = vy * p.r / (p.J_red * mob)',
     'kxi = 0.0 * vy'),
    ('the face oscillator on the bevel', S,
     'osc = (self._osc_b[bevel_friction.mode(s, self.p)] if s.loc == bevel.L5 else',
     'osc = (self._osc[0] if s.loc == bevel.L5 else'),
    ('the kept surface forgotten', B,
     'return s._replace(ax_on=False, d_y=depth(s, p, s.side, s.xi_c0)), 0',
     'return s._replace(ax_on=False, d_y=0.0), 0'),
    ('switch at unequal energy', B,
     'return math.sqrt(p.k_t / p.k) / p.r',
     'return 1.5 * math.sqrt(p.k_t / p.k) / p.r'),
    ('no corner rule at x0', B,
     'if abs(xw - corner) <= ha.CORNER:',
     'if False:'),
    ('a face over the bevels', B,
     "return 'face' if p.Phi_b + dl < xw < p.phi - dl else None",
     "return 'face' if p.Phi_b < xw < p.phi else None"),
    # 'switch always to the line's own feature' (bevel._nearest's test 'if False:') is not
    # here: it survives every test, and must.  A switching line is where two features are
    # equally near, so its own feature is the nearest but at a tie (the apex's, the mutant
    # 'a tie at the apex decided by rounding' below); a third one nearer would mean the
    # sleeve was held wrong before the switch, which the lines armed around each region
    # (and simulator.pressed_through, where l3 arms none) keep from happening.
    ('x0 itself in the band', B,
     'if x > p.x0:',
     'if True:'),
    ('no flank-end corner rule', B,
     'if s.x >= p.x0 + p.chamfer_depth - X_CORNER:',
     'if False:'),
    ('no face-width check', P,
     'if width >= p.phi - p.Phi_b:',
     'if False:'),
    ('no reach check', P,
     'if u >= p.h_t:',
     'if False:'),
    ('reach without the flank stiffness', B,
     'apex = math.sin(a) / _rho(p) - 2.0 * math.sin(0.5 * a) ** 2',
     'apex = math.sin(a) - 2.0 * math.sin(0.5 * a) ** 2'),
    ('no face line on the flank', B,
     'side * rho * p.r * edge - p.x0,',
     'side * rho * p.r * edge + 1.0,'),
    ('no flank lines deep on the face', B,
     'deep = s.x >= p.x0 + reach(p)',
     'deep = False'),
    ('no apex boundary on the face', B,
     'up = W(1.0, 0.0, apex, ha.BOUNDARY if x < apex else 0)',
     'up = W(1.0, 0.0, apex, 0)'),
    ('l5 hands over to the face late', B,
     'out.append(Line(cx - 1.0, cxi, W(1.0, 0.0, lv - p.x0, TO_FACE)))',
     'out.append(Line(cx - 1.0, cxi, W(1.0, 0.0, lv - p.x0 + 1e-5, TO_FACE)))'),
    ('a tie at the apex decided by rounding', B,
     'if D[f] < D[best] - X_CORNER or (D[f] <= D[best] + X_CORNER and rate[f] < rate[best]):',
     'if D[f] < D[best]:'),
    # narrow teeth (test_chamfer_narrow.py)
    ('no narrow-tooth check', P,
     'if 2.0 * w_h >= w_t:',
     'if False:'),
    ('a corner held to the full width of the tooth', B,
     'return p.h_t / _rho(p)',
     'return 0.5 * p.h_t / _rho(p)'),
    ('a flank under the front stop never refused', S,
     'elif s.loc == L3 and s.ax_on and s.x >= p.x0 and bevel.chamfered(p):',
     'elif False:'),
    ('a flank under the front stop refused only past the middle', S,
     'ch, q0, a, at, deep, stiff = rel, s.xi, s.side, s.xi_c0, bevel.span(p) / p.r, p.k_t',
     'ch, q0, a, at, deep, stiff = rel, s.xi, s.side, s.xi_c0, 0.5 * (p.phi - p.Phi_b), p.k_t'),
    # friction on the bevel (test_bevel_friction.py)
    ('no friction on the bevel', F,
     '(c, s), f = _cs(p, inc), p.mu_flank * slip',
     '(c, s), f = _cs(p, inc), 0.0 * slip'),
    ('friction left out of the depth', F,
     'return c + f * side * s, side * s - f * c, mobility(p, inc) + f * side * coupling(p, inc)',
     'return c + f * side * s, side * s - f * c, mobility(p, inc)'),
    ('friction along the slip', F,
     'return c + f * side * s, side * s - f * c, mobility(p, inc) + f * side * coupling(p, inc)',
     'return c - f * side * s, side * s + f * c, mobility(p, inc) - f * side * coupling(p, inc)'),
    ('no slip reversal', B,
     'return [Line(tx, txi, W(0.0, -s.sx, V_SLIP, tags[0]))]',
     'return []'),
    ('never sticks', B,
     'return (s._replace(sx=back) if back == -s.sx else fr.stick(s, p)), 0',
     'return s._replace(sx=-s.sx), 0'),
    ('stick limit without mu', B,
     'up, down = cn + p.mu_flank * ct, cn - p.mu_flank * ct',
     'up, down = cn + 0.0 * ct, cn - 0.0 * ct'),
    ('stuck on the sliding spring', F,
     'out[0] = (math.sqrt(k / mn), d / (2.0 * math.sqrt(k * mn)))',
     'out[0] = out[1]'),
    ('stuck turning off the normal', B,
     'kx, kxi = cx, cxi / (p.r * p.r)',
     'kx, kxi = cx, 0.0 * cxi'),
    ('a stuck bevel never re-decided', B,
     'return s._replace(sx=fr.rest_slip(s, p, u, normal_force(s, p)))',
     'return s'),
    ('a step re-decides a slide', B,
     'if p.mu_flank > 0.0 and s.ax_on and s.sx == 0:',
     'if p.mu_flank > 0.0 and s.ax_on:'),
    ('wedge not refused', P,
     'if bevel_friction.wedged(p):',
     'if False:'),
)


if __name__ == '__main__':
    sys.exit(mutants.run(MUTANTS, ['test/test_bevel_friction.py', 'test/test_chamfer.py',
                                   'test/test_chamfer_reach.py', 'test/test_chamfer_narrow.py'],
                         sys.argv[1:], first=True))
