"""Every plan verifies (issue 7, part 2), and the same inputs give the same plan (part 3).

Small random missions - both sensor models, clustered and spread targets, mixed fleets, fixed
ends, turn radii - go through tourplan.planner.plan. Each emitted plan is checked from its
points alone, by the independent integrator: every path starts at its vehicle's start and ends
at its end when one is given, no target is dropped, and collected >= required. An
InfeasibleError must name what failed. `make soak` (TOURPLAN_SOAK=1) runs thousands.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks.regimes_suite import family_mission
from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.errors import InfeasibleError
from tourplan.io import waypoints_csv
from tourplan.planner import plan

from .support import check_plan, plan_until_tick

SOAK = bool(os.environ.get("TOURPLAN_SOAK"))
EXAMPLES = 3000 if SOAK else 100
PROPERTY = settings(max_examples=EXAMPLES, deadline=None, derandomize=not SOAK,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@st.composite
def missions(draw: st.DrawFn) -> Mission:
    """A small mission: 1-6 targets, spread or in a cluster, 1-3 vehicles of mixed kinds."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, 6))
    extent = 10 ** rng.uniform(0.5, 2.5)
    clustered = draw(st.booleans())
    centre = rng.uniform(-extent, extent, 2)
    spread = extent * (0.05 if clustered else 1.0)
    targets = tuple(
        Target(f"t{i}", *(centre + rng.uniform(-spread, spread, 2)),
               k=extent * 10 ** rng.uniform(-2.0, -0.5), info=10 ** rng.uniform(-1, 1))
        for i in range(n))
    vehicles = []
    for j in range(draw(st.integers(1, 3))):
        start = rng.uniform(-extent, extent, 2)
        turn = extent * 0.05 if draw(st.booleans()) else 0.0
        end = tuple(rng.uniform(-extent, extent, 2)) if draw(st.booleans()) else None
        vehicles.append(Vehicle(f"v{j}", *start, speed=10 ** rng.uniform(-0.5, 1),
                                bandwidth=10 ** rng.uniform(-0.5, 0.5), turn_radius=turn,
                                end=end))
    sensor = draw(st.sampled_from([Sensor.LOW_SNR, Sensor.SHANNON]))
    return Mission(targets, tuple(vehicles), sensor)


@PROPERTY
@given(mission=missions())
def test_every_emitted_plan_verifies(mission):
    """Random small missions: a verified plan, or an InfeasibleError that says why."""
    try:
        result = plan(mission, time_limit=2.0, iterations=1, seed=0)
    except InfeasibleError as error:
        assert str(error).strip() and "\n" not in str(error)
        return
    check_plan(mission, result)


# The budget properties: the regimes suite's families where the budget matters.
BUDGET_PROPERTY = settings(max_examples=100 if SOAK else 3, deadline=None,
                           derandomize=not SOAK, suppress_health_check=[HealthCheck.too_slow])
BUDGET_FAMILIES = st.sampled_from(["turn_fixed_ends", "mixed_speeds"])


def _two_budgets(largest: int) -> st.SearchStrategy[list[int]]:
    return st.lists(st.integers(1, largest), min_size=2, max_size=2, unique=True)


@BUDGET_PROPERTY
@given(family=BUDGET_FAMILIES, index=st.integers(0, 10**6), budgets=_two_budgets(25))
def test_a_larger_iteration_budget_never_gives_a_slower_plan(family, index, budgets):
    """Missions of the regimes suite's families where the budget matters (15-30 targets,
    fixed ends and turn radii, or mixed speeds; one run of 20 iterations was once slower than
    one of 10 there): the plan at the larger of two iteration budgets verifies and is at most
    as slow as the one at the smaller (the larger runs the smaller's rungs, which must give
    the same plans)."""
    mission = family_mission(family, index)
    small, large = sorted(budgets)
    try:
        before = plan(mission, iterations=small, seed=0)
    except InfeasibleError:
        return  # nothing to compare against
    after = plan(mission, iterations=large, seed=0)  # its rungs include the smaller one's
    check_plan(mission, after)
    assert after.mission_time <= before.mission_time, (small, large)


