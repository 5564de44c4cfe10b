"""The planner end to end: every plan verified, clusters, TSP reduction, Proposition 2,
mixed fleets, fixed ends, starts inside disks, shannon targets that need more than a pass."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan import Mission, Sensor, Target, Vehicle, verify
from tourplan.geometry import visibility_disks
from tourplan.planner import plan
from tourplan.sensing import pass_through_capacity

FAST = {"time_limit": 1.0, "iterations": 20}


def _random_mission(seed: int, sensor: Sensor, n: int = 8, m: int = 2) -> Mission:
    rng = np.random.default_rng(seed)
    targets = tuple(Target(f"t{i}", *rng.uniform(0, 200, 2), k=rng.uniform(2, 15),
                           info=rng.uniform(0.2, 3)) for i in range(n))
    vehicles = tuple(Vehicle(f"v{i}", *rng.uniform(0, 50, 2), speed=rng.uniform(1, 3),
                             bandwidth=rng.uniform(0.5, 2),
                             turn_radius=float(rng.choice([0.0, 3.0])),
                             end=(0.0, 0.0) if i == 1 else None) for i in range(m))
    return Mission(targets, vehicles, sensor)


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
@pytest.mark.parametrize("seed", range(4))
def test_random_missions_plan_and_verify(seed, sensor):
    """Small random missions (mixed fleet, a fixed end, turn radii): the plan verifies
    independently, every path starts at its vehicle and ends where required."""
    mission = _random_mission(seed, sensor)
    result = plan(mission, **FAST)
    again = verify(mission, result.paths)
    assert again.ok and result.ok
    assert again.mission_time == pytest.approx(result.mission_time)
    for vehicle in mission.vehicles:
        points = result.paths[vehicle.id]
        assert np.allclose(points[0], vehicle.start)
        if vehicle.end is not None:
            assert np.allclose(points[-1], vehicle.end)
    served = sorted(sum((t.target_ids for t in result.tours), ()))
    assert served == sorted(t.id for t in mission.targets)


def test_clusters_of_overlapping_disks():
    """Two tight groups and a loner: three clusters, the loner isolated and poorly visible."""
    targets = [Target(f"a{i}", 10.0 * i, 0.0, k=10.0, info=1.0) for i in range(3)]
    targets += [Target(f"b{i}", 1000.0 + 10.0 * i, 0.0, k=10.0, info=1.0) for i in range(3)]
    targets += [Target("loner", 500.0, 400.0, k=0.5, info=1.0)]
    mission = Mission(tuple(targets), (Vehicle("v", 0, 0, speed=1.0, bandwidth=1.0),))
    disks = visibility_disks(mission)
    assert disks.clusters == (0, 0, 0, 1, 1, 1, 2)
    assert disks.isolated.tolist() == [False] * 6 + [True]
    assert disks.poorly_visible.tolist() == [False] * 6 + [True]


def test_tiny_disks_reduce_to_the_travelling_salesman():
    """Poorly visible targets on a regular 12-gon, one vehicle returning to its start on a
    vertex: the tour is within 1 % of the perimeter, the optimum (Corollary 1)."""
    angles = 2 * np.pi * np.arange(12) / 12
    radius = 100.0
    targets = tuple(Target(f"p{i}", radius * np.cos(a), radius * np.sin(a), k=0.05, info=1.0)
                    for i, a in enumerate(angles[1:]))
    vehicle = Vehicle("v", radius, 0.0, speed=1.0, bandwidth=1.0, end=(radius, 0.0))
    result = plan(Mission(targets, (vehicle,)), **FAST)
    perimeter = 12 * 2 * radius * np.sin(np.pi / 12)
    assert result.ok
    assert perimeter * 0.95 < result.mission_time <= perimeter * 1.01


def test_proposition_2_mission_time_falls_with_visibility():
    """As every k grows, t_f falls towards 0 (the paper's Proposition 2)."""
    rng = np.random.default_rng(2)
    base = [(x, y) for x, y in rng.uniform(20, 100, (5, 2))]
    times = []
    for k in (1.0, 4.0, 16.0, 64.0, 256.0):
        targets = tuple(Target(f"t{i}", x, y, k=k, info=1.0) for i, (x, y) in enumerate(base))
        result = plan(Mission(targets, (Vehicle("v", 0, 0, 1.0, 1.0),)), **FAST)
        assert result.ok
        times.append(result.mission_time)
    assert all(a > b for a, b in zip(times, times[1:], strict=False))
    assert times[-1] < 0.05 * times[0]


def test_vehicle_starting_inside_a_disk():
    """A vehicle that starts inside a large disk still produces a verified plan."""
    targets = (Target("near", 1.0, 0.0, k=10.0, info=0.5), Target("far", 80.0, 0.0, k=3, info=1))
    result = plan(Mission(targets, (Vehicle("v", 0.0, 0.0, 1.0, 1.0),)), **FAST)
    assert result.ok


def test_shannon_target_beyond_one_pass_gets_a_loiter():
    """Under shannon a requirement above the pass-through capacity is met by loitering."""
    k, speed, bandwidth = 2.0, 1.0, 1.0
    need = 3.0 * pass_through_capacity(k) * bandwidth / speed
    mission = Mission((Target("deep", 50.0, 0.0, k=k, info=need),),
                      (Vehicle("v", 0.0, 0.0, speed, bandwidth),), Sensor.SHANNON)
    result = plan(mission, **FAST)
    assert result.ok
    # It flies laps over the target (a circle through it), not only one pass: the path comes
    # within k/10 of the target in several separate runs of vertices.
    close = np.hypot(*(result.paths["v"] - [50.0, 0.0]).T) < k / 10
    passes = int(close[0]) + int(np.count_nonzero(close[1:] & ~close[:-1]))
    assert passes >= 3


def test_more_vehicles_than_targets():
    """Idle vehicles stay at their start (time 0); the plan still verifies."""
    mission = Mission((Target("t", 30.0, 0.0, k=2.0, info=1.0),),
                      tuple(Vehicle(f"v{i}", 0.0, float(i), 1.0, 1.0) for i in range(3)))
    result = plan(mission, **FAST)
    assert result.ok and sum(1 for t in result.tours if t.target_ids) == 1


def test_same_seed_and_budget_give_the_same_plan():
    """Deterministic budget: identical tours twice."""
    mission = _random_mission(7, Sensor.LOW_SNR, n=12, m=3)
    first, second = plan(mission, **FAST), plan(mission, **FAST)
    for a, b in zip(first.tours, second.tours, strict=True):
        assert a.target_ids == b.target_ids and np.array_equal(a.points, b.points)


def test_interrupt_keeps_the_best_verified_plan_when_asked(monkeypatch):
    """Ctrl-C after a first verified variant: with keep_best_on_interrupt that plan comes
    back (verified, marked interrupted); without it the interrupt propagates."""
    import tourplan.planner.pipeline as planner

    real = planner._carried_through
    calls = []

    def interrupted_after_one(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "_carried_through", interrupted_after_one)
    mission = _random_mission(3, Sensor.LOW_SNR, n=5, m=1)
    result = plan(mission, keep_best_on_interrupt=True, **FAST)
    assert result.ok and result.solver.interrupted and verify(mission, result.paths).ok
    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        plan(mission, **FAST)


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
def test_turn_radius_vehicle_avoids_loops_at_small_disks(sensor):
    """Four poorly visible targets around the start, a 5 m turn radius: straight-line routing
    likes d, a, b, c, whose sharp turn at d costs a full loop (t_f 42.4 s before the planner
    chose headings and orders by the Dubins lengths it flies); c, b, a, d with the headings
    chosen needs none. The optimal-control baseline reaches 29.35 s (low-snr) on this mission."""
    positions = {"a": (10.0, 8.0), "b": (20.0, -4.0), "c": (4.0, -9.0), "d": (-6.0, 5.0)}
    mission = Mission(tuple(Target(n, x, y, k=0.6, info=1.0) for n, (x, y) in positions.items()),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.5, turn_radius=5.0),),
                      sensor)
    result = plan(mission, iterations=50, seed=0)
    assert result.ok
    assert result.tours[0].target_ids == ("c", "b", "a", "d")
    assert result.mission_time < 30.0


