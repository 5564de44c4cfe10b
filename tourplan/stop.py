"""One search budget for every loop: wall-clock seconds, iterations, or both.

Every search loop in tourplan asks its `Stop` once per round whether to go on, and nothing
else decides when a search ends. With an iteration budget alone the clock is never read, so
the same inputs and seed give the same result on an idle machine and on a loaded one; with
seconds alone the search is anytime (it stops at the clock); with both, the first reached
stops. A phase of a pipeline gets a share of the budget (`share`), which it then spends by
the same rule.

A `Deadline` is a time limit of another kind: it never decides what a search computes, only
where a fixed sequence of computations is cut (the planner's time limit cuts its ladder of
iteration budgets). Every `grant` of a Stop that carries one is a checkpoint, where
`OutOfTime` is raised once the deadline has passed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

__all__ = ["Deadline", "OutOfTime", "Stop"]


class OutOfTime(Exception):
    """A `Deadline` passed: the computation in progress is abandoned, not cut short."""


class Deadline:
    """A time limit that cuts a computation at a checkpoint instead of shortening it.

    Until `arm` is called (once there is a result to fall back on) it never fires: the
    first result is computed whatever the clock says."""

    def __init__(self, seconds: float, *, clock: Callable[[], float] = time.perf_counter
                 ) -> None:
        if not (seconds > 0 and math.isfinite(seconds)):
            raise ValueError(f"seconds must be a positive finite number, not {seconds!r}")
        self._clock = clock
        self._at = clock() + seconds
        self.armed = False

    def arm(self) -> None:
        self.armed = True

    def remaining_seconds(self) -> float:
        """Seconds to the deadline (infinite until armed)."""
        return max(0.0, self._at - self._clock()) if self.armed else math.inf

    @property
    def passed(self) -> bool:
        """Whether it is armed and its time has come."""
        return self.armed and self._clock() >= self._at

    def check(self) -> None:
        """Raise OutOfTime when armed and passed."""
        if self.passed:
            raise OutOfTime


class Stop:
    """A budget of `seconds` (wall clock, from when it was made) and/or `iterations`.

    `grant(n)` asks for up to n more iterations (a loop's round, or a compiled kernel's batch
    of rounds) and answers how many it may run: 0 means stop. An iteration is whatever the
    loop counts; phases that share one budget get their own `share` of it. A `deadline`
    makes every grant a checkpoint (see the module docstring).
    """

    def __init__(self, *, seconds: float | None = None, iterations: int | None = None,
                 clock: Callable[[], float] = time.perf_counter,
                 deadline: Deadline | None = None) -> None:
        if seconds is None and iterations is None:
            raise ValueError("a Stop needs seconds, iterations or both")
        if seconds is not None and not (seconds > 0 and math.isfinite(seconds)):
            raise ValueError(f"seconds must be a positive finite number, not {seconds!r}")
        if iterations is not None and (isinstance(iterations, bool) or int(iterations) != iterations
                                       or iterations < 1):
            raise ValueError(f"iterations must be a positive integer, not {iterations!r}")
        self._clock = clock
        self.deadline = deadline
        self.seconds = seconds
        self.iterations = None if iterations is None else int(iterations)
        self.used = 0
        self._ends_at = None if seconds is None else clock() + seconds

    @property
    def clocked(self) -> bool:
        """Whether the clock can end this budget (False: it is a pure iteration budget, and
        nothing that follows it may read the clock)."""
        return self._ends_at is not None

    def remaining_seconds(self) -> float:
        """Seconds left on the clock (infinite for a pure iteration budget)."""
        if self._ends_at is None:
            return math.inf
        return max(0.0, self._ends_at - self._clock())

    def remaining_iterations(self) -> float:
        """Iterations left (infinite when only the clock counts)."""
        if self.iterations is None:
            return math.inf
        return max(0, self.iterations - self.used)

    def spent(self) -> float:
        """The share of the budget used: of its iterations, or of its seconds, whichever is
        more (the clock is read only when the budget has one)."""
        share = 0.0 if self.iterations is None else self.used / self.iterations
        if self._ends_at is not None:
            assert self.seconds is not None
            share = max(share, 1.0 - self.remaining_seconds() / self.seconds)
        return share

    def checkpoint(self) -> None:
        """Raise OutOfTime when this budget's deadline has passed (see `Deadline`)."""
        if self.deadline is not None:
            self.deadline.check()

    def out_of_time(self) -> bool:
        """Whether the clock is spent or the deadline has passed (neither is read when the
        budget has none)."""
        return (self._ends_at is not None and self._clock() >= self._ends_at) or (
            self.deadline is not None and self.deadline.passed)

    def wall_limit(self) -> float | None:
        """Seconds a solver called now may run (its clock or its deadline, whichever comes
        first), or None when neither limits it."""
        seconds = min(self.remaining_seconds(), math.inf if self.deadline is None
                      else self.deadline.remaining_seconds())
        return None if math.isinf(seconds) else seconds

    def grant(self, wanted: int = 1) -> int:
        """Up to `wanted` more iterations, counted as used: 0 once the budget is spent (a
        checkpoint: raises OutOfTime once a deadline has passed)."""
        self.checkpoint()
        if self._ends_at is not None and self._clock() >= self._ends_at:
            return 0
        granted = int(min(wanted, self.remaining_iterations()))
        self.used += granted
        return granted

    def __call__(self) -> bool:
        """True when the loop must stop (checked once per round; a round that goes on is
        counted as one iteration)."""
        return self.grant(1) == 0

    def share(self, fraction: float, *, iterations: int | None = None) -> Stop:
        """A budget for one phase: `fraction` of the seconds left, and of the iterations left
        (or `iterations` exactly, where the phase counts in a unit of its own)."""
        if not 0 < fraction <= 1:
            raise ValueError(f"fraction must be in (0, 1], not {fraction!r}")
        seconds = None
        if self._ends_at is not None:
            seconds = max(1e-3, fraction * self.remaining_seconds())
        count = None
        if self.iterations is not None:
            count = iterations if iterations is not None else max(
                1, int(fraction * self.remaining_iterations()))
        return Stop(seconds=seconds, iterations=count, clock=self._clock,
                    deadline=self.deadline)

    def __repr__(self) -> str:
        parts = []
        if self.seconds is not None:
            parts.append(f"seconds={self.seconds:g}")
        if self.iterations is not None:
            parts.append(f"iterations={self.iterations}")
        return f"Stop({', '.join(parts)}; used {self.used})"
