"""The planner: disks -> min-max routing -> refinement -> verify-and-repair -> Plan.

1. Every target gets a visibility disk (the pass radius for the fleet's smallest gain w/V; the
   last target of a free-end tour is approached head-on, so its disk is the approach radius).
   Under shannon, a target that even a pass straight through cannot satisfy is loitered over.
2. The fleet is routed for the makespan (OR-Tools, then our own improvement) on close-enough
   costs in time: centre distances less a factor times both radii; several factors are tried
   and the fastest verified plan is kept. Large missions are routed by decomposition.
3. Each tour's turning points are moved inside their disks to shorten it (straight legs joined
   by short turns, the paper's Proposition 1); turn-radius vehicles fly Dubins curves.
4. The integrator checks the whole plan. A target short of its requirement gets its disk
   shrunk (or its loiter lengthened) and the tours are re-refined, until every target is
   satisfied; a plan that cannot be repaired raises InfeasibleError. Then disks of targets
   with a large surplus are grown while the plan stays verified and gets faster.
The reported mission time is always the verified one.
"""

from __future__ import annotations

import logging
import math
import time
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from .errors import InfeasibleError
from .geometry import visibility_disks
from .mission import Mission, Sensor, Vehicle
from .refine import shortest_through_disks, tour_path
from .routing import Routes, RoutingProblem, improve_min_max, route_times, solve_routing
from .sensing import approach_radius, rate
from .tours import Plan, Tour
from .verify import Verification, collected_information, verify

__all__ = ["plan", "plan_with_confidence", "DEFAULT_LOITER_FRACTION"]

log = logging.getLogger("tourplan")

# Loiter circle radius where the vehicle has no turn radius and the user gave none: this
# fraction of the target's k. At r = k/2 a circle collects w ln 17 per second, so one lap
# (pi k metres) gets about what a pass straight through the target does.
DEFAULT_LOITER_FRACTION = 0.5
_MAX_REPAIRS = 40
_SHRINK_FLOOR = 1e-3  # a disk shrunk below this fraction of its pass radius becomes a loiter
# Above this many targets a multi-vehicle OR-Tools model is too slow even for a first solution
# (measured: 30-45 s for 2,000 targets and 10 vehicles), so routing is decomposed.
_DECOMPOSE_ABOVE = 400
# Routing sees |c_i - c_j| - shrink (r_i + r_j): 1 assumes both disks are crossed at their
# near edges (optimistic where the tour turns), 0 routes between centres. Which is best
# depends on the mission (5-7 % apart in t_f on the shipped examples), so small missions try
# several and keep the fastest verified plan.
_COST_SHRINKS = (1.0, 0.6, 0.3, 0.0)
_ROUTING_SHARE = 0.8
_EXPECTED_VERIFICATIONS = 4  # refine-verify rounds after routing: first, repairs, growth
# Routes of turn-radius vehicles up to this many targets get 2-opt on the lengths they fly
# (each move costs one refinement, an SOCP); longer ones only have their reverse tried.
_TURN_AWARE_MAX = 12
_MAX_LOITER_LAPS = 10_000


@dataclass
class _State:
    """What the repair loop adjusts: disk radii and loiter sweeps per target."""

    radii: np.ndarray  # current disk radius (turning points stay within it)
    loiter_radius: np.ndarray  # circle radius of a loiter (per target, for its vehicle)
    loiter_sweep: np.ndarray  # radians flown around the target; 0 = no loiter


