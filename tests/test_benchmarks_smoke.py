"""Smoke runs of every benchmark suite (one small instance, about a second of search), so the
scripts keep working; the real runs are `make bench`."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from benchmarks.__main__ import main
from benchmarks.instances import (
    data_dir,
    euclid_matrix,
    mtsp_references,
    nint_matrix,
    parse_cetsp_csv,
    parse_hehao,
    parse_tsplib,
)
from benchmarks.routing_suites import cetsp_lower_bound, segment_distances
from tourplan.geometry import shortest_through_disks

needs_data = pytest.mark.skipif(not data_dir().is_dir(),
                                reason=f"benchmark data not found at {data_dir()}")


def test_tsplib_parser_reads_exponent_coordinates_and_nint():
    """TSPLIB coordinates in exponent notation are read; nint rounds halves up."""
    text = ("NAME : tiny\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\n"
            "NODE_COORD_SECTION\n1 0.0 0.0\n2 3.00000e+00 4.0\n3 0 2.5\nEOF\n")
    instance = parse_tsplib(text)
    assert instance.name == "tiny"
    np.testing.assert_allclose(instance.points[1], [3.0, 4.0])
    assert nint_matrix(instance.points)[0, 1] == 5.0
    assert nint_matrix(instance.points)[0, 2] == 3.0  # nint(2.5) = 3
    assert euclid_matrix(instance.points)[0, 2] == 2.5


def test_hehao_and_cetsp_parsers_skip_noise_and_keep_the_depot_first():
    """He & Hao files skip blank/EOF lines; CETSP CSVs keep the depot (r = 0) first."""
    hehao = parse_hehao("x EUC_2D 3\n\n1 1 2\n2 3 4\nEOF\n")
    np.testing.assert_allclose(hehao.points, [[1, 2], [3, 4]])
    cetsp = parse_cetsp_csv("x,y,r\n1,1,0\n5,5,2\n")
    assert cetsp.radii is not None and cetsp.radii[0] == 0 and cetsp.radii[1] == 2


def test_segment_distances_measures_to_segments_not_vertices():
    """A centre beside the middle of a long segment is at its perpendicular distance."""
    line = np.array([[0.0, 0.0], [10.0, 0.0]])
    np.testing.assert_allclose(segment_distances(np.array([[5.0, 2.0], [12.0, 0.0]]), line),
                               [2.0, 2.0])


@needs_data
def test_mtsp_references_prefer_lkh3_tours_where_there_is_one():
    """berlin52 m = 3 is judged against LKH-3's 3069.59, not mTSPLib's 3244.37; eil51 m = 2,
    which LKH-3's set lacks, keeps the older value (222.73)."""
    rows = {(e.instance, e.m): e for e in mtsp_references()}
    assert rows["berlin52", 3].value == pytest.approx(3069.586)
    assert "LKH-3" in rows["berlin52", 3].source
    assert rows["eil51", 2].value == pytest.approx(222.73)
    assert rows["eil51", 2].file.startswith("mtsplib/eil51.tsp")


@needs_data
def test_mtsp_references_use_every_lkh3_row():
    """All 56 LKH-3 tours are references, also those the older file has no row for (kroA200
    m = 15, pcb1173 m = 100), read from the same instance's file."""
    rows = {(e.instance, e.m): e for e in mtsp_references()}
    assert sum("LKH-3" in e.source for e in rows.values()) == 56
    assert rows["kroA200", 15].value == pytest.approx(6223.216)
    assert rows["pcb1173", 100].file.startswith("heHao_setI/pcb1173_")


@needs_data
def test_mtsp_bound_pass_joins_the_mtsp_table(tmp_path):
    """`mtspbound` stores eil51 m = 7's bound (2 max d(depot, j) = 112.07, which proves the
    LKH-3 tour optimal) and the report shows it beside an mtsp run of the same row."""
    out = ["--instances", "eil51", "--m", "7", "--out", str(tmp_path)]
    assert main(["mtspbound", *out]) == 0
    assert main(["mtsp", *out, "--time-limit", "1", "--no-reference"]) == 0
    suites = json.loads((tmp_path / "results.json").read_text())["suites"]
    bound = suites["mtspbound"]["rows"][0]
    assert bound["lower_bound"] == pytest.approx(112.071, abs=1e-3)
    assert bound["lower_bound"] <= suites["mtsp"]["rows"][0]["ours"] + 1e-9
    text = (tmp_path / "RESULTS.md").read_text()
    assert "| lower bound | certified gap % |" in text and "certified gap (ours" in text
    assert suites["mtsp"]["summary"]["lkh3_rows"] == 1 and "against LKH-3 (1 rows)" in text


