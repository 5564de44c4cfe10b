"""Suites a, b, c (and f inside a and b): TSPLIB, min-max mTSP, close-enough TSP.

Each runs tourplan's routing layer (`tourplan.routing.solve_routing`) on the instance's own
distance convention and, for a and b, the plain OR-Tools recipe with the same time limit on
the same machine in the same run. CETSP uses the geometric layer: routing on close-enough
costs, then `tourplan.geometry.shortest_through_disks` for the order, coverage checked
geometrically. Suites a and c also report a Held-Karp lower bound
(`tourplan.bounds.trees.held_karp_bound`) and the certified gap ours / bound - 1 beside the gap
to the best-known value.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import io
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np

from tourplan import routing as current_routing
from tourplan.bounds.trees import held_karp_bound
from tourplan.geometry import shortest_through_disks

from .instances import (
    BestKnown,
    Instance,
    cetsp_instance,
    euclid_matrix,
    mtsp_instance,
    mtsp_references,
    nint_matrix,
    read_best_known,
    tsp_instance,
)
from .mtsp_bound import min_max_lower_bound
from .reference import ortools_routes

__all__ = ["TSP_DEFAULT", "MTSP_DEFAULT", "CETSP_DEFAULT", "CETSP_LARGE", "routing_module",
           "warm_up", "run_tsp", "run_mtsp", "run_mtsp_bounds", "run_cetsp", "segment_distances",
           "cetsp_lower_bound"]

Report = Callable[[str], None]

_PREFIXES_EACH = 32  # CETSP bound: prefixes of _spread_order of every size up to this, then
_PREFIXES_SPREAD = 16  # this many sizes spaced geometrically up to the whole order

TSP_DEFAULT = ["eil51", "berlin52", "st70", "eil76", "pr76", "rat99", "kroA100", "kroB100",
               "kroC100", "kroD100", "kroE100", "rd100", "eil101", "lin105", "ch130", "ch150",
               "kroA150", "kroB150", "rat195", "kroA200", "kroB200", "a280", "lin318", "rd400",
               "pcb442", "d493"]
MTSP_DEFAULT = ["eil51", "berlin52", "eil76", "rat99", "mtsp51", "mtsp100", "rand100",
                "mtsp150", "gtsp150", "kroA200"]
CETSP_DEFAULT = ["bubbles1", "bubbles2", "bubbles3", "bubbles4", "bubbles5", "chaoSingleDep",
                 "concentricCircles1", "concentricCircles2", "concentricCircles3",
                 "concentricCircles4", "concentricCircles5", "rotatingDiamonds1",
                 "rotatingDiamonds2", "rotatingDiamonds3", "team1_100", "team1_100rdmRad",
                 "team2_200", "kroD100_or2", "kroD100_or10", "kroD100_or30", "kroD100rdmRad",
                 "rat195_or2", "rat195_or10", "rat195_or30", "rat195rdmRad"]
# Every instance with a best-known value and 492-1,000 disks (`--instances large`).
CETSP_LARGE = ["d493_or2", "d493_or10", "d493_or30", "d493rdmRad", "bubbles8", "bubbles9",
               "team5_499", "team5_499rdmRad", "team6_500", "team6_500rdmRad",
               "rotatingDiamonds5", "dsj1000_or2", "dsj1000_or10", "dsj1000_or30",
               "dsj1000rdmRad", "bonus1000", "bonus1000rdmRad"]


def routing_module(commit: str | None) -> ModuleType:
    """tourplan.routing as it is now, or as it was at a git commit (for before/after rows).

    The commit's whole `tourplan/` is extracted to a temporary folder and imported under a
    package name of its own, so a one-file `routing.py` and the `routing/` package load alike
    (with their own relative imports) beside the current tourplan."""
    if commit is None:
        return current_routing
    repo = Path(__file__).resolve().parents[1]
    sha = subprocess.run(["git", "rev-parse", "--short", commit], cwd=repo, check=True,
                         capture_output=True, text=True).stdout.strip()
    name = f"tourplan_{sha}"
    if f"{name}.routing" in sys.modules:
        return sys.modules[f"{name}.routing"]
    archive = subprocess.run(["git", "archive", "--format=tar", sha, "tourplan"], cwd=repo,
                             check=True, capture_output=True).stdout
    folder = Path(tempfile.mkdtemp(prefix="tourplan-routing-"))
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    package = folder / "tourplan"
    spec = importlib.util.spec_from_file_location(name, package / "__init__.py",
                                                  submodule_search_locations=[str(package)])
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[name] = module
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return importlib.import_module(f"{name}.routing")


def _stop(module: ModuleType, *, seconds: float | None = None,
          iterations: int | None = None) -> object:
    """A Stop of the routing module's own tourplan (its sibling module `stop`)."""
    package = module.__name__.rpartition(".")[0]
    return importlib.import_module(f"{package}.stop").Stop(seconds=seconds, iterations=iterations)