def plan(mission: Mission, *, time_limit: float = 10.0, iterations: int | None = None,
         seed: int = 0, loiter_radius: float | None = None, progress: bool = False,
         keep_best_on_interrupt: bool = False) -> Plan:
    """Verified, time-optimised tours for the whole fleet.

    time_limit (seconds) is the budget of the whole run: routing gets most of it, refinement
    and verify-and-repair the rest (repairs are never cut short: a plan is only returned once
    it verifies). iterations, when given, replaces the clock by a fixed search budget, so that
    the same inputs and seed give the same plan. Raises InfeasibleError when no repair
    satisfies every target. A KeyboardInterrupt propagates, unless keep_best_on_interrupt is
    set and a verified plan already exists: that plan is returned (solver["interrupted"]).
    """
    if time_limit <= 0:
        raise ValueError("time_limit must be > 0")
    started = time.perf_counter()
    with _Reporter(progress) as reporter:
        reporter("visibility disks")
        disks = visibility_disks(mission)
        initial = _initial_state(mission, disks.radii, loiter_radius)
        shrinks = _COST_SHRINKS if len(mission.targets) <= _DECOMPOSE_ABOVE else (0.6,)
        # The clock is shared: routing gets what the refine-verify-repair rounds that follow
        # are not expected to need (a verification's cost is measured on a sample first).
        # With a fixed budget (iterations) the clock decides nothing, for repeatability.
        deadline = None if iterations is not None else started + time_limit
        rounds_after = _EXPECTED_VERIFICATIONS * _verification_seconds(mission)
        routing_total = max(0.2 * time_limit,
                            _ROUTING_SHARE * time_limit - len(shrinks) * rounds_after)
        best: _Variant | None = None
        failure: InfeasibleError | None = None
        interrupted = False
        for number, shrink in enumerate(shrinks, 1):
            if deadline is not None and best is not None and time.perf_counter() + (
                    routing_total / len(shrinks) + rounds_after) > deadline:
                break  # no time for another variant
            reporter(f"routing and repairing, variant {number}/{len(shrinks)}")
            try:
                variant = _plan_variant(mission, initial, disks.radii, shrink,
                                        time_limit=routing_total / len(shrinks),
                                        iterations=iterations, seed=seed, deadline=deadline)
            except InfeasibleError as error:
                failure = error
                continue
            except KeyboardInterrupt:
                if not (keep_best_on_interrupt and best is not None):
                    raise
                interrupted = True
                break
            if best is None or variant.result.mission_time < best.result.mission_time:
                best = variant
        if best is None:
            assert failure is not None
            raise failure
    wall = time.perf_counter() - started
    solver = {
        "name": "tourplan",
        "time_limit_s": time_limit,
        "iterations": iterations,
        "seed": seed,
        "loiter_radius": loiter_radius,
        "cost_shrink": best.shrink,
        "variants": number,
        "routing": best.routing,
        "repairs": best.repairs,
        "growth_rounds": best.grown,
        "interrupted": interrupted,
        "wall_s": wall,
    }
    log.info("plan: t_f %.6g s after %d repairs, %.2f s", best.result.mission_time,
             best.repairs, wall)
    return Plan(mission, tuple(best.tours), best.result, clusters=disks.clusters,
                disk_radii=best.state.radii.copy(), solver=solver)


def plan_with_confidence(mission: Mission, confidence: float, **options: object) -> Plan:
    """A plan that still satisfies targets with uncertain k or position (sigma_k, sigma_pos)
    with probability `confidence`: planned on `estimation.conservative_mission` (lower k,
    higher requirements), then verified and reported against the mission as given."""
    from .estimation import conservative_mission

    careful = plan(conservative_mission(mission, confidence), **options)  # type: ignore[arg-type]
    solver = dict(careful.solver, confidence=confidence,
                  conservative_required=careful.verification.required.tolist())
    return Plan(mission, careful.tours, verify(mission, careful.paths), careful.clusters,
                careful.disk_radii, solver)


@dataclass
class _Variant:
    """One routing variant carried through refinement and repair."""

    shrink: float
    tours: list[Tour]
    result: Verification
    state: _State
    routing: dict
    repairs: int
    grown: int


