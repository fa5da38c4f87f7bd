"""
Throttle: whether a repeated log line goes out now, decided before the logger is called.

rclpy's ``throttle_duration_sec`` looks up the caller's frame (``inspect.getframeinfo``,
about 1 ms) on every call, also on the suppressed ones: a controller sending bad values at
1 kHz then costs the plant its real time.  This check is a comparison.
"""
import math


class Throttle:
    """At most one line per ``period`` [wall s]; ``held`` counts the calls held back."""

    def __init__(self, period):
        self.period = period
        self.held = 0                 # calls held back before the line just allowed
        self._next = -math.inf
        self._holding = 0

    def allows(self, now):
        """Whether a line goes out at wall time ``now`` [s]; if so, ``held`` says how many not."""
        if now < self._next:
            self._holding += 1
            return False
        self.held, self._holding = self._holding, 0
        self._next = now + self.period
        return True

    def since(self):
        """Return the text a line appends for the calls held back before it ('' if none)."""
        return f' ({self.held} more since the last such line)' if self.held else ''
