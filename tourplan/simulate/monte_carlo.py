"""Monte Carlo over seeds: many closed-loop runs of one mission, sharing the first plan."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..estimation import conservative_mission
from ..mission import Mission
from ..tours import Plan
from .closed_loop import Planner, RunResult, simulate_run

__all__ = ["MonteCarloResult", "default_planner", "simulate"]


def default_planner(*, time_limit: float = 2.0, iterations: int | None = 200,
                    seed: int = 0) -> Planner:
    """`tourplan.planner.plan` with this budget for every (re-)plan. A fixed search budget
    (`iterations`, the default) keeps a seed's simulation reproducible; iterations=None
    searches by the clock."""
    from ..planner import plan

    def planner(mission: Mission) -> Plan:
        return plan(mission, time_limit=time_limit, iterations=iterations, seed=seed)

    return planner


@dataclass(frozen=True)
class MonteCarloResult:
    """Runs of one mission over seeds: the first run in full, the success rate and t_f."""

    mission: Mission
    runs: tuple[RunResult, ...]
    settings: dict = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return float(np.mean([r.ok for r in self.runs]))

    @property
    def mission_times(self) -> np.ndarray:
        return np.array([r.mission_time for r in self.runs])


def simulate(mission: Mission, *, runs: int = 1, seed: int = 0, planner: Planner | None = None,
             replan_time_limit: float = 2.0, replan_iterations: int | None = 200,
             dt: float | None = None, closed_loop: bool = True, replan_threshold: float = 0.25,
             noise_model: str = "true", confidence: float | None = None,
             on_run: Callable[[int], None] | None = None) -> MonteCarloResult:
    """`runs` seeded missions (run i draws from SeedSequence(seed).spawn(runs)[i], so a seed
    gives the same results on any machine); the first plan, made on the priors, is shared.

    Without a `planner`, every plan and re-plan is `default_planner` with the budget
    `replan_time_limit` seconds / `replan_iterations` (each call's, not the simulation's).
    `on_run(i)` is called after each run (for a progress bar)."""
    if runs < 1:
        raise InputError(f"runs must be >= 1, got {runs}", column="runs")
    if confidence is not None and not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must be in (0, 1), got {confidence!r}",
                         column="confidence")
    planner = planner or default_planner(time_limit=replan_time_limit,
                                         iterations=replan_iterations, seed=seed)
    started = time.perf_counter()
    first_plan = planner(conservative_mission(mission, confidence) if confidence else mission)
    results = []
    for i, child in enumerate(np.random.SeedSequence(seed).spawn(runs)):
        results.append(simulate_run(
            mission, rng=np.random.default_rng(child), planner=planner, first_plan=first_plan,
            dt=dt, closed_loop=closed_loop, replan_threshold=replan_threshold,
            noise_model=noise_model, confidence=confidence))
        if on_run is not None:
            on_run(i)
    settings = {"runs": runs, "seed": seed, "closed_loop": closed_loop, "dt": dt,
                "replan_threshold": replan_threshold, "noise_model": noise_model,
                "confidence": confidence, "replan_time_limit": replan_time_limit,
                "replan_iterations": replan_iterations,
                "planned_mission_time": first_plan.mission_time,
                "wall_time": time.perf_counter() - started}
    return MonteCarloResult(mission, tuple(results), settings)