def _plan_variant(mission: Mission, initial: _State, pass_radii: np.ndarray, shrink: float, *,
                  time_limit: float, iterations: int | None, seed: int,
                  deadline: float | None) -> _Variant:
    """Route on costs with the disks shrunk by `shrink`, then refine, verify, repair, and grow
    surplus disks while the deadline allows (repairs always run to a verified plan)."""
    state = _State(initial.radii.copy(), initial.loiter_radius.copy(),
                   initial.loiter_sweep.copy())
    problem = _routing_problem(mission, state, shrink)
    routes = _route(problem, time_limit=time_limit, iterations=iterations, seed=seed)
    orders = [list(o) for o in routes.orders]
    _order_for_turning(mission, orders, state, deadline)
    _use_approach_radii(mission, orders, state)
    tours, result = _refine_and_verify(mission, orders, state)
    repairs = 0
    while not result.satisfied.all():
        if repairs >= _MAX_REPAIRS:
            short = [mission.targets[j].id for j in np.flatnonzero(~result.satisfied)]
            raise InfeasibleError(
                f"could not satisfy target(s) {', '.join(short[:5])} after {repairs} repairs "
                f"(collected/required {result.ratios[~result.satisfied].min():.4g})")
        _repair(mission, state, result, pass_radii)
        tours, result = _refine_and_verify(mission, orders, state)
        repairs += 1
    tours, result, grown = _grow_surplus(mission, orders, state, tours, result, deadline)
    return _Variant(shrink, tours, result, state, routes.stats, repairs, grown)


class _Reporter:
    """A one-line progress display on stderr (rich), only when asked for."""

    def __init__(self, enabled: bool) -> None:
        self.status = None
        if enabled:
            from rich.console import Console

            self.status = Console(stderr=True).status("planning")

    def __enter__(self) -> _Reporter:
        (self.status or nullcontext()).__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        (self.status or nullcontext()).__exit__(*exc)

    def __call__(self, phase: str) -> None:
        if self.status is not None:
            self.status.update(f"planning: {phase}")


def _initial_state(mission: Mission, pass_radii: np.ndarray,
                   loiter_radius: float | None) -> _State:
    n = len(mission.targets)
    circle = np.array([loiter_radius if loiter_radius is not None
                       else DEFAULT_LOITER_FRACTION * t.k for t in mission.targets])
    # A loiter must be flyable by every vehicle: at least the largest turn radius.
    circle = np.maximum(circle, max(v.turn_radius for v in mission.vehicles))
    state = _State(radii=pass_radii.astype(float).copy(), loiter_radius=circle,
                   loiter_sweep=np.zeros(n))
    gain = min(v.gain for v in mission.vehicles)
    for j in np.flatnonzero(state.radii <= 0):
        _start_loiter(mission, state, j, gain)
    return state


def _start_loiter(mission: Mission, state: _State, j: int, gain: float) -> None:
    """Turn target j into a loiter: enough angle to collect its requirement on the circle."""
    target = mission.targets[j]
    radius = state.loiter_radius[j]
    per_metre = gain * float(rate(mission.sensor, target.k, radius))
    state.radii[j] = radius
    state.loiter_sweep[j] = max(state.loiter_sweep[j], target.info / per_metre / radius)
    _check_loiter(mission, state, j)


def _check_loiter(mission: Mission, state: _State, j: int) -> None:
    """A loiter of more than _MAX_LOITER_LAPS laps is not a plan anyone would fly (and its
    sampled circles would not fit in a file): infeasible as asked, with what would help."""
    laps = state.loiter_sweep[j] / (2 * math.pi)
    if laps > _MAX_LOITER_LAPS:
        target = mission.targets[j]
        raise InfeasibleError(
            f"target {target.id!r} would need {laps:.3g} loiter laps of radius "
            f"{state.loiter_radius[j]:.3g} m (more than {_MAX_LOITER_LAPS}): its requirement "
            f"{target.info:g} is out of reach for k = {target.k:g}; lower it, or set "
            "--loiter-radius")


