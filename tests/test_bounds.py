"""The certified lower bound on the mission time (issue 14): valid, tight where it can be."""

from __future__ import annotations

import itertools
import os
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks.instances import data_dir, nint_matrix, read_best_known, tsp_instance
from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.bounds import LowerBound, lower_bound
from tourplan.bounds.trees import PathGraph, PolyakSteps, held_karp_bound, spanning_tree
from tourplan.errors import InfeasibleError
from tourplan.planner import plan
from tourplan.sensing import segment_integrals
from tourplan.stop import Stop
from tourplan.verification import path_length

SOAK = bool(os.environ.get("TOURPLAN_SOAK"))
PROPERTY = settings(max_examples=3000 if SOAK else 100, deadline=None, derandomize=not SOAK,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def missions(draw: st.DrawFn) -> Mission:
    """1-8 targets, spread or clustered; 1-3 vehicles: mixed speeds, headings, ends, turn radii."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    extent = 10 ** rng.uniform(0.5, 2.5)
    spread = extent * (0.05 if draw(st.booleans()) else 1.0)
    centre = rng.uniform(-extent, extent, 2)
    targets = tuple(
        Target(f"t{i}", *(centre + rng.uniform(-spread, spread, 2)),
               k=extent * 10 ** rng.uniform(-2.0, -0.5), info=10 ** rng.uniform(-1, 1))
        for i in range(draw(st.integers(1, 8))))
    vehicles = tuple(
        Vehicle(f"v{j}", *rng.uniform(-extent, extent, 2), speed=10 ** rng.uniform(-0.5, 1),
                bandwidth=10 ** rng.uniform(-0.5, 0.5),
                heading=rng.uniform(-np.pi, np.pi) if draw(st.booleans()) else None,
                turn_radius=extent * 0.05 if draw(st.booleans()) else 0.0,
                end=tuple(rng.uniform(-extent, extent, 2)) if draw(st.booleans()) else None)
        for j in range(draw(st.integers(1, 3))))
    if draw(st.booleans()):  # a fleet alike in start, end and speed (trees.py's every-vehicle-used)
        first = vehicles[0]
        vehicles = tuple(replace(v, x=first.x, y=first.y, speed=first.speed, end=first.end)
                         for v in vehicles)
    return Mission(targets, vehicles, draw(st.sampled_from(list(Sensor))))


@PROPERTY
@given(mission=missions())
def test_bound_never_exceeds_a_verified_plan(mission):
    """Random small missions: the lower bound is at most the verified t_f of a plan."""
    bound = lower_bound(mission)
    assert bound.seconds >= 0.0
    try:
        result = plan(mission, iterations=20)
    except InfeasibleError:
        return
    assert result.verification.ok
    assert bound.seconds <= result.mission_time


def _head_on_optimum(mission: Mission) -> float:
    """One vehicle, one target straight ahead: fly at it and stop at the radius a where
    gain int_a^D f = I (the head-on integral, by sensing.segment_integrals), by bisection."""
    (target,), (vehicle,) = mission.targets, mission.vehicles
    distance = float(np.hypot(target.x - vehicle.x, target.y - vehicle.y))

    def collected(a: float) -> float:
        along = segment_integrals(mission.sensor, [(a, 0.0)], [(distance, 0.0)],
                                  np.zeros((1, 2)), [target.k])[0, 0]
        return vehicle.gain * along

    low, high = 0.0, distance
    for _ in range(100):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if collected(middle) >= target.info else (low, middle)
    return (distance - low) / vehicle.speed


@pytest.mark.parametrize("sensor", list(Sensor))
@pytest.mark.parametrize("info", [0.1, 1.0, 8.0])
def test_one_target_ahead_matches_the_closed_form(sensor, info):
    """One target straight ahead, free end: the bound is within 20 % of the optimum, below it."""
    mission = Mission((Target("a", 300.0, 40.0, k=3.0, info=info),),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.5),), sensor)
    optimum = _head_on_optimum(mission)
    bound = lower_bound(mission)
    assert 0.8 * optimum <= bound.seconds <= optimum
    if sensor is Sensor.LOW_SNR:  # the textbook form w k^4/(3V) (1/a^3 - 1/D^3) = I
        gain, distance = 1.5 / 2.0, np.hypot(300.0, 40.0)
        a = (1.0 / distance**3 + 3.0 * info / (gain * 3.0**4)) ** (-1 / 3)
        np.testing.assert_allclose(optimum, (distance - a) / 2.0, rtol=1e-9)


def _poorly_visible(seed: int) -> Mission:
    """30 isolated targets of pass radius under 1 m, some 150 m apart; two vehicles."""
    rng = np.random.default_rng(seed)
    targets = tuple(Target(f"t{i}", *rng.uniform(0.0, 1000.0, 2), k=1.0, info=0.5)
                    for i in range(30))
    vehicles = (Vehicle("a", 0.0, 0.0, speed=10.0, bandwidth=1.0),
                Vehicle("b", 0.0, 0.0, speed=10.0, bandwidth=1.0))
    return Mission(targets, vehicles)


@pytest.mark.parametrize(("seed", "fraction", "block"), [(3, 0.92, "held-karp"),
                                                         (5, 0.915, "split")])
def test_corollary_one_regime_is_close_to_the_plan(seed, fraction, block):
    """Isolated, poorly visible targets (Corollary 1): the bound reaches 0.92 (0.915) x t_f
    (0.927 and 0.921 measured; 0.907 and 0.878 before both vehicles' paths were counted,
    0.890 on seed 5 before the split block took 19 targets)."""
    mission = _poorly_visible(seed)
    bound = lower_bound(mission)
    result = plan(mission, iterations=50)
    assert bound.block == block
    assert fraction * result.mission_time <= bound.seconds <= result.mission_time


def test_fixed_end_alone_bounds_by_the_straight_flight():
    """A vehicle that must end 100 m away at 4 m/s needs at least 25 s, targets or not."""
    mission = Mission((Target("a", 0.0, 0.0, k=1.0, info=1e-6),),
                      (Vehicle("v", 0.0, 0.0, speed=4.0, bandwidth=1.0, end=(100.0, 0.0)),))
    bound = lower_bound(mission)
    assert 25.0 * 0.999 <= bound.seconds <= 25.0


def test_same_mission_gives_the_same_bound_and_a_plain_dict():
    """With an iteration budget the bound is deterministic; to_dict is JSON-ready."""
    mission = _poorly_visible(3)
    first = lower_bound(mission, stop=Stop(iterations=40))
    second = lower_bound(mission, stop=Stop(iterations=40))
    assert first == second and isinstance(first, LowerBound)
    record = first.to_dict()
    assert set(record) == {"seconds", "block", "details"}
    assert record["seconds"] == first.seconds and record["details"]["iterations"] <= 40


def test_more_held_karp_steps_never_lower_the_bound():
    """Every Held-Karp iterate is valid and the best is kept: a larger budget cannot hurt."""
    mission = _poorly_visible(5)
    values = [lower_bound(mission, stop=Stop(iterations=n)).seconds for n in (1, 20, 200)]
    assert values == sorted(values) and values[-1] > values[0]


def test_large_missions_use_no_dense_matrix():
    """Above DENSE_MAX targets only the sparse blocks run, and they still bound from below."""
    rng = np.random.default_rng(1)
    targets = tuple(Target(f"t{i}", *rng.uniform(0.0, 20000.0, 2), k=1.0, info=1.0)
                    for i in range(3500))
    mission = Mission(targets, (Vehicle("v", 0.0, 0.0, speed=10.0, bandwidth=1.0),))
    bound = lower_bound(mission)
    assert bound.block in {"reach", "neighbours"} and bound.details["iterations"] == 0
    # A path through every centre satisfies every target (low-snr: infinite information), so
    # a strip-by-strip path bounds t_f* from above; the neighbour bound is about 0.6 sqrt(n A)
    # for uniform points: ask for half of that.
    strip = np.floor(mission.positions[:, 1] / 1000.0)
    x = np.where(strip % 2 == 0, mission.positions[:, 0], -mission.positions[:, 0])
    order = np.lexsort((x, strip))
    tour = np.vstack([[(0.0, 0.0)], mission.positions[order]])
    assert 0.3 * np.sqrt(3500 * 20000.0**2) / 10.0 <= bound.seconds <= path_length(tour) / 10.0


@pytest.mark.parametrize("sensor", list(Sensor))
def test_a_vehicle_on_its_only_target_has_a_zero_bound_found_at_once(sensor):
    """Circling arbitrarily tightly on the target collects without bound, so nothing above 0
    can be refuted: the bound is 0 (it once bisected towards 0 without end)."""
    mission = Mission((Target("a", 0.0, 0.0, k=1.0, info=1.0),),
                      (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),), sensor)
    assert lower_bound(mission).seconds == 0.0


def _shortest_cycle(weights: np.ndarray) -> float:
    """The least Hamiltonian cycle by trying every order of nodes 1..n-1 after node 0."""
    n = len(weights)
    return min(float(weights[[0, *order], [*order, 0]].sum())
               for order in itertools.permutations(range(1, n)))


@PROPERTY
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 8), metric=st.booleans())
def test_held_karp_bound_never_exceeds_the_shortest_cycle(seed, n, metric):
    """Random symmetric weights (Euclidean, or arbitrary with ties and zeros, no triangle
    inequality): the bound is at most the brute-force optimum and at least the MST."""
    rng = np.random.default_rng(seed)
    if metric:
        points = rng.uniform(0.0, 100.0, (n, 2))
        weights = np.hypot(*(points[:, None] - points[None]).transpose(2, 0, 1))
    else:
        weights = np.maximum(0.0, rng.integers(-3, 10, (n, n)).astype(float))
        weights = np.triu(weights, 1) + np.triu(weights, 1).T
    bound = held_karp_bound(weights)
    tree = spanning_tree(weights, np.zeros(n))[0]
    assert tree - 1e-9 <= bound <= _shortest_cycle(weights) * (1 + 1e-12) + 1e-12


def test_held_karp_bound_is_the_optimum_on_a_convex_polygon():
    """Points on a circle: the polygon is optimal and a 1-tree reaches it (0.01 %)."""
    angles = np.sort(np.random.default_rng(2).uniform(0.0, 2 * np.pi, 40))
    points = np.column_stack([np.cos(angles), np.sin(angles)]) * 50.0
    weights = np.hypot(*(points[:, None] - points[None]).transpose(2, 0, 1))
    polygon = float(np.hypot(*np.diff(np.vstack([points, points[:1]]), axis=0).T).sum())
    assert polygon * (1 - 1e-4) <= held_karp_bound(weights) <= polygon * (1 + 1e-12)


@pytest.mark.skipif(not data_dir().is_dir(), reason=f"benchmark data not found at {data_dir()}")
@pytest.mark.parametrize("name", ["eil51", "kroA100", "pcb442"])
def test_held_karp_bound_is_within_two_percent_of_the_tsplib_optimum(name):
    """TSPLIB nint matrices: below the proven optimum and within 2 % of it (Held-Karp's
    published values: 422.5 for eil51, 20936.5 for kroA100, 1.6 % below)."""
    optimum = {e.instance: e.value for e in read_best_known("tsplib")}[name]
    bound = held_karp_bound(nint_matrix(tsp_instance(name).points))
    assert 0.98 * optimum <= bound <= optimum


def test_one_vehicle_must_take_two_of_three_far_targets():
    """Three point-like targets 100 m out, 120 degrees apart, two vehicles that start and end
    at the centre: one vehicle takes two of them, 100 + 173.2 + 100 m at the least (the
    optimum). The sum-of-paths blocks reach only half the fleet's shortest total, 273.2 m;
    the shared-vehicle block certifies the 373.2."""
    angles = np.radians([90.0, 210.0, 330.0])
    targets = tuple(Target(f"t{i}", 100.0 * np.cos(a), 100.0 * np.sin(a), k=0.01, info=1.0)
                    for i, a in enumerate(angles))
    fleet = tuple(Vehicle(f"v{i}", 0.0, 0.0, speed=1.0, bandwidth=1.0, end=(0.0, 0.0))
                  for i in range(2))
    mission = Mission(targets, fleet)
    optimum = 200.0 + 100.0 * np.sqrt(3.0)
    bound = lower_bound(mission)
    result = plan(mission, iterations=50)
    assert 0.999 * optimum <= bound.seconds <= result.mission_time
    assert bound.block == "shared-vehicle"


def _assignments(mission: Mission) -> dict[tuple[int, ...], list[float]]:
    """Every assignment of the targets to the vehicles (a vehicle index per target) and each
    vehicle's shortest path from the (shared) start through its centres to the (shared) end
    or a free end, by enumeration."""
    vehicle = mission.vehicles[0]
    start, end = np.array(vehicle.start), vehicle.end
    n, m = len(mission.targets), len(mission.vehicles)
    shortest = {}
    for size in range(n + 1):
        for subset in itertools.combinations(range(n), size):
            lengths = []
            for order in itertools.permutations(subset):
                points = [start, *mission.positions[list(order)]]
                if end is not None:
                    points.append(np.array(end))
                lengths.append(path_length(np.array(points)))
            shortest[subset] = min(lengths)
    return {labels: [shortest[tuple(j for j, v in enumerate(labels) if v == i)]
                     for i in range(m)]
            for labels in itertools.product(range(m), repeat=n)}


def _alike_fleet(seed: int) -> Mission:
    """4-6 point-like targets around or off to one side of a depot, 2-3 vehicles alike in
    start, speed and end (all back at the depot, all at one far point, or all free)."""
    rng = np.random.default_rng(seed)
    targets = tuple(Target(f"t{i}", *rng.uniform(-50.0, 100.0, 2), k=0.01, info=1.0)
                    for i in range(rng.integers(4, 7)))
    end = [(0.0, 0.0), (120.0, 30.0), None][seed % 3]
    fleet = tuple(Vehicle(f"v{i}", 0.0, 0.0, speed=2.0, bandwidth=1.0, end=end)
                  for i in range(rng.integers(2, 4)))
    return Mission(targets, fleet)


@pytest.mark.parametrize("seed", range(9))
def test_alike_fleets_are_bounded_by_the_brute_force_min_max(seed):
    """Low-snr targets are served by flying through their centres, so the best min-max
    assignment of centres to the vehicles (by enumeration) bounds t_f* from above; with so few
    targets the split block solves that min-max itself (at radii R_j(T)), so the bound is
    within 1 % of it (0.998 on seeds 2 and 8, where the other blocks reach 0.963 and 0.932)."""
    mission = _alike_fleet(seed)
    optimum = min(max(lengths) for lengths in _assignments(mission).values())
    optimum /= mission.vehicles[0].speed
    bound = lower_bound(mission)
    assert 0.99 * optimum <= bound.seconds <= optimum


@pytest.mark.parametrize("seed", range(8))
def test_the_cover_count_finds_a_cover_exactly_when_enumeration_does(seed):
    """`_covered` against enumeration: whether one fitting group per vehicle (groups may
    overlap) covers every item, for random fitting tables of 1-3 kinds and 1-3 copies each."""
    from tourplan.bounds.splits import _covered

    rng = np.random.default_rng(seed)
    size, kinds = int(rng.integers(1, 5)), int(rng.integers(1, 4))
    copies = rng.integers(1, 4 if kinds == 1 else 2, kinds)
    full = (1 << size) - 1
    for share in (0.2, 0.5, 0.8):
        fits = rng.random((kinds, 1 << size)) < share
        fleet = [k for k in range(kinds) for _ in range(copies[k])]
        choices = [np.flatnonzero(fits[k]) for k in fleet]
        brute = any(np.bitwise_or.reduce(np.array(groups)) == full
                    for groups in itertools.product(*choices)) if all(
                        len(c) for c in choices) else False
        assert _covered(fits, copies) == brute


def test_the_cover_count_is_exact_beyond_64_bits():
    """With 11 items and 8 vehicles there are 255^11 (about 2^88) covers when every group
    fits: the count wraps modulo 2^64 and is still found; when no group holding item 0 fits
    there is none, and both residues are exactly 0."""
    from tourplan.bounds.splits import _covered

    size = 11
    fits = np.ones((1, 1 << size), dtype=bool)
    copies = np.array([8])
    assert _covered(fits, copies)
    fits[0, 1::2] = False  # odd groups hold item 0
    assert not _covered(fits, copies)



@pytest.mark.parametrize("seed", range(9))
def test_every_vehicle_of_an_alike_fleet_is_counted(seed):
    """The Lagrangian of the path tree (radii 0) bounds the shortest total of m non-empty
    paths, and exceeds the shortest total when vehicles may stay idle (all that could be
    certified before) where that one leaves a vehicle idle."""
    mission = _alike_fleet(seed)
    totals = {labels: sum(lengths) for labels, lengths in _assignments(mission).items()}
    used = min(total for labels, total in totals.items()
               if len(set(labels)) == len(mission.vehicles))
    idle = min(totals.values())
    graph = PathGraph(mission, dense=True)
    assert graph.all_used
    weights = graph.weights(np.zeros(len(mission.targets)))
    multipliers, ascent = np.zeros(graph.size), PolyakSteps(aim=1.05, patience=10)
    for _ in range(2000):
        value, slack = graph.lagrangian(weights, multipliers)
        ascent.record(value)
        if not slack.any() or ascent.scale < 1e-6:
            break
        multipliers += ascent.step(value, ascent.best, float(slack @ slack)) * slack
        graph.project(multipliers)
    assert 0.99 * used <= ascent.best <= used * (1 + 1e-9)  # tight on these small cases
    assert used == idle or ascent.best > idle  # seeds 0, 3, 4 and 6: used > idle by 5-17 %