def _takes_stop(function: Callable) -> bool:
    """Whether a routing entry point has the Stop API (else time_limit / iterations)."""
    return "stop" in inspect.signature(function).parameters


def _solve(module: ModuleType, problem: object, *, seconds: float | None = None,
           iterations: int | None = None, seed: int = 0) -> object:
    """`solve_routing` of either API on one budget."""
    if _takes_stop(module.solve_routing):
        return module.solve_routing(problem, stop=_stop(module, seconds=seconds,
                                                        iterations=iterations), seed=seed)
    budget = {"iterations": iterations} if iterations is not None else {}
    if seconds is not None:
        budget["time_limit"] = seconds
    return module.solve_routing(problem, seed=seed, **budget)


def _as_dict(stats: object) -> dict:
    """Statistics as a dict: typed ones by their to_dict(), older ones as they were."""
    return stats.to_dict() if hasattr(stats, "to_dict") else dict(stats)  # type: ignore[call-overload]


def warm_up(module: ModuleType) -> None:
    """Compile the routing search once (numba caches it) so no timed run pays for that."""
    points = np.random.default_rng(0).uniform(0, 100, (15, 2))
    distances = np.hypot(*(points[:, None] - points[None]).transpose(2, 0, 1))
    for m in (1, 2):
        problem = module.RoutingProblem(distances, tuple(range(1, 15)), (0,) * m, (0,) * m,
                                        (1.0,) * m)
        _solve(module, problem, iterations=5)


def _gap(value: float, reference: float) -> float:
    return 100.0 * (value - reference) / reference


def _bound_columns(ours: float, lower_bound: Callable[..., float], *arguments: np.ndarray
                   ) -> dict:
    """lower_bound(*arguments), a bound on every tour of the instance; the certified gap
    ours / bound - 1 (%, none for a zero bound) and the seconds the bound took."""
    began = time.perf_counter()
    bound = lower_bound(*arguments)
    return {"lower_bound": bound,
            "certified_gap_pct": _gap(ours, bound) if bound > 0.0 else None,
            "bound_s": time.perf_counter() - began}


def _route_lengths(distances: np.ndarray, orders: list[list[int]], depot: int = 0
                   ) -> np.ndarray:
    lengths = []
    for order in orders:
        path = [depot, *order, depot]
        lengths.append(float(distances[path[:-1], path[1:]].sum()))
    return np.array(lengths)


def _check_partition(orders: list[list[int]], n: int) -> None:
    visited = sorted(int(x) for order in orders for x in order)
    if visited != list(range(1, n)):
        raise AssertionError("routes do not visit every node exactly once")


def _ours(module: ModuleType, distances: np.ndarray, m: int, time_limit: float,
          seed: int) -> tuple[list[list[int]], float, dict]:
    problem = module.RoutingProblem(distances, tuple(range(1, len(distances))), (0,) * m,
                                    (0,) * m, (1.0,) * m)
    routes = _solve(module, problem, seconds=time_limit, seed=seed)
    orders = [list(o) for o in routes.orders]
    stats = _as_dict(routes.stats)
    return orders, float(stats.get("wall_s", np.nan)), stats


def _start_makespan(stats: dict) -> float | None:
    """The makespan of the search's first solution (older modules: of the OR-Tools phase)."""
    return stats.get("start_makespan", stats.get("ortools_makespan"))


def _pick(entries: list, names: list[str] | None, key: Callable) -> list:
    if not names:
        return entries
    wanted = {n.lower() for n in names}
    return [e for e in entries if key(e).lower() in wanted]