@BUDGET_PROPERTY
@given(family=BUDGET_FAMILIES, index=st.integers(0, 10**6), ticks=_two_budgets(3000))
def test_a_later_deadline_never_gives_a_slower_plan(family, index, ticks):
    """The same missions under a time limit whose clock is a counter (one tick per reading,
    so where it cuts the search is exact): cut later, the plan verifies and is at most as
    slow (a time limit cuts one fixed sequence of plans)."""
    mission = family_mission(family, index)
    times = []
    for count in sorted(ticks):
        try:
            result = plan_until_tick(mission, count)
        except InfeasibleError:
            return  # its first rung has no plan: nothing to compare
        check_plan(mission, result)
        times.append(result.mission_time)
    assert times[1] <= times[0], ticks


def _determinism_mission() -> Mission:
    rng = np.random.default_rng(7)
    targets = tuple(Target(f"t{i}", *rng.uniform(0, 100, 2), k=rng.uniform(2, 6),
                           info=rng.uniform(0.2, 2)) for i in range(12))
    vehicles = (Vehicle("a", 0, 0, speed=2, bandwidth=1),
                Vehicle("b", 100, 0, speed=1.5, bandwidth=1, turn_radius=3, end=(100, 100)))
    return Mission(targets, vehicles, Sensor.SHANNON)


def test_same_inputs_seed_and_iterations_give_identical_plans():
    """With a deterministic budget (iterations), two runs give byte-identical waypoints."""
    mission = _determinism_mission()
    first = plan(mission, time_limit=30.0, iterations=3, seed=5)
    second = plan(mission, time_limit=30.0, iterations=3, seed=5)
    assert waypoints_csv(first) == waypoints_csv(second)
    check_plan(mission, first)


def _plan_in_a_new_process(folder: Path, out: str, *, time_limit: str = "60",
                           picture: bool = False) -> dict[str, bytes]:
    command = [sys.executable, "-m", "tourplan", "plan", str(folder / "targets.csv"),
               "--vehicles", str(folder / "vehicles.csv"), "--out", str(folder / out),
               "--iterations", "3", "--seed", "11", "--time-limit", time_limit, "-q"]
    if not picture:
        command.append("--no-picture")
    done = subprocess.run(command, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONHASHSEED": "random"})
    assert done.returncode == 0, done.stderr
    return {p.name: p.read_bytes() for p in sorted((folder / out).iterdir())}


def _write_determinism_mission(folder: Path) -> None:
    mission = _determinism_mission()
    (folder / "targets.csv").write_text("id,x,y,k,info\n" + "".join(
        f"{t.id},{t.x!r},{t.y!r},{t.k!r},{t.info!r}\n" for t in mission.targets))
    (folder / "vehicles.csv").write_text(
        "id,x,y,speed,bandwidth,turn_radius,end_x,end_y\na,0,0,2,1,,,\nb,100,0,1.5,1,3,100,100\n")


def test_the_cli_is_deterministic_across_processes(tmp_path):
    """Two processes (different hash seeds), same files, seed and --iterations: the same
    waypoints.csv and plan.geojson bytes, and plan.json equal up to the solver's wall time."""
    _write_determinism_mission(tmp_path)
    first = _plan_in_a_new_process(tmp_path, "one")
    second = _plan_in_a_new_process(tmp_path, "two")
    assert first["waypoints.csv"] == second["waypoints.csv"]
    assert first["plan.geojson"] == second["plan.geojson"]
    one, two = (_without_wall_times(json.loads(files["plan.json"])) for files in (first, second))
    assert one == two


def _without_wall_times(value: object) -> object:
    """The JSON value with every measured wall time (keys "wall...") left out, at any depth."""
    if isinstance(value, dict):
        return {key: _without_wall_times(item) for key, item in value.items()
                if not key.startswith("wall")}
    if isinstance(value, list):
        return [_without_wall_times(item) for item in value]
    return value


def test_an_iteration_budget_gives_the_same_files_under_cpu_load(tmp_path):
    """--iterations replaces the clock: idle with a long time limit, and with a busy loop on
    every core and a time limit of 0.2 s, the same waypoints.csv, plan.geojson and plan.png
    bytes come out."""
    _write_determinism_mission(tmp_path)
    idle = _plan_in_a_new_process(tmp_path, "idle", picture=True)
    spin = "while True: pass"
    busy = [subprocess.Popen([sys.executable, "-c", spin]) for _ in range(os.cpu_count() or 2)]
    try:
        loaded = _plan_in_a_new_process(tmp_path, "loaded", time_limit="0.2", picture=True)
    finally:
        for process in busy:
            process.kill()
            process.wait()
    for name in ("waypoints.csv", "plan.geojson", "plan.png"):
        assert idle[name] == loaded[name], name