def _verification_seconds(mission: Mission) -> float:
    """Seconds one verification of a plan is expected to take, measured on a sample: its
    cost grows with targets x path segments (about targets + vehicles segments per plan)."""
    sample = mission.positions[: min(len(mission.targets), 200)]
    path = np.vstack([mission.vehicles[0].start, sample])
    k = mission.visibility[: len(sample)]
    collected_information(mission.sensor, path[:2], 1.0, sample[:1], k[:1])  # load compiled code
    begun = time.perf_counter()
    collected_information(mission.sensor, path, 1.0, sample, k)
    per_pair = (time.perf_counter() - begun) / max(1, len(sample) * (len(path) - 1))
    n = len(mission.targets)
    return per_pair * n * (n + len(mission.vehicles))


def _routing_problem(mission: Mission, state: _State, shrink: float) -> RoutingProblem:
    """Nodes: targets, then vehicle starts, then fixed ends; distances between centres less
    `shrink` times both disk radii (close-enough costs)."""
    n, m = len(mission.targets), len(mission.vehicles)
    starts = np.array([v.start for v in mission.vehicles])
    fixed = [i for i, v in enumerate(mission.vehicles) if v.end is not None]
    ends = np.array([mission.vehicles[i].end for i in fixed]).reshape(-1, 2)
    points = np.vstack([mission.positions, starts, ends])
    radii = shrink * np.concatenate([state.radii, np.zeros(m + len(fixed))])
    distances = cdist(points, points)  # no (N, N, 2) temporary: 10,000 targets fit
    distances -= radii[:, None]
    distances -= radii[None, :]
    np.maximum(distances, 0.0, out=distances)
    service = np.concatenate([state.loiter_sweep * state.loiter_radius,
                              np.zeros(m + len(fixed))])
    end_nodes = [None] * m
    for slot, i in enumerate(fixed):
        end_nodes[i] = n + m + slot
    return RoutingProblem(distances, tuple(range(n)), tuple(range(n, n + m)), tuple(end_nodes),
                          tuple(v.speed for v in mission.vehicles), service)


def _route(problem: RoutingProblem, *, time_limit: float, iterations: int | None,
           seed: int) -> Routes:
    """Min-max routes; large fleets' problems are decomposed (route first, cluster second):
    one giant tour by OR-Tools, cut into pieces of equal time for the vehicles' speeds, each
    piece given to the vehicle whose start is nearest (an assignment problem) and routed alone
    by OR-Tools, then the pieces balanced by the min-max improvement phase."""
    m = problem.num_vehicles
    if len(problem.visits) <= _DECOMPOSE_ABOVE or m == 1:
        return solve_routing(problem, time_limit=time_limit, iterations=iterations, seed=seed)
    started = time.perf_counter()
    visits = np.asarray(problem.visits)
    giant = _solve_alone(problem, visits, 0, None, 1.0, 0.3 * time_limit, iterations, seed,
                         improve=False)
    service = problem.service if problem.service is not None else np.zeros(len(problem.distances))
    steps = np.r_[0.0, problem.distances[giant[:-1], giant[1:]]] + service[giant]
    share = np.cumsum(np.asarray(problem.speeds) / sum(problem.speeds))[:-1]
    # Cut where the cumulative work reaches each vehicle's share of it; a giant tour of no
    # length at all (one cluster whose disks all overlap) is cut by count instead.
    work = np.cumsum(steps) if steps.sum() > 0 else np.arange(1.0, len(giant) + 1)
    pieces = np.split(giant, np.searchsorted(work / work[-1], share))
    cost = np.array([[min(problem.distances[start, p[0]], problem.distances[start, p[-1]])
                      / speed if len(p) else 0.0 for p in pieces]
                     for start, speed in zip(problem.starts, problem.speeds, strict=True)])
    orders: list[list[int]] = [[] for _ in range(m)]
    for v, piece in zip(*linear_sum_assignment(cost), strict=True):
        if len(pieces[piece]):
            orders[v] = _solve_alone(problem, pieces[piece], v, problem.ends[v],
                                     problem.speeds[v], 0.4 * time_limit / m, iterations, seed,
                                     improve=True).tolist()
    remaining = max(0.0, time_limit - (time.perf_counter() - started))
    orders, moves = improve_min_max(problem, orders, time_limit=remaining,
                                    max_moves=None if iterations is None else 50 * iterations)
    times = route_times(problem, orders)
    stats = {"decomposed": True, "improvement_moves": moves, "makespan": float(times.max()),
             "wall_s": time.perf_counter() - started}
    return Routes(tuple(tuple(o) for o in orders), times, stats)


