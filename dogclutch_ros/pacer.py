"""
Pacer: when sim_node's ticks are due on the wall clock, without ROS.

``real_time_factor`` r > 0: tick k is due at wall time ``wall0 + k dt / r``; 0: as fast as
possible (no budget).  A plant far behind (more than 50 ticks) starts again from now
instead of racing to catch up.
"""
import math

FAR_BEHIND = 50          # ticks


class Pacer:
    """Timer period, work budget and due ticks of a plant stepping ``dt`` [s] a tick."""

    def __init__(self, dt, real_time_factor, lockstep_timeout=None):
        self.dt = dt
        self.lockstep_timeout = lockstep_timeout          # None: not in lockstep
        self.rtf = real_time_factor
        self._wall0 = None
        self._tick0 = 0

    @property
    def period(self):
        """Timer period [wall s]."""
        if self.rtf > 0:
            return self.dt / self.rtf
        # lockstep as fast as possible advances on a command's arrival: the timer only
        # notices a timeout (to within a tenth of it)
        if self.lockstep_timeout is not None:
            return min(0.1, self.lockstep_timeout / 10)
        return 1e-3

    @property
    def budget(self):
        """Wall seconds a tick's work may take (its period); none as fast as possible."""
        return self.dt / self.rtf if self.rtf > 0 else math.inf

    @property
    def anchored(self):
        return self._wall0 is not None

    def anchor(self, now, ticks):
        """Tick ``ticks`` is due at wall time ``now``."""
        self._wall0, self._tick0 = now, ticks

    def due(self, now, ticks):
        """
        Return (ticks due at wall time ``now`` after ``ticks`` done, how many of them late).

        Late ones started more than a period late; far behind, the pacer starts again from
        now and one tick is due.
        """
        n = self._tick0 + int((now - self._wall0) * self.rtf / self.dt) - ticks
        late = max(0, n - 1)
        if n > FAR_BEHIND:
            self.anchor(now, ticks)
            n = 1
        return n, late


class Ticker:
    """
    When sim_node's loop next calls its tick callback: rclpy's timer on the steady clock.

    Wall times are ``time.monotonic()`` seconds.  A late call does not pile up: the next one
    is the first period boundary after it (the pacer catches the ticks up).
    """

    SLACK = 1e-6          # wake this much after a boundary, so the pacer counts it due

    def __init__(self, period, now, running=True):
        self.period = period
        self._next = now + period if running else None

    @property
    def running(self):
        return self._next is not None

    def cancel(self):
        self._next = None

    def reset(self, now):
        """Run again: the next call one period after ``now``."""
        self._next = now + self.period

    def align(self, now):
        """If running, start the period boundaries at ``now`` (the pacer's anchor)."""
        if self._next is not None:
            self.reset(now)

    def timeout(self, now):
        """Return the seconds to wait from ``now`` until the next call, or None if cancelled."""
        if self._next is None:
            return None
        return max(0.0, self._next + self.SLACK - now)

    def due(self, now):
        """Whether a call is due at ``now``; if so, the next one is scheduled."""
        if self._next is None or now < self._next + self.SLACK:
            return False
        self._next += self.period * (1 + math.floor((now - self._next) / self.period))
        return True