def run_tsp(*, instances: list[str] | None, time_limit: float, seed: int, reference: bool,
            commit: str | None, report: Report) -> tuple[list[dict], dict]:
    """TSPLIB on nint distances: one closed tour from node 1; gap to the proven optimum."""
    module = routing_module(commit)
    warm_up(module)
    entries = _pick(read_best_known("tsplib"), instances or TSP_DEFAULT, lambda e: e.instance)
    rows = []
    for number, entry in enumerate(entries, 1):
        instance = tsp_instance(entry.instance)
        distances = nint_matrix(instance.points)
        orders, wall, stats = _ours(module, distances, 1, time_limit, seed)
        _check_partition(orders, len(distances))
        ours = float(_route_lengths(distances, orders).sum())
        row = {"instance": entry.instance, "size": len(distances), "vehicles": 1,
               "reference": entry.value, "reference_source": entry.source,
               "reference_status": entry.status, "ours": ours,
               "gap_pct": _gap(ours, entry.value), "wall_s": wall,
               "ortools_phase": _start_makespan(stats),
               **_bound_columns(ours, held_karp_bound, distances)}
        if reference:
            plain, plain_wall = ortools_routes(distances.astype(np.int64), 1,
                                               time_limit=time_limit)
            value = float(_route_lengths(distances, plain).sum())
            row.update(ortools=value, ortools_gap_pct=_gap(value, entry.value),
                       ortools_wall_s=plain_wall)
        rows.append(row)
        report(f"tsp {number}/{len(entries)} {entry.instance}: {ours:.0f} "
               f"({row['gap_pct']:+.2f} %, certified {row['certified_gap_pct']:.2f} %) in "
               f"{wall:.1f} s"
               + (f"; plain OR-Tools {row['ortools']:.0f} ({row['ortools_gap_pct']:+.2f} %)"
                  if reference else ""))
    settings = {"time_limit_s": time_limit, "seed": seed, "distances": "TSPLIB nint",
                "start": "node 1 (closed tour)", "routing": commit or "current",
                "lower_bound": "Held-Karp 1-tree bound of the nint matrix (Lagrangian, up to "
                               "1,000 subgradient steps; tourplan.bounds.trees.held_karp_bound)"}
    return rows, settings


def run_mtsp(*, instances: list[str] | None, ms: list[int] | None, time_limit: float,
             seed: int, reference: bool, commit: str | None, max_nodes: int,
             report: Report) -> tuple[list[dict], dict]:
    """Min-max mTSP: m closed tours from the first node, real-valued distances; gap of the
    longest tour to the best-known value (LKH-3's tour where there is one, see
    `mtsp_references`)."""
    module = routing_module(commit)
    warm_up(module)
    entries = _mtsp_entries(instances, ms, max_nodes)
    rows = []
    for number, (entry, instance) in enumerate(entries, 1):
        distances = euclid_matrix(instance.points)
        orders, wall, stats = _ours(module, distances, entry.m, time_limit, seed)
        _check_partition(orders, len(distances))
        ours = float(_route_lengths(distances, orders).max())
        row = {"instance": entry.instance, "size": len(distances), "vehicles": entry.m,
               "reference": entry.value, "reference_source": entry.source,
               "reference_status": entry.status, "ours": ours,
               "gap_pct": _gap(ours, entry.value), "wall_s": wall,
               "ortools_phase": _start_makespan(stats)}
        if reference:
            scaled = np.rint(distances * 1000).astype(np.int64)
            plain, plain_wall = ortools_routes(scaled, entry.m, time_limit=time_limit)
            value = float(_route_lengths(distances, plain).max())
            row.update(ortools=value, ortools_gap_pct=_gap(value, entry.value),
                       ortools_wall_s=plain_wall)
        rows.append(row)
        report(f"mtsp {number}/{len(entries)} {entry.instance} m={entry.m}: {ours:.2f} "
               f"({row['gap_pct']:+.2f} %) in {wall:.1f} s"
               + (f"; plain OR-Tools {row['ortools']:.2f} ({row['ortools_gap_pct']:+.2f} %)"
                  if reference else ""))
    settings = {"time_limit_s": time_limit, "seed": seed,
                "distances": "real-valued Euclidean", "depot": "first node",
                "objective": "longest closed tour", "routing": commit or "current",
                "reference": "mtsp/lkh3/best_known.csv (LKH-3 tours) where it has the "
                             "instance and m, else mtsp/best_known.csv",
                "plain_ortools_costs": "distances x 1000, rounded; objective recomputed in "
                                       "floating point"}
    return rows, settings


