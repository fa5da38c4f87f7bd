"""
Force laws of controller_node, without ROS: constant, ramp, profile, synchronized.

``synchronized`` is the impact-free shift the paper's conclusion asks for: with the sleeve at
rest it plans one constant push so that the sleeve reaches x0 with ``xi'+`` in the middle of
the window of Eq. 12-13, using the real arrival speed and overlap time (MODEL-NOTES,
decision 4) instead of Eq. 11, and starts it ``latency`` seconds early.
"""
import bisect
import math

from .automaton import L4, wrap

MODES = ('constant', 'ramp', 'profile', 'synchronized')


def arrival(F, m, gap, x_fed):
    """Time to x0 from rest over ``gap`` [s], speed there [m/s], time to cover x_fed [s]."""
    a = F / m
    t1 = math.sqrt(2.0 * gap / a)
    v1 = a * t1
    t21 = (-v1 + math.sqrt(v1 * v1 + 2.0 * a * x_fed)) / a
    return t1, v1, t21


def free_window(dw, t21, Phi_b):
    """Interval of xi'+ at x0 [rad] from which the overlap is covered inside the gap."""
    if dw >= 0.0:
        return 0.0, Phi_b - dw * t21          # Eq. 12
    return -dw * t21, Phi_b                   # Eq. 13


class ForceLaw:
    """Actuator force [N] as a function of time [s] and the measured state (SI)."""

    def __init__(self, mode, F=150.0, ramp_rate=5000.0, ramp_limit=150.0, profile=(),
                 hold_force=20.0, latency=1e-3, plant=None, tick=1e-3):
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
        if mode == 'synchronized' and plant is None:
            raise ValueError('synchronized needs the plant geometry (x0, x_fed, Phi_b, phi, m)')
        if mode == 'profile' and len(profile) < 1:
            raise ValueError('profile needs at least one (t, F) point')
        self.mode, self.F, self.ramp_rate, self.ramp_limit = mode, F, ramp_rate, ramp_limit
        self.profile = sorted(profile)
        self._profile_t = [pt for pt, _ in self.profile]
        self.hold_force, self.latency, self.plant, self.tick = hold_force, latency, plant, tick
        self.t_push = None
        self.F_push = F
        self.t0 = None

    def force(self, t, x, v, xi_w, dw, loc):
        """Force to command now; ``loc`` 4 (engaged) switches to the hold force."""
        if loc == L4:
            return self.hold_force
        if self.t0 is None:
            self.t0 = t
        tr = t - self.t0
        if self.mode == 'constant':
            return self.F
        if self.mode == 'ramp':
            return math.copysign(min(abs(self.ramp_limit), self.ramp_rate * tr), self.ramp_limit)
        if self.mode == 'profile':
            i = bisect.bisect_right(self._profile_t, tr)
            if i == 0:
                return self.profile[0][1]
            if i == len(self.profile):
                return self.profile[-1][1]
            (ta, fa), (tb, fb) = self.profile[i - 1], self.profile[i]
            return fa + (fb - fa) * (tr - ta) / (tb - ta)
        if self.t_push is None:
            self._plan(t, x, xi_w, dw)
        return self.F_push if t >= self.t_push - self.latency - 1e-12 else 0.0

    def _plan(self, t, x, xi_w, dw):
        """Start the push on a plant tick; a slightly larger force keeps the arrival time."""
        wait = self.wait_time(x, xi_w, dw)
        n = math.ceil(wait / self.tick - 1e-9)
        self.t_push = t + n * self.tick
        gap, m = self.plant['x0'] - x, self.plant['m']
        t1 = arrival(self.F, m, gap, self.plant['x_fed'])[0] - (self.t_push - t - wait)
        self.F_push = 2.0 * gap * m / (t1 * t1)

    def wait_time(self, x, xi_w, dw):
        """Delay [s] before a push from rest at x so that x0 is met mid-window."""
        P = self.plant
        t1, _, t21 = arrival(self.F, P['m'], P['x0'] - x, P['x_fed'])
        lo, hi = free_window(dw, t21, P['Phi_b'])
        if dw == 0.0 or hi <= lo:
            return 0.0                        # no rotation, or no free window at this force
        target = 0.5 * (lo + hi)
        delta = target - (xi_w + dw * t1)
        phi = P['phi']
        return (delta % phi) / dw if dw > 0.0 else ((-delta) % phi) / -dw


def closed_loop(sim, law, t_end, dt=1e-3):
    """Run ``law`` against ``sim`` offline with one tick of delay, as the two nodes do."""
    p = sim.p
    trans = []
    while sim.state.t < t_end - 1e-12 and sim.state.loc != L4:
        s = sim.state
        F = law.force(s.t, s.x, s.v, wrap(s.xi, p.phi), s.dw, s.loc)
        trans += sim.advance(dt, F)
    return trans
