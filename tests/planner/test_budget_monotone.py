"""A larger iteration budget never returns a worse plan: the budget is spent as a ladder of
whole runs whose rungs every larger budget also runs (`iteration_ladder`)."""

from __future__ import annotations

from benchmarks.regimes_suite import family_mission
from tourplan import plan
from tourplan.planner.pipeline import iteration_ladder


def test_every_budget_runs_the_rungs_of_every_smaller_one():
    """Rungs nest (what makes the plans monotone), the largest is at least 0.4 of the
    budget and all of them cost less than twice it."""
    previous: set[int] = set()
    for budget in range(1, 5001):
        rungs = iteration_ladder(budget)
        assert previous <= set(rungs) and list(rungs) == sorted(set(rungs))
        assert rungs[-1] <= budget and rungs[-1] >= 0.4 * budget
        assert sum(rungs) < 2 * rungs[-1]
        previous = set(rungs)
    assert iteration_ladder(200) == (1, 2, 5, 10, 20, 50, 100, 200)


def test_more_iterations_never_give_a_worse_plan():
    """On a mission where one run of 20 iterations was slower than one of 10 (134.70 s
    against 132.03 s: a fixed-ends, turn-radius family mission), t_f never rises with the
    budget, and each plan records the budget it was asked for and the rung that produced
    it."""
    mission = family_mission("turn_fixed_ends", 1)
    times = []
    for budget in (10, 20):
        result = plan(mission, iterations=budget, seed=0)
        assert result.verification.ok
        assert result.solver.params.iterations == budget
        assert result.solver.rung in iteration_ladder(budget)
        times.append(result.mission_time)
    assert times[1] <= times[0], times
