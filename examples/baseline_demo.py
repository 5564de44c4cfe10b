"""The paper's properties, checked on optimal-control baseline solutions.

Run: .venv/bin/python examples/baseline_demo.py  (about a minute on one core)

- Proposition 1 (isolated targets): the optimal path is nearly straight away from the targets
  and turns inside their visibility disks. Measured: the total heading change of the baseline's
  path inside and outside disks of twice the pass radius.
- Proposition 2: t_f falls towards 0 as the visibility k grows (all k scaled together).
- Corollary 1 (isolated, poorly visible targets): the visiting order is the order of the
  shortest open tour through the target centres (a TSP over points).
"""

from __future__ import annotations

import itertools

import numpy as np

from tourplan import Mission, Target, Vehicle
from tourplan.baseline import BaselineParams, solve_baseline, turning
from tourplan.geometry import visibility_disks


def _vehicle() -> Vehicle:
    return Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.5)


def proposition_1() -> None:
    positions = [(10.0, 8.0), (20.0, -4.0), (4.0, -9.0), (-6.0, 5.0), (28.0, 10.0)]
    for k in (0.6, 1.0, 1.5):
        mission = Mission(tuple(Target(f"t{i}", x, y, k=k, info=1.0)
                                for i, (x, y) in enumerate(positions)), (_vehicle(),))
        disks = visibility_disks(mission)
        plan = solve_baseline(mission, params=BaselineParams(nodes=100, starts=3))
        turned = turning(plan, 2 * disks.radii)
        share = turned["outside"] / max(turned["inside"] + turned["outside"], 1e-300)
        print(f"Proposition 1, k = {k}: pass radius {disks.radii.mean():.3g} m, turning "
              f"inside disks {np.degrees(turned['inside']):.1f} deg, outside "
              f"{np.degrees(turned['outside']):.2f} deg ({100 * share:.2g} %), "
              f"t_f = {plan.mission_time:.5g} s, verified {plan.ok}")


def proposition_2() -> None:
    for scale in (0.5, 1.0, 2.0, 4.0, 8.0, 16.0):
        mission = Mission((Target("a", 8.0, 3.0, k=scale, info=1.0),
                           Target("b", 14.0, -2.0, k=scale, info=1.0)), (_vehicle(),))
        plan = solve_baseline(mission, params=BaselineParams(nodes=60, starts=2))
        print(f"Proposition 2, k = {scale:5.2f}: t_f = {plan.mission_time:.5g} s "
              f"(verified {plan.ok})")


def corollary_1() -> None:
    rng = np.random.default_rng(7)
    agree = trials = 0
    while trials < 5:
        xy = rng.uniform(-30.0, 30.0, size=(5, 2))
        mission = Mission(tuple(Target(f"t{i}", x, y, k=0.5, info=1.0)
                                for i, (x, y) in enumerate(xy)), (_vehicle(),))
        if not visibility_disks(mission).poorly_visible.all():
            continue  # Corollary 1 speaks of isolated, poorly visible targets only
        trials += 1
        plan = solve_baseline(mission, params=BaselineParams(nodes=100, starts=4))

        def length(order: tuple[int, ...], xy: np.ndarray = xy) -> float:
            points = np.vstack([[0.0, 0.0], xy[list(order)]])
            return float(np.hypot(*np.diff(points, axis=0).T).sum())

        shortest = tuple(f"t{i}" for i in min(itertools.permutations(range(5)), key=length))
        same = plan.tours[0].target_ids == shortest
        agree += same and plan.ok
        tsp_start = [a for a in plan.solver.starts
                     if a.label.split(" (try")[0] == "order " + ",".join(shortest) and a.verified]
        tsp_time = (f"{min(a.mission_time for a in tsp_start):.5g} s" if tsp_start
                    else "not verified from any try")
        print(f"Corollary 1, mission {trials}: baseline order {','.join(plan.tours[0].target_ids)}"
              f" (t_f {plan.mission_time:.5g} s), TSP order {','.join(shortest)} (its start: "
              f"{tsp_time}): {'same' if same else 'DIFFERENT'}"
              + ("" if plan.ok else " -- the baseline did NOT converge (not verified)"))
    print(f"Corollary 1: {agree}/{trials} verified baseline orders are the TSP order")


if __name__ == "__main__":
    proposition_1()
    proposition_2()
    corollary_1()