def _mtsp_entries(instances: list[str] | None, ms: list[int] | None,
                  max_nodes: int) -> list[tuple[BestKnown, Instance]]:
    """The min-max rows to run (the default set, or `instances`; only the `ms` vehicle counts
    when given) with their instances, those of more than `max_nodes` nodes left out."""
    entries = _pick(mtsp_references(), instances or MTSP_DEFAULT, lambda e: e.instance)
    chosen = [(e, mtsp_instance(e)) for e in entries if not ms or e.m in ms]
    return [(e, i) for e, i in chosen if len(i.points) <= max_nodes]


def run_mtsp_bounds(*, instances: list[str] | None, ms: list[int] | None, max_nodes: int,
                    iterations: int, report: Report) -> tuple[list[dict], dict]:
    """The certified lower bound (`mtsp_bound.min_max_lower_bound`) of every min-max row that
    `run_mtsp` would run: a deterministic function of the instance and m, stored apart so the
    report joins it to any mtsp run by (instance, m)."""
    entries = _mtsp_entries(instances, ms, max_nodes)
    rows = []
    for number, (entry, instance) in enumerate(entries, 1):
        began = time.perf_counter()
        bound = min_max_lower_bound(euclid_matrix(instance.points), entry.m,
                                    iterations=iterations)
        wall = time.perf_counter() - began
        rows.append({"instance": entry.instance, "size": len(instance.points),
                     "vehicles": entry.m, **bound, "reference": entry.value,
                     "reference_over_bound_pct": _gap(entry.value, bound["lower_bound"]),
                     "wall_s": wall})
        report(f"mtspbound {number}/{len(entries)} {entry.instance} m={entry.m}: "
               f"{bound['lower_bound']:.2f} (reach {bound['reach']:.2f}, Held-Karp/m "
               f"{bound['held_karp_m']:.2f}; reference {rows[-1]['reference_over_bound_pct']:.2f}"
               f" % above) in {wall:.1f} s")
    settings = {"bound": "max(2 max_j d(depot, j), Held-Karp bound with m depot copies / m)",
                "held_karp_iterations": iterations, "distances": "real-valued Euclidean",
                "depot": "first node"}
    return rows, settings


