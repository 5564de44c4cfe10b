"""Degenerate and extreme missions (issue 7, part 5), time limits and Ctrl-C (part 4).

Each mission either plans correctly - checked from the plan's points by the integrator, as in
test_properties - or fails with an InfeasibleError that says why (exit 3 on the command line).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.planner import plan

from .support import check_plan

SOAK = bool(os.environ.get("TOURPLAN_SOAK"))
SENSORS = [Sensor.LOW_SNR, Sensor.SHANNON]


def _vehicle(ident: str = "v", x: float = 0.0, y: float = 0.0, **options) -> Vehicle:
    return Vehicle(ident, x, y, speed=options.pop("speed", 1.0),
                   bandwidth=options.pop("bandwidth", 1.0), **options)


def _target(ident: str, x: float, y: float, k: float = 1.0, info: float = 1.0) -> Target:
    return Target(ident, x, y, k=k, info=info)


EXTREMES = {
    "one target": ([_target("a", 10, 0)], [_vehicle()]),
    "coincident targets": ([_target("a", 10, 0), _target("b", 10, 0),
                            _target("c", 10, 0, info=3)], [_vehicle()]),
    "vehicle starts on a target": ([_target("a", 0, 0), _target("b", 5, 5)], [_vehicle()]),
    "vehicle starts on its only target": ([_target("a", 0, 0)], [_vehicle()]),
    "turning vehicle starts on a target": ([_target("a", 0, 0)],
                                           [_vehicle(turn_radius=2.0, heading=0.0)]),
    "target at the vehicle's end": ([_target("a", 10, 0), _target("b", 20, 5)],
                                    [_vehicle(end=(20.0, 5.0))]),
    "turning vehicle ends on its target": ([_target("b", 20, 5)],
                                           [_vehicle(end=(20.0, 5.0), turn_radius=1.0)]),
    "k from 1e-3 to 1e3 m": ([_target("a", 10, 0, k=1e-3, info=0.01),
                              _target("b", 20, 0, k=1e3, info=1.0)], [_vehicle()]),
    "coordinates near 1e7 m": ([_target("a", 1e7, 1e7, k=10), _target("b", 1e7 + 50, 1e7, k=10)],
                               [_vehicle(x=1e7 - 100, y=1e7)]),
    "extent of 2e7 m": ([_target("a", 1e7, 0, k=10), _target("b", -1e7, 0, k=10)],
                        [_vehicle(), _vehicle("w", 5e6, 5e6)]),
    "a mission 1e-6 m across": ([_target("a", 1e-6, 0, k=1e-7, info=1e-7),
                                 _target("b", 2e-6, 1e-6, k=1e-7, info=1e-7)], [_vehicle()]),
    "more vehicles than targets": ([_target("a", 10, 0)],
                                   [_vehicle(f"v{i}", i, 0) for i in range(5)]),
    "more vehicles than targets, fixed ends": (
        [_target("a", 10, 0)], [_vehicle(f"v{i}", i, 0, end=(i, 1.0)) for i in range(3)]),
    "a requirement far beyond one pass": ([_target("a", 10, 0, info=50.0)], [_vehicle()]),
}


@pytest.mark.parametrize("sensor", SENSORS, ids=str)
@pytest.mark.parametrize("name", list(EXTREMES))
def test_degenerate_missions_plan_correctly(name, sensor):
    """Each degenerate mission yields a plan that verifies from its points."""
    targets, vehicles = EXTREMES[name]
    mission = Mission(tuple(targets), tuple(vehicles), sensor)
    check_plan(mission, plan(mission, time_limit=5.0, iterations=1, seed=0))


def _write_mission(folder: Path, targets: list[Target], vehicles: list[Vehicle]) -> None:
    (folder / "targets.csv").write_text("id,x,y,k,info\n" + "".join(
        f"{t.id},{t.x!r},{t.y!r},{t.k!r},{t.info!r}\n" for t in targets))
    rows = []
    for v in vehicles:
        end = ("", "") if v.end is None else tuple(repr(c) for c in v.end)
        rows.append(f"{v.id},{v.x!r},{v.y!r},{v.speed!r},{v.bandwidth!r},{v.turn_radius!r},"
                    f"{end[0]},{end[1]}\n")
    (folder / "vehicles.csv").write_text(
        "id,x,y,speed,bandwidth,turn_radius,end_x,end_y\n" + "".join(rows))


def _plan_command(folder: Path, *options: str) -> list[str]:
    return [sys.executable, "-m", "tourplan", "plan", str(folder / "targets.csv"),
            "--vehicles", str(folder / "vehicles.csv"), "--out", str(folder / "out"),
            "--no-picture", "-q", *options]


def test_a_loiter_of_a_million_laps_plans_or_fails_clearly(tmp_path):
    """A requirement that needs ~1e6 loiter laps: a verified plan, or exit 3 with one line
    (how long it takes is the benchmarks' business, not a test's: no wall-time assertion)."""
    _write_mission(tmp_path, [_target("a", 1e-6, 0, k=1e-7, info=1.0)], [_vehicle()])
    done = subprocess.run(_plan_command(tmp_path, "--sensor", "shannon", "--time-limit", "2"),
                          capture_output=True, text=True, timeout=900)
    assert done.returncode in (0, 3), done.stderr
    if done.returncode == 3:
        assert done.stderr.count("\n") == 1 and "infeasible" in done.stderr


@pytest.mark.parametrize("name", ["vehicle starts on its only target",
                                  "more vehicles than targets, fixed ends",
                                  "k from 1e-3 to 1e3 m"])
def test_degenerate_missions_through_the_cli(tmp_path, capsys, name):
    """`tourplan plan` on a degenerate mission: exit 0 with the spec's files, or exit 3 with
    one stderr line and nothing written."""
    from tourplan.app.cli import main

    targets, vehicles = EXTREMES[name]
    _write_mission(tmp_path, targets, vehicles)
    code = main(["plan", str(tmp_path / "targets.csv"), "--vehicles",
                 str(tmp_path / "vehicles.csv"), "--out", str(tmp_path / "out"),
                 "--iterations", "1", "--no-picture", "-q"])
    err = capsys.readouterr().err
    assert code in (0, 3), err
    if code == 0:
        assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
            "plan.geojson", "plan.json", "waypoints.csv"]
    else:
        assert err.count("\n") == 1 and not (tmp_path / "out").exists()


def _large_mission(n: int, *, extent: float, seed: int = 3) -> tuple[list[Target], list[Vehicle]]:
    rng = np.random.default_rng(seed)
    targets = [_target(f"t{i}", *p, k=2.0, info=0.5)
               for i, p in enumerate(rng.uniform(0, extent, (n, 2)))]
    return targets, [_vehicle(f"v{j}", speed=5.0) for j in range(4)]


@pytest.mark.skipif(not SOAK, reason="10,000 targets: only in `make soak` (TOURPLAN_SOAK=1)")
def test_ten_thousand_targets_in_one_cluster():
    """10,000 targets whose disks all overlap plan and verify (no time bound asserted: the
    lead measured about 200 s with a 10 s limit on a loaded 2-core machine, most of it in the
    10,000 x 10,000 distance matrix, OR-Tools model building and verification)."""
    targets, vehicles = _large_mission(10_000, extent=10.0)
    mission = Mission(tuple(targets), tuple(vehicles), Sensor.LOW_SNR)
    result = plan(mission, time_limit=10.0, seed=0)
    check_plan(mission, result)


def _loaded(pid: int, library: str) -> bool:
    """Whether the process has mapped a shared library whose path names `library`."""
    try:
        with open(f"/proc/{pid}/maps") as maps:
            return library in maps.read()
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_during_a_solve_exits_130_and_writes_nothing(tmp_path):
    """SIGINT while planning: exit 130, a message on stderr, no output folder, no staging."""
    targets, vehicles = _large_mission(1500, extent=1000.0)
    _write_mission(tmp_path, targets, vehicles)
    process = subprocess.Popen(_plan_command(tmp_path, "--time-limit", "60"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait for a sign the program gives, not a guessed delay: OR-Tools is loaded, so the
    # imports are done and the planning has begun.
    while process.poll() is None and not _loaded(process.pid, "ortools"):
        pass
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["targets.csv", "vehicles.csv"]


@pytest.mark.parametrize("sensor", SENSORS, ids=str)
def test_a_turn_near_the_edge_of_the_accepted_range_is_never_written(tmp_path, sensor):
    """A vehicle 10 m from the +1e12 m edge, heading out, with a 100 m turn radius: whatever
    the planner does, it never writes a plan that `verify` would refuse (exit 3 or a plan
    that verifies)."""
    _write_mission(tmp_path, [_target("a", 999999999800.0, 0.0, k=10.0)],
                   [_vehicle(x=999999999990.0, heading=0.0, turn_radius=100.0)])
    done = subprocess.run(_plan_command(tmp_path, "--sensor", str(sensor), "--iterations", "5"),
                          capture_output=True, text=True, timeout=900)
    assert done.returncode in (0, 3), done.stderr
    if done.returncode == 3:
        assert "accepted range" in done.stderr and not (tmp_path / "out").exists()
        return
    check = subprocess.run([sys.executable, "-m", "tourplan", "verify",
                            str(tmp_path / "targets.csv"), str(tmp_path / "out" / "waypoints.csv"),
                            "--vehicles", str(tmp_path / "vehicles.csv"), "--sensor", str(sensor)],
                           capture_output=True, text=True, timeout=900)
    assert check.returncode == 0, check.stderr
