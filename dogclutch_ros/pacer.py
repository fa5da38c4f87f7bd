"""
Pacer: when sim_node's ticks are due on the wall clock, without ROS.

``real_time_factor`` r > 0: tick k is due at wall time ``wall0 + k dt / r``; 0: as fast as
possible (no budget).  A plant a few ticks behind runs them at once (catches up); far
behind (more than 50 ticks) it skips those periods instead of racing through them: the pace
starts again from now, and simulated time stays behind the wall clock by them.
"""
from dataclasses import dataclass
import math

FAR_BEHIND = 50          # ticks


@dataclass(frozen=True)
class Due:
    """
    What the pacer asks at a wall time: run ``ticks`` now.

    ``late``: of those, how many started more than a period late (caught up now);
    ``skipped``: periods the plant fell behind by and will not catch up (re-anchored).
    """

    ticks: int
    late: int = 0
    skipped: int = 0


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
        Return the Due ticks at wall time ``now`` with ``ticks`` done.

        n ticks due: the n - 1 before the last started more than a period late and are
        caught up now.  Far behind, the pacer starts again from now: one tick is due, the
        n - 1 periods before it are skipped (none is late).
        """
        n = self._tick0 + int((now - self._wall0) * self.rtf / self.dt) - ticks
        if n > FAR_BEHIND:                    # the one run now is the tick due now
            self.anchor(now - self.dt / self.rtf, ticks)
            return Due(1, skipped=n - 1)
        return Due(max(0, n), late=max(0, n - 1))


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