@needs_data
@pytest.mark.parametrize("argv", [
    ["tsp", "--instances", "eil51", "--time-limit", "1"],
    ["mtsp", "--instances", "eil51", "--m", "3", "--time-limit", "1"],
    ["cetsp", "--instances", "concentricCircles1", "--time-limit", "1"],
])
def test_routing_suites_smoke(tmp_path, argv):
    """Each routing suite runs on one small instance and writes json, markdown and a plot."""
    assert main([*argv, "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    suite = results["suites"][argv[0]]
    row = suite["rows"][0]
    assert row["ours"] > 0 and row["reference"] > 0
    assert row["gap_pct"] > -0.01  # only rounding of the printed reference could go below
    assert "time_limit_s" in suite["settings"] and suite["environment"]["versions"]
    assert (tmp_path / "RESULTS.md").read_text().count(row["instance"]) >= 1
    assert (tmp_path / f"{argv[0]}_gaps.png").stat().st_size > 0
    if argv[0] in ("tsp", "cetsp"):  # the certified gap beside the gap to the best known
        assert 0.0 < row["lower_bound"] <= min(row["ours"], row["reference"])
        assert row["certified_gap_pct"] >= row["gap_pct"]
        assert "certified gap %" in (tmp_path / "RESULTS.md").read_text()


def _close_enough_optimum(points: np.ndarray, radii: np.ndarray) -> float:
    """The shortest closed tour from points[0] touching every disk: the shortest tour through
    the disks (an SOCP) for every order, the least of them."""
    best = np.inf
    for order in itertools.permutations(range(1, len(points))):
        turning = shortest_through_disks(points[0], points[list(order)], radii[list(order)],
                                         points[0])
        ring = np.vstack([points[:1], turning, points[:1]])
        best = min(best, float(np.hypot(*np.diff(ring, axis=0).T).sum()))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_cetsp_bound_never_exceeds_the_shortest_touching_tour(seed):
    """1-5 random disks, overlapping or apart, and a depot: the bound is at most the optimum
    found by trying every order."""
    rng = np.random.default_rng(seed)
    n = 1 + seed % 5
    points = rng.uniform(0.0, 20.0, (n + 1, 2))
    radii = np.r_[0.0, rng.uniform(0.1, 6.0 if seed % 2 else 2.0, n)]
    bound = cetsp_lower_bound(points, radii)
    assert 0.0 <= bound <= _close_enough_optimum(points, radii) * (1 + 1e-6)


def test_cetsp_bound_is_the_optimum_for_disks_either_side_of_the_depot():
    """One disk 10 away (r = 1): there and back, 18; one on each side: 9 + 18 + 9 = 36. A
    bubble of overlapping disks around the depot adds nothing: the far disk still gives 18."""
    depot, right, left = [0.0, 0.0], [10.0, 0.0], [-10.0, 0.0]
    assert cetsp_lower_bound(np.array([depot, right]), np.array([0.0, 1.0])) == 18.0
    assert cetsp_lower_bound(np.array([depot, right, left]),
                             np.array([0.0, 1.0, 1.0])) == pytest.approx(36.0)
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    bubble = np.column_stack([np.cos(angles), np.sin(angles)]) * 1.5
    points = np.vstack([depot, bubble, right])
    radii = np.r_[0.0, np.full(12, 1.0), 1.0]
    assert cetsp_lower_bound(points, radii) == pytest.approx(18.0)


def test_a_labelled_run_on_other_instances_gets_its_own_table(tmp_path):
    """cetsp@large (instances cetsp lacks) is a table of its own with its bound columns and
    a summary row; tsp@before (the same instances) stays a before/after table."""
    from benchmarks.report import environment, summary, write_markdown

    def row(name: str, ours: float, bound: float | None) -> dict:
        extra = ({"lower_bound": bound, "certified_gap_pct": 100.0 * (ours / bound - 1.0)}
                 if bound else {})
        return {"instance": name, "size": 5, "vehicles": 1, "reference": 10.0, "ours": ours,
                "gap_pct": 10.0 * (ours - 10.0), "wall_s": 1.0, **extra}

    runs = {"cetsp": [row("small", 10.0, 8.0)], "cetsp@large": [row("huge", 11.0, 5.0)],
            "tsp": [row("t", 10.0, 9.0)], "tsp@before": [row("t", 12.0, None)]}
    env = environment()
    suites = {key: {"environment": env, "settings": {"time_limit_s": 1.0}, "rows": rows,
                    "summary": summary(key, rows)} for key, rows in runs.items()}
    path = tmp_path / "RESULTS.md"
    write_markdown({"suites": suites}, path)
    text = path.read_text()
    assert "### `large`: 1 more row at 1 s" in text and "| huge | 5 | 1 |" in text
    assert "| c. Close-enough TSP, `cetsp@large` |" in text
    assert "certified gap (ours / lower bound - 1): mean 120.00 %" in text
    assert "### Before/after: `before` vs. now" in text and "`tsp@before`" not in text


def test_control_suite_smoke():
    """Planner vs. baseline on one mission with a tiny baseline budget: a row with both."""
    from benchmarks.control_suite import random_mission, run_control

    assert random_mission(3, seed=1) == random_mission(3, seed=1)
    rows, settings = run_control(count=1, time_limit=0.5, seed=0, report=lambda _: None,
                                 starts=1, nodes=8, max_iterations=20, solve_time_limit=5)
    if settings.get("skipped"):
        pytest.skip(settings["skipped"])
    assert rows[0]["planner_verified"] and rows[0]["planner_tf"] > 0
    assert "baseline_wall_s" in rows[0]


def test_scaling_suite_smoke():
    """One small size in a child process: times, peak memory and a verified plan."""
    from benchmarks.scaling_suite import run_scaling

    rows, _ = run_scaling(sizes=[(20, 2)], time_limit=0.5, seed=0, report=lambda _: None)
    assert rows[0]["status"] == "verified", rows[0]["status"]
    assert rows[0]["peak_rss_mb"] > 0 and rows[0]["verify_s"] > 0


def test_results_markdown_keeps_other_tools_sections(tmp_path):
    """Regenerating RESULTS.md keeps sections other tools keep between start/end marks."""
    from benchmarks.report import write_markdown

    path = tmp_path / "RESULTS.md"
    block = "<!-- other:start -->\n## Other\nnumbers\n<!-- other:end -->"
    path.write_text(f"old text\n{block}\n")
    write_markdown({"suites": {}}, path)
    text = path.read_text()
    assert block in text and "old text" not in text and text.startswith("# tourplan")


def test_first_run_suite_smoke():
    """One cold run (a new, empty numba cache: everything compiles) and one warm run on the
    cache it filled, each its own process: both plans verified, compile time reported."""
    from benchmarks.first_run import run_first_run

    rows, settings = run_first_run(["uniform:6:1"], time_limit=0.2, pairs=1,
                                   report=lambda _: None)
    row = rows[0]
    assert "error" not in row, row
    assert row["all_verified"] and len(row["cold_tf"]) == len(row["warm_tf"]) == 1
    assert row["cold_kernels_s"][0] > 0 and row["warm_kernels_s"][0] > 0
    assert "NUMBA_CACHE_DIR" in settings["runs"]


def test_verify_suite_smoke():
    """Verify alone on one small size, sparse (forced past its dense threshold by the size)
    and dense, each in its own process: times, peak memory and the same verdicts."""
    from benchmarks.verify_scaling import run_verify_scaling

    rows, settings = run_verify_scaling(sizes=[(1500, 2)], dense=True, report=lambda _: None)
    sparse = [r for r in rows if r["method"] == "sparse"]
    dense = [r for r in rows if r["method"] == "dense"]
    assert sparse and dense
    for a, b in zip(sparse, dense, strict=True):
        assert a["verify_s"] > 0 and a["peak_rss_mb"] > 0
        assert a["satisfied"] == b["satisfied"]


def test_corollary_mission_is_the_closed_tour_mtsp_at_the_asked_pass_radius():
    """Targets at every node but the depot; every vehicle starts and ends at the depot; the
    pass radius is the asked fraction of the mean nearest-neighbour spacing."""
    from scipy.spatial import cKDTree

    from benchmarks.corollary_suite import corollary_mission
    from tourplan.geometry.disks import pass_radii

    points = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 20.0], [30.0, 30.0]])
    mission = corollary_mission(points, 2, 0.01, "square")
    assert len(mission.targets) == 3 and len(mission.vehicles) == 2
    assert all(v.start == v.end == (0.0, 0.0) for v in mission.vehicles)
    spacing = cKDTree(points[1:]).query(points[1:], k=2)[0][:, 1].mean()
    np.testing.assert_allclose(pass_radii(mission), 0.01 * spacing, rtol=1e-9)


@needs_data
def test_corollary_suite_smoke(tmp_path):
    """One mission, one rung, a tiny iteration budget: a verified row with its reference (the
    LKH-3 tour) and its lower bound below t_f, and a section in RESULTS.md."""
    argv = ["corollary", "--instances", "eil51:3", "--ratios", "0.01", "--iterations", "3",
            "--out", str(tmp_path)]
    assert main(argv) == 0
    suite = json.loads((tmp_path / "results.json").read_text())["suites"]["corollary"]
    row = suite["rows"][0]
    assert row["verified"] and row["reference"] == pytest.approx(159.572)
    assert 0 < row["lower_bound"] <= row["tf"]
    assert suite["settings"]["iterations"] == 3
    assert "Corollary 1 as a limit" in (tmp_path / "RESULTS.md").read_text()
