"""Command stamp ages judged on a clock that does not jump.

`SteadyWallClock.now()` is the wall time [s] taken once at construction and advanced by the monotonic clock:
a step of the wall clock (NTP step, an operator's `date -s`) moves neither the driver's judgement of a
command's age nor its timers. `skew_s()` says how far the wall clock has since stepped away, for the refusal
reasons and diagnostics. Injectable `wall` and `mono` callables make the jump testable.
"""
from __future__ import annotations

import time
from collections.abc import Callable


class SteadyWallClock:
    """Wall time [s] that follows the monotonic clock from one baseline."""

    def __init__(self, wall: Callable[[], float] = time.time, mono: Callable[[], float] = time.monotonic) -> None:
        self._wall, self._mono = wall, mono
        self.rebase()

    def rebase(self) -> None:
        """Take a new baseline (at configure: the wall clock is trusted once, then never again)."""
        self._wall0, self._mono0 = float(self._wall()), float(self._mono())

    def now(self) -> float:
        """Baseline wall time + monotonic time elapsed since [s]."""
        return self._wall0 + (float(self._mono()) - self._mono0)

    def monotonic(self) -> float:
        """The monotonic clock itself [s] (leases, heartbeats, state ages)."""
        return float(self._mono())

    def skew_s(self) -> float:
        """Wall clock minus this clock [s]: 0 until the wall clock steps."""
        return float(self._wall()) - self.now()