_COMPILES_WHILE_PLANNING = """
import json, sys
from numba.core import event
from benchmarks.regimes_suite import family_mission
from tourplan import Sensor, plan
from tourplan.planner.pipeline import load_kernels

load_kernels()
compiled = []


class Compiles(event.Listener):
    def on_start(self, ev):
        compiled.append(f"{ev.data.get('dispatcher')} {ev.data.get('args')}")

    def on_end(self, ev):
        pass


event.register("numba:compile", Compiles())
for family in ("loiters_mixed", "mixed_speeds", "turn_fixed_ends"):
    for sensor in Sensor:
        mission = family_mission(family, 0).replace(sensor=sensor)
        plan(mission, time_limit=0.3, seed=0)
        plan(mission, iterations=10, seed=0)  # rung 10 polishes
print(json.dumps(compiled))
"""


def test_nothing_compiles_inside_the_time_limit(tmp_path):
    """After `load_kernels` (which runs before the clock starts), planning compiles nothing:
    a first run then spends its whole time limit searching, as a warm one does. In a new
    process with an empty numba cache (as on a fresh install), so that every kernel the
    warm-up missed would compile here: a writable array where the warm-up passed a read-only
    one, a routing path (exact, search), sensor or stage (the polish) it did not take."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", _COMPILES_WHILE_PLANNING], cwd=root, env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.strip().splitlines()[-1]) == []


def test_the_far_field_of_a_large_verification_is_loaded_ahead(monkeypatch):
    """The verifier's far field (used above DENSE_PAIRS: large missions) is compiled by
    `load_kernels` too: verifying with it afterwards compiles nothing."""
    from numba.core import event

    from tourplan import verification
    from tourplan.planner.pipeline import load_kernels

    load_kernels()
    mission = Mission(tuple(Target(f"t{i}", 10.0 * i, 5.0, k=2.0, info=0.5) for i in range(30)),
                      (Vehicle("v", 0.0, 0.0, 1.0, 1.0),))
    path = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 10.0]])
    compiled = []

    class Compiles(event.Listener):
        def on_start(self, ev):
            compiled.append(str(ev.data.get("dispatcher")))

        def on_end(self, ev):
            pass

    monkeypatch.setattr(verification, "DENSE_PAIRS", 0)  # the far field, on a small mission
    listener = Compiles()
    event.register("numba:compile", listener)
    try:
        result = verification.verify(mission, {"v": path})
    finally:
        event.unregister("numba:compile", listener)
    assert compiled == []
    assert result.far_bound.max() > 0  # the far field was really used
