"""One search budget for every loop: wall-clock seconds, iterations, or both.

Every search loop in tourplan asks its `Stop` once per round whether to go on, and nothing
else decides when a search ends. With an iteration budget alone the clock is never read, so
the same inputs and seed give the same result on an idle machine and on a loaded one; with
seconds alone the search is anytime (it stops at the clock); with both, the first reached
stops. A phase of a pipeline gets a share of the budget (`share`), which it then spends by
the same rule.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

__all__ = ["Stop"]


class Stop:
    """A budget of `seconds` (wall clock, from when it was made) and/or `iterations`.

    `grant(n)` asks for up to n more iterations (a loop's round, or a compiled kernel's batch
    of rounds) and answers how many it may run: 0 means stop. An iteration is whatever the
    loop counts; phases that share one budget get their own `share` of it.
    """

    def __init__(self, *, seconds: float | None = None, iterations: int | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        if seconds is None and iterations is None:
            raise ValueError("a Stop needs seconds, iterations or both")
        if seconds is not None and not (seconds > 0 and math.isfinite(seconds)):
            raise ValueError(f"seconds must be a positive finite number, not {seconds!r}")
        if iterations is not None and (isinstance(iterations, bool) or int(iterations) != iterations
                                       or iterations < 1):
            raise ValueError(f"iterations must be a positive integer, not {iterations!r}")
        self._clock = clock
        self.seconds = seconds
        self.iterations = None if iterations is None else int(iterations)
        self.used = 0
        self._deadline = None if seconds is None else clock() + seconds

    @property
    def clocked(self) -> bool:
        """Whether the clock can end this budget (False: it is a pure iteration budget, and
        nothing that follows it may read the clock)."""
        return self._deadline is not None

    def remaining_seconds(self) -> float:
        """Seconds left on the clock (infinite for a pure iteration budget)."""
        if self._deadline is None:
            return math.inf
        return max(0.0, self._deadline - self._clock())

    def remaining_iterations(self) -> float:
        """Iterations left (infinite when only the clock counts)."""
        if self.iterations is None:
            return math.inf
        return max(0, self.iterations - self.used)

    def grant(self, wanted: int = 1) -> int:
        """Up to `wanted` more iterations, counted as used: 0 once the budget is spent."""
        if self._deadline is not None and self._clock() >= self._deadline:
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
        if self._deadline is not None:
            seconds = max(1e-3, fraction * self.remaining_seconds())
        count = None
        if self.iterations is not None:
            count = iterations if iterations is not None else max(
                1, int(fraction * self.remaining_iterations()))
        return Stop(seconds=seconds, iterations=count, clock=self._clock)

    def __repr__(self) -> str:
        parts = []
        if self.seconds is not None:
            parts.append(f"seconds={self.seconds:g}")
        if self.iterations is not None:
            parts.append(f"iterations={self.iterations}")
        return f"Stop({', '.join(parts)}; used {self.used})"
