"""The planner: disks -> min-max routing -> refinement -> verify-and-repair -> Plan.

1. Every target gets a visibility disk (the pass radius for the fleet's smallest gain w/V; the
   last target of a free-end tour is approached head-on, so its disk is the approach radius).
   Under shannon, a target that even a pass straight through cannot satisfy is loitered over.
2. The fleet is routed for the makespan (`tourplan.routing`) on close-enough costs in time:
   centre distances less a factor times both radii; several factors are tried and the fastest
   verified plan is kept.
3. Each tour's turning points are moved inside their disks to shorten it (straight legs joined
   by short turns, the paper's Proposition 1); turn-radius vehicles fly Dubins curves.
4. The integrator checks the whole plan. A target short of its requirement gets its disk
   shrunk (or its loiter lengthened) and the tours are re-refined, until every target is
   satisfied; a plan that cannot be repaired raises InfeasibleError. Then disks of targets
   with a large surplus are grown while the plan stays verified and gets faster.
The reported mission time is always the verified one. The whole run spends one budget (a
`Stop`): with an iteration budget, no stage reads the clock, and the budget is spent as a
ladder of such runs (`iteration_ladder`) so that a larger one never gives a worse plan.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Generic, TypeVar

import numpy as np

from ..bounds import LowerBound, lower_bound
from ..errors import InfeasibleError
from ..geometry import visibility_disks
from ..mission import MAX_COORDINATE, Mission, Sensor, Target, Vehicle
from ..routing import Routes, solve_routing
from ..stop import Stop
from ..tours import Plan, Tour
from ..verification import (
    DENSE_PAIRS,
    Verification,
    collected_information,
    load_far_field_kernels,
    verify,
)
from .callbacks import PlanCallbacks
from .costs import routing_problem
from .loiters import DiskState, assign_loiters, initial_state
from .memory import check_memory
from .params import PlannerParams
from .polish import PolishResult, polish
from .repair import grow_surplus, repair
from .stats import PlannerStats
from .tours import order_for_turning, refine_and_verify, use_approach_radii

__all__ = ["plan", "plan_with_confidence", "iteration_ladder"]

log = logging.getLogger("tourplan")

Candidate = TypeVar("Candidate")

_MAX_REPAIRS = 40
# Above this many targets only one cost factor is tried (routing is decomposed there, and
# each variant costs a full routing run).
_SINGLE_VARIANT_ABOVE = 400
# Routing sees |c_i - c_j| - shrink (r_i + r_j): 1 assumes both disks are crossed at their
# near edges (optimistic where the tour turns), 0 routes between centres. Which is best
# depends on the mission (5-7 % apart in t_f on the shipped examples), so small missions try
# several and keep the fastest verified plan.
_COST_SHRINKS = (1.0, 0.6, 0.3, 0.0)
# Routing's share of the time limit; the polish gets what routing and repair leave.
_ROUTING_SHARE = 0.65
# The polish (an NLP over every turning point) is for missions up to this size: building the
# program alone (CasADi, every target against every leg) took minutes at 200 targets, which
# no time limit can afford, and at 500 targets IPOPT found nothing in 60 s.
POLISH_MAX_TARGETS = 50
POLISH_ITERATIONS_PER_ITERATION = 10
POLISH_MAX_ITERATIONS = 1500
# Routing rounds (ruin-and-recreate; OR-Tools gets a tenth as its solution limit) per planner
# iteration: --iterations 50 then searches about as much as the clock's first second.
ROUTING_ITERATIONS_PER_ITERATION = 10
_EXPECTED_VERIFICATIONS = 4  # refine-verify rounds after routing: first, repairs, growth
# Above DENSE_PAIRS the verifier integrates the pairs near each target: at 10,000 and 100,000
# targets it took about what this many pairs per target cost on the dense path.
_NEAR_PAIRS_PER_TARGET = 200
# Fleets up to this size also try every free-end vehicle left idle (`_try_idling`).
_IDLE_TRIALS_UP_TO = 4


def plan(mission: Mission, params: PlannerParams | None = None, *,
         callbacks: PlanCallbacks | None = None, **options: Any) -> Plan:
    """Verified, time-optimised tours for the whole fleet.

    `params` (or the same fields as keyword arguments: time_limit, iterations, seed,
    loiter_radius, keep_best_on_interrupt, polish) set the search; see `PlannerParams`. The
    time limit is the budget of the whole run: routing gets most of it, refinement,
    verify-and-repair and the polish the rest (repairs are never cut short: a plan is only
    returned once it verifies). Raises
    InfeasibleError when no repair satisfies every target. A KeyboardInterrupt propagates,
    unless keep_best_on_interrupt is set and a verified plan already exists: that plan is
    returned (its stats say interrupted).
    """
    if params is None:
        params = PlannerParams(**options)
    elif options:
        raise TypeError(f"give either params or keyword options, not both: {sorted(options)}")
    check_memory(mission)  # before any work: a mission that cannot fit is refused at once
    callbacks = callbacks or PlanCallbacks()
    callbacks.on_phase("loading compiled code")
    load_kernels()
    return _plan(mission, params, callbacks)


@functools.cache
def load_kernels() -> None:
    """Compile (first run after installing: about 20 s) or load from numba's cache every kernel
    a plan uses, by planning a small mission once per process, so that no search's clock is
    spent on it: the first run plans as well as the second. The polish is left out: it is
    CasADi, with nothing compiled ahead, and building its program there cost a second."""
    ring = 2 * math.pi * np.arange(14) / 14
    targets = tuple(Target(f"t{i}", 100 * math.cos(a), 100 * math.sin(a), k=1.0, info=1.0)
                    for i, a in enumerate(ring))
    fleet = (Vehicle("a", 0.0, 0.0, 1.0, 1.0), Vehicle("b", 0.0, 1.0, 1.0, 1.0, turn_radius=1.0))
    for sensor in Sensor:
        # 14 targets: the search and the turn-radius tours; 3: the exact routes.
        for mission in (Mission(targets, fleet, sensor), Mission(targets[:3], fleet, sensor)):
            warm = _plan(mission, PlannerParams(iterations=3, polish=False), PlanCallbacks())
            load_far_field_kernels(mission, warm.paths)
            _verification_seconds(mission)  # what a clocked run probes


def _plan(mission: Mission, params: PlannerParams, callbacks: PlanCallbacks) -> Plan:
    """`plan` once its kernels are loaded: one run on the clock, or the ladder of runs that an
    iteration budget buys (`iteration_ladder`)."""
    started = time.perf_counter()
    callbacks.on_start(len(mission.targets), len(mission.vehicles))
    callbacks.on_phase("lower bound")
    # The bound takes a fixed number of steps, the same under any load; neither it nor
    # loading the compiled kernels is charged to the search's clock.
    bound = lower_bound(mission)
    if params.iterations is None:
        result = _plan_once(mission, params, callbacks, bound)
    else:
        result = _plan_ladder(mission, params, callbacks, bound)
    result = replace(result, solver=replace(result.solver, wall_s=time.perf_counter() - started))
    log.info("plan: t_f %.6g s, %.2f s", result.mission_time, result.solver.wall_s)
    callbacks.on_end(result.mission_time)
    return result


def iteration_ladder(iterations: int) -> tuple[int, ...]:
    """The budgets an iteration budget is spent on: 1, 2, 5, 10, 20, 50, ... up to it.

    Each is a whole run of the planner and the fastest verified plan is returned, so the
    runs a budget makes are a subset of those any larger budget makes: more iterations can
    never give a worse plan (the search of one run is not prefix-consistent: its acceptance
    threshold and OR-Tools' solution limit follow its budget). The series is the
    instrument-dial one, so that round budgets are rungs themselves: the largest rung is at
    least 0.4 of the budget, and all runs together cost less than twice it."""
    rungs: list[int] = []
    scale = 1
    while True:
        for step in (1, 2, 5):
            if step * scale > iterations:
                return tuple(rungs)
            rungs.append(step * scale)
        scale *= 10


def _plan_ladder(mission: Mission, params: PlannerParams, callbacks: PlanCallbacks,
                 bound: LowerBound) -> Plan:
    """The fastest verified plan over the runs of `iteration_ladder(params.iterations)`."""
    fastest: _Fastest[Plan] = _Fastest(lambda plan: plan.mission_time,
                                       params.keep_best_on_interrupt)
    memo = _Memo()
    for rung in iteration_ladder(params.iterations or 1):
        record = _BestOnly(callbacks, f"{rung} of {params.iterations} iterations: ",
                           fastest.record)
        candidate = fastest.attempt(lambda rung=rung, record=record: _plan_once(
            mission, replace(params, iterations=rung), record, bound, memo))
        if candidate is not None:
            candidate = replace(candidate, solver=replace(candidate.solver, params=params,
                                                          rung=rung))
            fastest.offer(candidate)
        if candidate is not None and candidate.solver.interrupted:
            fastest.interrupted = True  # that run returned its best on Ctrl-C
        if fastest.interrupted:
            break
    best = fastest.result()
    if fastest.interrupted:
        return replace(best, solver=replace(best.solver, interrupted=True))
    return best


class _Fastest(Generic[Candidate]):
    """The fastest of a run's candidates (routing variants, ladder rungs): an infeasible one
    is remembered (raised when no candidate succeeds), and Ctrl-C ends the search with the
    best so far when `keep_on_interrupt` and there is one."""

    def __init__(self, time_of: Callable[[Candidate], float], keep_on_interrupt: bool) -> None:
        self.time_of, self.keep_on_interrupt = time_of, keep_on_interrupt
        self.best: Candidate | None = None
        self.failure: InfeasibleError | None = None
        self.interrupted = False

    @property
    def record(self) -> float:
        return math.inf if self.best is None else self.time_of(self.best)

    def attempt(self, make: Callable[[], Candidate]) -> Candidate | None:
        """make(), or None when it is infeasible or interrupted (see the class)."""
        try:
            return make()
        except InfeasibleError as error:
            self.failure = error
        except KeyboardInterrupt:
            if not (self.keep_on_interrupt and self.best is not None):
                raise
            self.interrupted = True
        return None

    def offer(self, candidate: Candidate) -> bool:
        """Keep `candidate` if it is the fastest so far; True when it is."""
        if self.best is not None and self.time_of(candidate) >= self.record:
            return False
        self.best = candidate
        return True

    def result(self) -> Candidate:
        """The fastest candidate; the last infeasibility when there is none."""
        if self.best is None:
            assert self.failure is not None
            raise self.failure
        return self.best


class _BestOnly(PlanCallbacks):
    """One rung's view of the caller's hooks: phases named with the rung, a best only when
    it beats every earlier rung's, and no start or end of its own."""

    def __init__(self, callbacks: PlanCallbacks, prefix: str, record: float) -> None:
        self.callbacks, self.prefix, self.record = callbacks, prefix, record

    def on_phase(self, phase: str) -> None:
        self.callbacks.on_phase(self.prefix + phase)

    def on_best(self, mission_time: float) -> None:
        if mission_time < self.record:
            self.record = mission_time
            self.callbacks.on_best(mission_time)


@dataclass
class _Memo:
    """What the runs of one ladder share. Under an iteration budget no stage reads the clock,
    so refining and repairing a routing result, and polishing a plan, are functions of their
    inputs: a rung that routes as an earlier one did reuses that work, and a polish that its
    budget did not cut short (`PolishResult.budget_limited`) is what any larger one gives."""

    variants: dict[tuple, _Variant] = field(default_factory=dict)
    polishes: dict[tuple, PolishResult] = field(default_factory=dict)


def _plan_once(mission: Mission, params: PlannerParams, callbacks: PlanCallbacks,
               bound: LowerBound, memo: _Memo | None = None) -> Plan:
    """One run of the planner on `params`' budget (the stages in the module docstring)."""
    started = time.perf_counter()
    stop = params.stop()
    callbacks.on_phase("visibility disks")
    disks = visibility_disks(mission)
    initial = initial_state(mission, disks.radii, params.loiter_radius)
    shrinks = _COST_SHRINKS if len(mission.targets) <= _SINGLE_VARIANT_ABOVE else (0.6,)
    # Routing gets what the refine-verify-repair rounds that follow are not expected to need
    # (a verification's cost is measured on a sample first); an iteration budget gives every
    # variant the same count and reads no clock.
    rounds_after = (_EXPECTED_VERIFICATIONS * _verification_seconds(mission)
                    if stop.clocked else 0.0)
    routing_seconds = max(0.2 * params.time_limit,
                          _ROUTING_SHARE * params.time_limit - len(shrinks) * rounds_after)
    fastest: _Fastest[_Variant] = _Fastest(lambda variant: variant.result.mission_time,
                                           params.keep_best_on_interrupt)
    number = 0
    for number, shrink in enumerate(shrinks, 1):
        each = routing_seconds / len(shrinks)
        if fastest.best is not None and stop.remaining_seconds() < each + rounds_after:
            number -= 1
            break  # no time for another variant
        callbacks.on_phase(f"routing and repairing, variant {number}/{len(shrinks)}")
        routing_stop = _routing_stop(stop, params, each)
        variant = fastest.attempt(lambda shrink=shrink, routing_stop=routing_stop: _plan_variant(
            mission, initial, disks.radii, shrink, routing_stop, stop, params, memo))
        if fastest.interrupted:
            break
        if variant is not None and fastest.offer(variant):
            callbacks.on_best(variant.result.mission_time)
    best = fastest.result()
    interrupted = fastest.interrupted
    if not interrupted:
        best, number = _try_idling(mission, best, routing_seconds / len(shrinks), rounds_after,
                                   stop, params, callbacks, number, memo)
    if not _within_range(best.tours):
        raise InfeasibleError(
            f"the paths leave the accepted range of +-{MAX_COORDINATE:g} m (turns or loiters "
            "near its edge): move the mission's origin closer to it")
    result = Plan(mission, tuple(best.tours), best.result, clusters=disks.clusters,
                  disk_radii=best.state.radii.copy(), bound=bound)
    polished = None
    if params.polish and not interrupted and len(mission.targets) <= POLISH_MAX_TARGETS:
        callbacks.on_phase("polishing on the information yields")
        try:
            polished = _polished(mission, result, _polish_stop(stop, params), memo)
        except KeyboardInterrupt:
            if not params.keep_best_on_interrupt:
                raise
            interrupted = True
        else:
            if _within_range(polished.plan.tours):
                result = polished.plan
            if polished.accepted:
                callbacks.on_best(result.mission_time)
    wall = time.perf_counter() - started
    stats = PlannerStats(params=params, cost_shrink=best.shrink, variants=number,
                         routing=best.routing, repairs=best.repairs,
                         growth_rounds=best.grown,
                         stage=("polish" if polished and polished.accepted
                                and result is polished.plan else "refine-and-repair"),
                         interrupted=interrupted, wall_s=wall,
                         polish=None if polished is None else polished.stats())
    log.info("plan run: t_f %.6g s after %d repairs, %.2f s", result.mission_time,
             best.repairs, wall)
    return replace(result, solver=stats)


def _try_idling(mission: Mission, best: _Variant, seconds: float, rounds_after: float,
                stop: Stop, params: PlannerParams, callbacks: PlanCallbacks,
                number: int, memo: _Memo | None) -> tuple[_Variant, int]:
    """Replan with each free-end vehicle left at its start, and keep what is faster.

    Routing and refinement see a proxy of the true cost; with a slow or turn-limited vehicle
    in the fleet they can give it work that makes the mission slower than the same fleet
    without it. A fleet of a few vehicles therefore also tries each one idle (its tour is its
    start; the plan is verified on the whole fleet), so that an extra vehicle cannot make the
    reported plan slower than the best one found without it."""
    fleet = mission.vehicles
    if not 2 <= len(fleet) <= _IDLE_TRIALS_UP_TO or len(mission.targets) > _SINGLE_VARIANT_ABOVE:
        return best, number
    for idle in (v for v in fleet if v.end is None):
        if stop.clocked and stop.remaining_seconds() < seconds + rounds_after:
            break
        number += 1
        callbacks.on_phase(f"routing and repairing, variant {number} (without {idle.id})")
        rest = mission.replace(vehicles=tuple(v for v in fleet if v is not idle))
        pass_radii = visibility_disks(rest).radii
        routing_stop = _routing_stop(stop, params, seconds)
        try:
            variant = _plan_variant(rest, initial_state(rest, pass_radii, params.loiter_radius),
                                    pass_radii, best.shrink, routing_stop, stop, params, memo)
        except InfeasibleError:
            continue
        if variant.result.mission_time < best.result.mission_time:
            tours = sorted([*variant.tours, Tour(idle.id, np.array([idle.start]))],
                           key=lambda tour: mission.vehicle_index[tour.vehicle_id])
            best = replace(variant, tours=tours,
                           result=verify(mission, {t.vehicle_id: t.points for t in tours}))
            callbacks.on_best(best.result.mission_time)
    return best, number


def _routing_stop(stop: Stop, params: PlannerParams, seconds: float) -> Stop:
    """One variant's routing budget: `seconds` of what is left of the clock, or under an
    iteration budget ROUTING_ITERATIONS_PER_ITERATION rounds per planner iteration."""
    if stop.clocked:
        return Stop(seconds=max(1e-3, min(seconds, stop.remaining_seconds())))
    return Stop(iterations=ROUTING_ITERATIONS_PER_ITERATION * params.iterations)


def _within_range(tours: list[Tour] | tuple[Tour, ...]) -> bool:
    """Whether every path stays within the coordinates the files accept: a plan that leaves
    them could be written but not read back (`verify` would refuse it)."""
    return all(np.abs(tour.points).max() <= MAX_COORDINATE for tour in tours)


def _polish_stop(stop: Stop, params: PlannerParams) -> Stop:
    """The polish's budget: what is left of the clock, or IPOPT iterations in proportion to
    the run's iteration budget (POLISH_ITERATIONS_PER_ITERATION each, at most
    POLISH_MAX_ITERATIONS), so that a fixed budget stays a fixed amount of work."""
    if stop.clocked:
        return Stop(seconds=max(1e-3, stop.remaining_seconds()))
    assert params.iterations is not None
    return Stop(iterations=min(POLISH_MAX_ITERATIONS,
                               POLISH_ITERATIONS_PER_ITERATION * params.iterations))


def _polished(mission: Mission, result: Plan, stop: Stop, memo: _Memo | None) -> PolishResult:
    """`polish`, or an earlier rung's polish of the same plan where that one is what this
    budget would give (see `_Memo`)."""
    key = (tuple((tour.vehicle_id, tour.points.tobytes()) for tour in result.tours),
           np.asarray(result.disk_radii).tobytes())
    known = None if memo is None else memo.polishes.get(key)
    if known is not None and not known.budget_limited:
        return known
    polished = polish(mission, result, stop=stop)
    if memo is not None:
        memo.polishes[key] = polished
    return polished


def plan_with_confidence(mission: Mission, confidence: float,
                         params: PlannerParams | None = None, *,
                         callbacks: PlanCallbacks | None = None, **options: Any) -> Plan:
    """A plan that still satisfies targets with uncertain k or position (sigma_k, sigma_pos)
    with probability `confidence`: planned on `estimation.conservative_mission` (lower k,
    higher requirements), then verified and reported against the mission as given."""
    from ..estimation import conservative_mission

    careful = plan(conservative_mission(mission, confidence), params, callbacks=callbacks,
                   **options)
    stats = replace(careful.solver, confidence=confidence,
                    conservative_required=tuple(careful.verification.required.tolist()))
    return Plan(mission, careful.tours, verify(mission, careful.paths), careful.clusters,
                careful.disk_radii, stats, lower_bound(mission))


@dataclass
class _Variant:
    """One routing variant carried through refinement and repair."""

    shrink: float
    tours: list[Tour]
    result: Verification
    state: DiskState
    routing: Any
    repairs: int
    grown: int


def _plan_variant(mission: Mission, initial: DiskState, pass_radii: np.ndarray, shrink: float,
                  routing_stop: Stop, stop: Stop, params: PlannerParams,
                  memo: _Memo | None = None) -> _Variant:
    """Route on costs with the disks shrunk by `shrink`, then refine, verify, repair, and grow
    surplus disks while the run's budget allows (repairs always run to a verified plan)."""
    state = initial.copy()
    problem = routing_problem(mission, state.radii, shrink,
                              state.loiter_sweep * state.loiter_radius)
    routes = solve_routing(problem, stop=routing_stop, seed=params.seed)
    key = (tuple(v.id for v in mission.vehicles), shrink, routes.orders)
    if memo is not None and key in memo.variants:
        return replace(memo.variants[key], routing=routes.stats)
    variant = _carried_through(mission, state, pass_radii, shrink, routes, stop, params)
    if memo is not None:
        memo.variants[key] = variant
    return variant


def _carried_through(mission: Mission, state: DiskState, pass_radii: np.ndarray,
                     shrink: float, routes: Routes, stop: Stop, params: PlannerParams
                     ) -> _Variant:
    """A routing result refined, verified, repaired and grown (`_plan_variant`'s work after
    routing)."""
    orders = [list(o) for o in routes.orders]
    assign_loiters(mission, orders, state, params.loiter_radius)
    order_for_turning(mission, orders, state, stop)
    use_approach_radii(mission, orders, state, params.loiter_radius)
    tours, result = refine_and_verify(mission, orders, state)
    repairs = 0
    while not result.satisfied.all():
        if repairs >= _MAX_REPAIRS:
            short = [mission.targets[j].id for j in np.flatnonzero(~result.satisfied)]
            raise InfeasibleError(
                f"could not satisfy target(s) {', '.join(short[:5])} after {repairs} repairs "
                f"(collected/required {result.ratios[~result.satisfied].min():.4g})")
        repair(mission, state, result, pass_radii)
        tours, result = refine_and_verify(mission, orders, state)
        repairs += 1
    tours, result, grown = grow_surplus(mission, orders, state, tours, result, stop)
    return _Variant(shrink, tours, result, state, routes.stats, repairs, grown)


def _verification_seconds(mission: Mission) -> float:
    """Seconds one verification of a plan is expected to take, measured on a sample: its
    cost grows with the segment-target pairs it integrates, every pair (targets x about
    targets + vehicles segments) up to DENSE_PAIRS, then those near each target (measured:
    about _NEAR_PAIRS_PER_TARGET)."""
    sample = mission.positions[: min(len(mission.targets), 200)]
    path = np.vstack([mission.vehicles[0].start, sample])
    k = mission.visibility[: len(sample)]
    collected_information(mission.sensor, path[:2], 1.0, sample[:1], k[:1])  # load compiled code
    begun = time.perf_counter()
    collected_information(mission.sensor, path, 1.0, sample, k)
    per_pair = (time.perf_counter() - begun) / max(1, len(sample) * (len(path) - 1))
    n = len(mission.targets)
    pairs = n * (n + len(mission.vehicles))
    if pairs > DENSE_PAIRS:
        pairs = DENSE_PAIRS + _NEAR_PAIRS_PER_TARGET * n
    return per_pair * pairs
