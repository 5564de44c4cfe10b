"""Closed-loop exploration under uncertainty (the paper, Section IV): one run
(`simulate_run`) and Monte Carlo over seeds (`simulate`). Files: `tourplan.io.simulation`;
pictures: `tourplan.plotting.simulation`."""

from .closed_loop import NOISE_MODELS, Planner, RunResult, simulate_run, true_mission
from .monte_carlo import MonteCarloResult, default_planner, simulate

__all__ = [
    "NOISE_MODELS",
    "Planner",
    "RunResult",
    "MonteCarloResult",
    "default_planner",
    "simulate",
    "simulate_run",
    "true_mission",
]