def _solve_alone(problem: RoutingProblem, visits: np.ndarray, vehicle: int, end: int | None,
                 speed: float, time_limit: float, iterations: int | None, seed: int, *,
                 improve: bool) -> np.ndarray:
    """One vehicle's route over some visits, on the sub-matrix of just those nodes (OR-Tools
    is much slower with thousands of optional nodes); returns the visits in order."""
    nodes = np.r_[visits, problem.starts[vehicle], [] if end is None else [end]].astype(int)
    service = None if problem.service is None else problem.service[nodes]
    sub = RoutingProblem(problem.distances[np.ix_(nodes, nodes)], tuple(range(len(visits))),
                         (len(visits),), (None if end is None else len(visits) + 1,), (speed,),
                         service)
    routes = solve_routing(sub, time_limit=time_limit, iterations=iterations, seed=seed,
                           improve=improve)
    return nodes[list(routes.orders[0])]


def _use_approach_radii(mission: Mission, orders: list[list[int]], state: _State) -> None:
    """The last target of a free-end tour is flown at head-on and the tour stops at its disk,
    so that disk is the approach radius (where a head-on approach has collected enough)."""
    for vehicle, order in zip(mission.vehicles, orders, strict=True):
        if vehicle.end is None and order and state.loiter_sweep[order[-1]] == 0:
            j = order[-1]
            target = mission.targets[j]
            state.radii[j] = min(state.radii[j],
                                 approach_radius(mission.sensor, target.k,
                                                 target.info / vehicle.gain))
            if state.radii[j] <= 0:
                _start_loiter(mission, state, j, vehicle.gain)


def _refined_tour(mission: Mission, vehicle: Vehicle, order: list[int], state: _State) -> Tour:
    """The vehicle's tour through its targets in this order: turning points inside the disks,
    loiters, and Dubins curves for a turn radius."""
    if not order:
        return Tour(vehicle.id, [vehicle.start] + ([vehicle.end] if vehicle.end else []), ())
    index = np.asarray(order)
    centres = mission.positions[index]
    turning = shortest_through_disks(np.asarray(vehicle.start), centres, state.radii[index],
                                     None if vehicle.end is None else np.asarray(vehicle.end))
    loiters = [(centres[i], float(state.loiter_radius[j]), float(state.loiter_sweep[j]))
               if state.loiter_sweep[j] > 0 else None for i, j in enumerate(order)]
    points = tour_path(np.asarray(vehicle.start), turning, loiters,
                       turn_radius=vehicle.turn_radius, start_heading=vehicle.heading,
                       end=None if vehicle.end is None else np.asarray(vehicle.end))
    return Tour(vehicle.id, points, tuple(mission.targets[j].id for j in order))


def _refine_and_verify(mission: Mission, orders: list[list[int]], state: _State
                       ) -> tuple[list[Tour], Verification]:
    tours = [_refined_tour(mission, vehicle, order, state)
             for vehicle, order in zip(mission.vehicles, orders, strict=True)]
    return tours, verify(mission, {t.vehicle_id: t.points for t in tours})