def segment_distances(centres: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each centre to the nearest point of the polyline (segments included)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    best = np.full(len(centres), np.inf)
    for start in range(0, len(centres), 256):
        c = centres[start:start + 256, None, :]
        t = np.clip(((c - a) * ab).sum(axis=2) / length2, 0.0, 1.0)
        nearest = a + t[..., None] * ab
        best[start:start + 256] = np.hypot(*(c - nearest).transpose(2, 0, 1)).min(axis=1)
    return best


def _disk_gaps(points: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """g_ij = max(0, |c_i - c_j| - r_i - r_j): the least distance between two disks."""
    return np.maximum(euclid_matrix(points) - radii[:, None] - radii[None, :], 0.0)


def cetsp_lower_bound(points: np.ndarray, radii: np.ndarray) -> float:
    """A lower bound on every closed tour through points[0] (the depot, r = 0) that touches
    every disk (points[i], radii[i]): the largest Held-Karp bound of the gap matrix g
    (`_disk_gaps`) over all the nodes and over prefixes of `_spread_order`.

    Proof, for any set S of the nodes with the depot: let x_i be the first point of the tour
    in disk i (x_0 the depot) and order S by when the tour reaches x_i. The tour runs through
    those x_i in that order and back, so it is at least as long as that closed polygon (a
    straight segment is the shortest path between its ends), and each side |x_i - x_j| >=
    |c_i - c_j| - r_i - r_j and >= 0, that is >= g_ij. So the tour is at least the g-cost of
    a Hamiltonian cycle of S, hence at least the Held-Karp bound of g on S (valid for any
    symmetric weights: g need not satisfy the triangle inequality). Where disks overlap, g is
    0 between them and the bound on all nodes is weak (0 if the zero gaps form a cycle), so
    a few disks far apart, whose gaps are large, often bound the tour better."""
    gaps = _disk_gaps(points, radii)
    order = _spread_order(gaps)
    sizes = set(range(2, min(len(order), _PREFIXES_EACH) + 1))
    if len(order) > _PREFIXES_EACH:
        sizes |= set(np.geomspace(_PREFIXES_EACH, len(order), _PREFIXES_SPREAD).astype(int))
    prefixes = (held_karp_bound(gaps[np.ix_(order[:k], order[:k])]) for k in sorted(sizes))
    return max(held_karp_bound(gaps), *prefixes)


def _spread_order(gaps: np.ndarray) -> np.ndarray:
    """The depot, then repeatedly the node of largest least gap to those taken, while that gap
    is positive (farthest-first traversal: every prefix is pairwise disjoint and spread)."""
    taken = [0]
    least = gaps[0].copy()
    least[0] = -1.0
    while len(taken) < len(gaps):
        node = int(np.argmax(least))
        if least[node] <= 0.0:
            break
        taken.append(node)
        least = np.minimum(least, gaps[node])
        least[taken] = -1.0
    return np.array(taken)


def run_cetsp(*, instances: list[str] | None, time_limit: float, seed: int,
              commit: str | None, report: Report) -> tuple[list[dict], dict]:
    """Close-enough TSP on the geometric layer (`solve_close_enough`; for older routing
    modules: one routing on close-enough costs, then the SOCP for that order); every disk
    must be touched by the closed polyline (checked here, on segments). instances: names,
    or ["large"] for CETSP_LARGE; by default CETSP_DEFAULT."""
    module = routing_module(commit)
    warm_up(module)
    names = CETSP_LARGE if instances == ["large"] else instances or CETSP_DEFAULT
    entries = _pick(read_best_known("cetsp"), names, lambda e: e.instance)
    rows = []
    for number, entry in enumerate(entries, 1):
        instance = cetsp_instance(entry.instance)
        points, radii = instance.points, instance.radii
        assert radii is not None
        depot = points[0]
        began = time.perf_counter()
        if hasattr(module, "solve_close_enough"):
            budget = ({"stop": _stop(module, seconds=time_limit)}
                      if _takes_stop(module.solve_close_enough) else {"time_limit": time_limit})
            tour = module.solve_close_enough(points[1:], radii[1:], depot, seed=seed, **budget)
            turning, stats = tour.points, _as_dict(tour.stats)
        else:  # routing layers from before solve_close_enough: one routing, one SOCP
            orders, _, stats = _ours(module, _disk_gaps(points, radii), 1, time_limit, seed)
            _check_partition(orders, len(points))
            order = np.asarray(orders[0])
            turning = shortest_through_disks(depot, points[order], radii[order], depot)
        wall = time.perf_counter() - began
        polyline = np.vstack([depot, turning, depot])
        ours = float(np.hypot(*np.diff(polyline, axis=0).T).sum())
        miss = segment_distances(points[1:], polyline) - radii[1:]
        # Relative to the radius; a zero radius (a point to visit) relative to 1e-6 x extent.
        extent = float(np.ptp(points, axis=0).max())
        worst = float((miss / np.maximum(radii[1:], 1e-6 * extent)).max())
        if worst > 1e-6:
            report(f"cetsp {entry.instance}: NOT COVERED, a disk is missed by {worst:.3g} r")
        row = {"instance": entry.instance, "size": len(points) - 1, "vehicles": 1,
               "reference": entry.value, "reference_source": entry.source,
               "reference_status": entry.status, "ours": ours,
               "gap_pct": _gap(ours, entry.value), "wall_s": wall,
               "max_coverage_excess_rel": max(worst, 0.0), "covered": worst <= 1e-6,
               "passes": len(stats.get("lengths", [0])) - 1,
               **_bound_columns(ours, cetsp_lower_bound, points, radii)}
        rows.append(row)
        certified = row["certified_gap_pct"]
        report(f"cetsp {number}/{len(entries)} {entry.instance}: {ours:.3f} "
               f"({row['gap_pct']:+.2f} %, certified "
               + (f"{certified:.2f} %" if certified is not None else "none: bound 0")
               + f") in {row['wall_s']:.1f} s")
    settings = {"time_limit_s": time_limit, "seed": seed, "layer": "geometric: "
                "tourplan.routing.solve_close_enough (routing on close-enough costs, then "
                "SOCP turning points and re-ordering through them, alternately)",
                "depot": "start and end of the tour", "routing": commit or "current",
                "coverage": "every disk touched by the closed polyline within 1e-6 r "
                            "(r = 0: within 1e-12 x extent)",
                "lower_bound": "the largest Held-Karp 1-tree bound of the gap matrix max(0, "
                               "d_ij - r_i - r_j) over all nodes and over subsets of disjoint "
                               "disks far apart (farthest-first prefixes, depot included; up "
                               "to 1,000 subgradient steps each; "
                               "benchmarks.routing_suites.cetsp_lower_bound)"}
    return rows, settings
