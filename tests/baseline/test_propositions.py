"""The paper's properties on baseline solutions: Propositions 1 and 2, Corollary 1."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tourplan import Mission, Target
from tourplan.baseline import BaselineParams, solve_baseline, turning
from tourplan.geometry import visibility_disks

from .helpers import vehicle


def test_proposition_2_mission_time_falls_as_visibility_grows():
    """Proposition 2: with every k scaled up, t_f falls (towards 0)."""
    times = []
    for scale in (1.0, 3.0, 9.0):
        mission = Mission((Target("a", 8.0, 3.0, k=1.0 * scale, info=1.0),
                           Target("b", 14.0, -2.0, k=1.0 * scale, info=1.0)), (vehicle(),))
        plan = solve_baseline(mission, params=BaselineParams(nodes=30, starts=1, refine=False,
                                                             max_iterations=300))
        assert plan.ok
        times.append(plan.mission_time)
    assert times[0] > times[1] > times[2]
    assert times[2] < 0.3 * times[0]


def _shortest_open_order(start: tuple[float, float], xy: np.ndarray) -> tuple[int, ...]:
    """The order of the shortest open polyline from start through every point (brute force)."""
    def length(order: tuple[int, ...]) -> float:
        points = np.vstack([start, xy[list(order)]])
        return float(np.hypot(*np.diff(points, axis=0).T).sum())

    return min(itertools.permutations(range(len(xy))), key=length)


def test_proposition_1_on_poorly_visible_isolated_targets():
    """Isolated, poorly visible targets: the path is nearly straight away from them
    (Proposition 1: turning happens inside the disks). The path can bend only at its nodes,
    so a turn at a target spreads to the nodes next to it: "near" is within twice the pass
    radius plus one grid step."""
    positions = {"a": (10.0, 8.0), "b": (20.0, -4.0), "c": (4.0, -9.0), "d": (-6.0, 5.0)}
    mission = Mission(tuple(Target(n, x, y, k=0.6, info=1.0) for n, (x, y) in
                            positions.items()), (vehicle(),))
    disks = visibility_disks(mission)
    assert disks.poorly_visible.all()
    plan = solve_baseline(mission, params=BaselineParams(nodes=60, starts=3, refine=False,
                                                         max_iterations=300))
    assert plan.ok
    step = float(np.hypot(*np.diff(plan.tours[0].points, axis=0).T).max())
    turned = turning(plan, 2 * disks.radii + step)
    assert turned["outside"] < 0.05 * (turned["inside"] + turned["outside"])


@pytest.mark.parametrize("seed", range(4))
def test_corollary_1_poorly_visible_targets_are_visited_in_tsp_order(seed):
    """Corollary 1 on seeded missions of 4 isolated, poorly visible targets (pass radius
    about 0.5 m, at least 8 m apart): the baseline's visiting order is the order of the
    shortest open tour through the centres, and its plan verifies."""
    rng = np.random.default_rng([7, seed])
    xy = np.empty((0, 2))
    while len(xy) < 4:
        point = rng.uniform(-20.0, 20.0, 2)
        if np.hypot(*point) > 5.0 and all(np.hypot(*(point - q)) >= 8.0 for q in xy):
            xy = np.vstack([xy, point])
    mission = Mission(tuple(Target("abcd"[j], float(x), float(y), k=0.6, info=1.0)
                            for j, (x, y) in enumerate(xy)), (vehicle(),))
    assert visibility_disks(mission).poorly_visible.all()
    plan = solve_baseline(mission, params=BaselineParams(nodes=40, starts=3, refine=False,
                                                         max_iterations=300))
    assert plan.ok
    assert plan.tours[0].target_ids == tuple("abcd"[i] for i in
                                             _shortest_open_order((0.0, 0.0), xy))


def test_turning_counts_a_right_angle_inside_or_outside():
    """An L-shaped path turns by pi/2 at its corner: inside a disk that holds the corner,
    outside one that does not."""
    from tourplan.tours import Tour, make_plan

    mission = Mission((Target("a", 10.0, 0.0, k=1.0, info=1.0),), (vehicle(),))
    plan = make_plan(mission, [Tour("v", [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])])
    assert turning(plan, np.array([1.0])) == pytest.approx({"inside": np.pi / 2,
                                                            "outside": 0.0})
    moved = make_plan(mission, [Tour("v", [[0.0, 0.0], [20.0, 0.0], [20.0, 10.0]])])
    assert turning(moved, np.array([1.0])) == pytest.approx({"inside": 0.0,
                                                             "outside": np.pi / 2})