def _order_for_turning(mission: Mission, orders: list[list[int]], state: _State,
                       deadline: float | None) -> None:
    """Re-order the routes of turn-radius vehicles by the length they really fly.

    Routing sees straight-line costs, to which a route and its reverse are nearly alike; with
    a turn radius they are not (a sharp turn at a small disk costs a loop of that radius: on
    four poorly visible targets around the start with a 5 m radius, 42.4 s against 29.3 s).
    So the reversed route is tried, and on routes of up to _TURN_AWARE_MAX targets every
    segment reversal (2-opt on Dubins lengths, the best move each round), while one shortens
    the refined tour."""
    for v, vehicle in enumerate(mission.vehicles):
        order = orders[v]
        if vehicle.turn_radius <= 0 or len(order) < 2:
            continue

        def length(candidate: list[int], vehicle: Vehicle = vehicle) -> float:
            points = _refined_tour(mission, vehicle, candidate, state).points
            return float(np.hypot(*np.diff(points, axis=0).T).sum())

        best = length(order)
        size = len(order)
        spans = ([(i, j) for i in range(size - 1) for j in range(i + 1, size)]
                 if size <= _TURN_AWARE_MAX else [(0, size - 1)])
        while deadline is None or time.perf_counter() < deadline:
            moves = [order[:i] + order[i:j + 1][::-1] + order[j + 1:] for i, j in spans]
            lengths = [length(candidate) for candidate in moves]
            shortest = int(np.argmin(lengths))
            if lengths[shortest] >= best * (1 - 1e-9):
                break
            order, best = moves[shortest], lengths[shortest]
        orders[v] = order


def _repair(mission: Mission, state: _State, result: Verification,
            pass_radii: np.ndarray) -> None:
    """Shrink the disk of each short target (info grows roughly as 1/r^3), or lengthen its
    loiter by the missing information at the circle's rate; a disk shrunk to almost nothing
    becomes a loiter."""
    gain = min(v.gain for v in mission.vehicles)
    for j in np.flatnonzero(~result.satisfied):
        ratio = float(result.ratios[j])
        target = mission.targets[j]
        if state.loiter_sweep[j] > 0:
            missing = target.info - result.collected[j]
            per_metre = gain * float(rate(mission.sensor, target.k, state.loiter_radius[j]))
            state.loiter_sweep[j] += 1.1 * missing / per_metre / state.loiter_radius[j] + 1e-3
            _check_loiter(mission, state, j)
            continue
        factor = min(0.97, 0.97 * max(ratio, 1e-3) ** (1.0 / 3.0))
        state.radii[j] *= max(factor, 0.3)
        reference = pass_radii[j] if pass_radii[j] > 0 else target.k
        if state.radii[j] < _SHRINK_FLOOR * reference or (
                mission.sensor is Sensor.SHANNON and ratio < 1e-9):
            _start_loiter(mission, state, j, gain)


def _grow_surplus(mission: Mission, orders: list[list[int]], state: _State, tours: list[Tour],
                  result: Verification, deadline: float | None, rounds: int = 3
                  ) -> tuple[list[Tour], Verification, int]:
    """Grow the disks of targets that collect much more than needed (neighbours' passes add
    up); keep a round only if the plan still verifies and its mission time falls."""
    accepted = 0
    for _ in range(rounds):
        if deadline is not None and time.perf_counter() > deadline:
            break
        surplus = (result.ratios > 1.15) & (state.loiter_sweep == 0)
        if not surplus.any():
            break
        trial = _State(state.radii.copy(), state.loiter_radius, state.loiter_sweep)
        trial.radii[surplus] *= np.minimum(1.25, (result.ratios[surplus] / 1.05) ** (1 / 3))
        trial_tours, trial_result = _refine_and_verify(mission, orders, trial)
        if not trial_result.ok or trial_result.mission_time >= result.mission_time * (1 - 1e-9):
            break
        state.radii[:] = trial.radii
        tours, result = trial_tours, trial_result
        accepted += 1
    return tours, result, accepted

