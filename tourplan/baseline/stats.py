"""What the baseline did, typed: every IPOPT run of every start, and which start won."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .model import MARGIN, REGULARISATION
from .params import BaselineParams

__all__ = ["SolveRecord", "StartRecord", "BaselineStats"]


@dataclass(frozen=True)
class SolveRecord:
    """One IPOPT run: its status and iterations, its wall time, and what the verifier says of
    the paths it ended on (t_f in seconds; NaN until they are verified)."""

    status: str
    iterations: int
    converged: bool
    wall_s: float
    coarse: bool = False
    mission_time: float = math.nan
    verified: bool = False


@dataclass(frozen=True)
class StartRecord:
    """One start (a visiting order, or the warm start, in one of its ways): its solves and
    its best verified outcome; abandoned when its first solve ended far behind the best."""

    label: str
    solves: tuple[SolveRecord, ...]
    mission_time: float
    verified: bool
    abandoned: bool = False


@dataclass(frozen=True)
class BaselineStats:
    """The run as a whole: settings, starts in the order tried, the refinement, the winner.

    warm_start_kept: the warm start's own tours were returned, because no solve beat them;
    budget_spent: time_limit was used up (the search may have skipped starts, ways or rounds).
    """

    params: BaselineParams
    starts: tuple[StartRecord, ...]
    refinement: StartRecord | None
    winner: str
    final_nodes: int
    verified: bool
    warm_start: bool
    warm_start_kept: bool
    budget_spent: bool
    wall_s: float

    def to_dict(self) -> dict:
        """Plain JSON-ready data for plan.json (NaN t_f of unverified solves becomes null)."""
        data = dataclasses.asdict(self)
        data = _finite(data)
        return {"name": "baseline",
                "method": "direct multiple shooting, exact unicycle flow per interval, IPOPT",
                "regularisation": REGULARISATION, "margin": MARGIN, **data}


def _finite(value: object) -> object:
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
