"""What a planning run reports about itself (plan.json's `solver`), as a typed record."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from .params import PlannerParams

__all__ = ["PlannerStats"]


@dataclass(frozen=True)
class PlannerStats:
    """How the returned plan was found.

    cost_shrink: the close-enough cost factor of the winning routing variant (None for a
    warm start); variants: how many were tried; routing: the winner's routing statistics;
    repairs / growth_rounds: the verify-and-repair rounds that shrank short disks and grew
    surplus ones; stage: which stage (refine-and-repair, rebalance, polish, warm start)
    produced the returned plan; rung: the rung of the search that produced it (see
    `iteration_ladder`); interrupted: Ctrl-C ended the run early (keep-best);
    confidence: the `--confidence` it was planned for, if any; polish: what the polish on the
    information yields did (accepted, status, t_f before and after, IPOPT iterations);
    wall_s: the whole run.
    """

    params: PlannerParams
    cost_shrink: float | None
    variants: int
    routing: Any
    repairs: int
    growth_rounds: int
    stage: str
    wall_s: float
    interrupted: bool = False
    rung: int | None = None
    confidence: float | None = None
    conservative_required: tuple[float, ...] | None = None
    polish: dict | None = None

    name = "tourplan"

    def to_dict(self) -> dict:
        routing = self.routing.to_dict() if hasattr(self.routing, "to_dict") else self.routing
        record = {"name": self.name, **asdict(self.params), "cost_shrink": self.cost_shrink,
                  "variants": self.variants, "routing": routing, "repairs": self.repairs,
                  "growth_rounds": self.growth_rounds, "stage": self.stage, "rung": self.rung,
                  "interrupted": self.interrupted, "polish": self.polish, "wall_s": self.wall_s}
        if self.confidence is not None:
            record["confidence"] = self.confidence
            record["conservative_required"] = list(self.conservative_required or ())
        return record
