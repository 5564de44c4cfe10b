"""More budget never returns a worse plan: the planner's search is one fixed sequence of
rungs (`iteration_ladder`), and an iteration budget runs its first rungs while a time limit
(a `Deadline`) cuts it somewhere; a larger budget of either kind cuts it later."""

from __future__ import annotations

import itertools

from benchmarks.regimes_suite import family_mission
from tourplan import plan
from tourplan.planner.pipeline import iteration_ladder

from ..support import plan_until_tick


def test_every_budget_runs_the_rungs_of_every_smaller_one():
    """Rungs nest (what makes the plans monotone) and the last is at least 0.4 of the
    budget; without a budget the ladder goes on."""
    previous: tuple[int, ...] = ()
    for budget in range(1, 5001):
        rungs = tuple(iteration_ladder(budget))
        assert rungs[:len(previous)] == previous and list(rungs) == sorted(set(rungs))
        assert rungs[-1] <= budget and rungs[-1] >= 0.4 * budget
        previous = rungs
    assert tuple(iteration_ladder(200)) == (1, 2, 5, 10, 20, 50, 100, 200)
    assert list(itertools.islice(iteration_ladder(), 10))[-1] == 1000


def test_more_iterations_never_give_a_worse_plan():
    """On a mission where one run of 20 iterations was once slower than one of 10 (134.70 s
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


def test_a_later_deadline_never_gives_a_worse_plan():
    """The deadline's clock is a counter (one tick per reading), so where it cuts the search
    is exact: cut later, the plan is never slower; cut at once, the first verified plan is
    still returned (a deadline is armed only by a plan)."""
    mission = family_mission("mixed_speeds", 0)
    times = []
    for ticks in (1, 40, 400, 4000):
        result = plan_until_tick(mission, ticks)
        assert result.verification.ok and result.solver.rung >= 1
        times.append(result.mission_time)
    assert times == sorted(times, reverse=True), times
    assert times[-1] < times[0], times  # the counter did cut the search at different rungs
