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
   with a large surplus are grown, and loiters with a surplus shortened, while the plan
   stays verified and gets faster.
5. The fastest plan has targets moved off its last vehicle to finish, singly or in chains
   (`rebalance`), each move re-refined, repaired and verified, kept only when the plan gets
   faster; up to 50 targets it is then polished on the information yields (`polish`).
The reported mission time is always the verified one. No stage reads the clock: the search
(`_trajectory`) continues its routing rung by rung and yields a verified plan at each, so an
iteration budget runs the first rungs of any larger one, and a time limit (a `Deadline`) only
decides where that same sequence is cut. More iterations or more time never give a worse plan.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..bounds import LowerBound, lower_bound
from ..errors import InfeasibleError
from ..geometry import Disks, visibility_disks
from ..mission import MAX_COORDINATE, Mission, Sensor, Target, Vehicle
from ..pair_yields import pair_yields
from ..routing import Routes, RoutingProblem, solve_routing
from ..sensing import segment_integrals
from ..stop import Deadline, OutOfTime, Stop
from ..tours import Plan, Tour, make_plan
from ..verification import Verification, load_far_field_kernels, verify
from .callbacks import PlanCallbacks
from .costs import routing_problem
from .loiters import DiskState, assign_loiters, initial_state
from .memory import check_memory
from .params import PlannerParams
from .polish import PolishResult, polish
from .rebalance import Rebalanced, rebalance
from .repair import grow_surplus, repair, trim_loiters
from .stats import PlannerStats
from .tours import order_for_turning, refine_and_verify, tours_from_paths, use_approach_radii

__all__ = ["plan", "plan_with_confidence", "iteration_ladder"]

log = logging.getLogger("tourplan")

_MAX_REPAIRS = 40
# Above this many targets only one cost factor is tried (routing is decomposed there, and
# each variant costs a full routing run).
_SINGLE_VARIANT_ABOVE = 400
# Routing sees |c_i - c_j| - shrink (r_i + r_j): 1 assumes both disks are crossed at their
# near edges (optimistic where the tour turns), 0 routes between centres. Which is best
# depends on the mission (5-7 % apart in t_f on the shipped examples), so small missions try
# several and keep the fastest verified plan.
_COST_SHRINKS = (1.0, 0.6, 0.3, 0.0)
# The polish (an NLP over every turning point) is for missions up to this size. At 200 dense
# targets (38,000 leg-target pairs) an IPOPT iteration takes about 50 ms even with the pairs
# compiled (`tourplan.pair_yields`; 0.1 s before, most of the rest is IPOPT's own linear
# algebra), 100 of them about 5 s: t_f x 0.977 on a rung-1,000 plan, but the time is what a
# 10 s limit's routing spends on the rungs after 1,000, which gain more on some seeds.
POLISH_MAX_TARGETS = 50
POLISH_ITERATIONS_PER_ITERATION = 10
# The polish begins at this rung: 10 or 50 IPOPT iterations gave no gain on a dense
# 40-target mission (200 gave -2.4 %), and the routes of the first rungs are still changing.
# (Measured when building the program cost 1.2 s there; it now costs 0.1 s.)
POLISH_FROM_RUNG = 10
POLISH_MAX_ITERATIONS = 1500
# Routing rounds (ruin-and-recreate; OR-Tools gets a tenth as its solution limit) per planner
# iteration: --iterations 50 then searches about as much as the clock's first second.
ROUTING_ITERATIONS_PER_ITERATION = 10
# Missions up to this size also route afresh at every rung (`_trajectory`). On 200 dense
# targets at 10 s the restarts' time was better spent continuing: 46.3 s without, 49.9 with.
_RESTARTS_UP_TO = 50
# There, each rung above _SHORT also routes afresh from _SHORT_PER_TEN seeds of their own
# per ten iterations of the rung (at most _SHORT_MOST), on _SHORT iterations each: a basin
# that a few cheap routings find is then found by every seed, not by the lucky ones. Suite
# f, 5 seeds at 10 s (the code before on the same cores just before): mixed_speeds #8's
# spread 1.0563 -> 1.0000 (t_f 49.45 s on every seed; 3 of 5 ended at 51.9-52.2 s without
# them), turn_fixed_ends #8's 1.0353 -> 1.0000 (1.0114 in a second run); dense40 #2 and #9
# within run-to-run variation (medians 24.14 s and 24.70 -> 24.83 s), mixed_speeds #3 and #5
# unchanged (benchmarks/notes.md, suite f: ten missions a family).
_SHORT = 10
_SHORT_PER_TEN = 3
_SHORT_MOST = 30
# Above it, from this rung on, a cost factor's lane more than _RACE_MARGIN slower than the
# fastest plan is no longer continued, and the lanes left get its time. On 200 dense targets
# at 10 s (3 missions x 3 seeds): mean t_f 45.66 s raced, 46.89 s not; on 30 targets racing
# lost a lane that found a plan 5 % faster later, hence only where restarts are off.
_RACE_FROM_RUNG = 5
_RACE_MARGIN = 0.03
# An idle trial is raced too, against a wider margin: on 200 dense targets with two drones
# its plans were 66-68 s against the fleet's 44-48 s, and the cost factors get its time.
_IDLE_MARGIN = 0.15
# Fleets up to this size also plan with every free-end vehicle left idle (`_idle_lanes`).
_IDLE_TRIALS_UP_TO = 4
# After each rung the fastest plan so far has targets moved between vehicles (`rebalance`),
# one trial per iteration of the rung, at most REBALANCE_TRIALS: a trial verifies the whole
# plan (30 ms at 200 targets), which the first rungs cannot afford many times. On suite f's
# dense200 #0 (5 seeds at 10 s) 48 gave the same plans as 24: the helpful moves run out first.
REBALANCE_TRIALS = 24
# Missions up to this size also try chains of moves (`rebalance`). On dense200 #0-3 at 10 s
# (5 seeds, beside the code without them) their trials cost the search time: median t_f
# 0.9-1.6 % slower; on 40 targets and fewer the plans were the same or faster.
_CHAINS_UP_TO = 50


def plan(mission: Mission, params: PlannerParams | None = None, *,
         callbacks: PlanCallbacks | None = None,
         warm_start: Mapping[str, np.ndarray] | None = None, **options: Any) -> Plan:
    """Verified, time-optimised tours for the whole fleet.

    `params` (or the same fields as keyword arguments: time_limit, iterations, seed,
    loiter_radius, keep_best_on_interrupt, polish) set the search; see `PlannerParams`. The
    time limit is the budget of the whole run: the search (`_trajectory`) is cut there and
    its fastest verified plan returned (the first plan is always completed). Raises
    InfeasibleError when no repair satisfies every target. A KeyboardInterrupt propagates,
    unless keep_best_on_interrupt is set and a verified plan already exists: that plan is
    returned (its stats say interrupted).

    `warm_start`: paths by vehicle id (an earlier plan's `paths`, or `io.read_waypoints`),
    for instance of this mission before a requirement was relaxed or a vehicle was added.
    Verified against this mission, they are a candidate from the start, so the plan returned
    is never slower than them (its stage says "warm start" when nothing beat them); paths
    that no longer satisfy the mission are left out, with a warning.
    """
    if params is None:
        params = PlannerParams(**options)
    elif options:
        raise TypeError(f"give either params or keyword options, not both: {sorted(options)}")
    check_memory(mission)  # before any work: a mission that cannot fit is refused at once
    callbacks = callbacks or PlanCallbacks()
    callbacks.on_phase("loading compiled code")
    load_kernels()
    return _plan(mission, params, callbacks, warm_start)


@functools.cache
def load_kernels() -> None:
    """Compile (first run after installing: about 20 s) or load from numba's cache every kernel
    a plan uses, by planning a small mission once per process, so that no search's clock is
    spent on it: the first run plans as well as the second. The polish is left out (building
    its CasADi program there cost a second), all but its compiled parts: the segment integrals
    with which it picks the legs near each target, and the pairs' yields (`pair_yields`)."""
    ring = 2 * math.pi * np.arange(14) / 14
    targets = tuple(Target(f"t{i}", 100 * math.cos(a), 100 * math.sin(a), k=1.0, info=1.0)
                    for i, a in enumerate(ring))
    fleet = (Vehicle("a", 0.0, 0.0, 1.0, 1.0), Vehicle("b", 0.0, 1.0, 1.0, 1.0, turn_radius=1.0))
    for sensor in Sensor:
        # 14 targets: the search and the turn-radius tours; 3: the exact routes.
        ring_mission = Mission(targets, fleet, sensor)
        for mission in (ring_mission, Mission(targets[:3], fleet, sensor)):
            warm = _plan(mission, PlannerParams(iterations=3, polish=False), PlanCallbacks())
            load_far_field_kernels(mission, warm.paths)
        segment_integrals(sensor, np.zeros((1, 2)), np.ones((1, 2)), ring_mission.positions,
                          ring_mission.visibility)
        pair_yields(sensor, np.array([[0.0], [0.0], [1.0], [0.0]]),
                    np.array([[0.5], [0.5], [1.0], [1e-4]]), 1e-6)


def _plan(mission: Mission, params: PlannerParams, callbacks: PlanCallbacks,
          warm_start: Mapping[str, np.ndarray] | None = None) -> Plan:
    """`plan` once its kernels are loaded: the fastest plan of `_trajectory` (or the warm
    start), all of it under an iteration budget, up to the deadline under a time limit."""
    started = time.perf_counter()
    callbacks.on_start(len(mission.targets), len(mission.vehicles))
    callbacks.on_phase("lower bound")
    # The bound takes a fixed number of steps, the same under any load; neither it nor
    # loading the compiled kernels is charged to the search's clock.
    bound = lower_bound(mission)
    deadline = None if params.iterations is not None else Deadline(params.time_limit)
    callbacks.on_phase("visibility disks")
    disks = visibility_disks(mission)
    start = (None if warm_start is None
             else _warm_plan(mission, warm_start, params, bound, disks))
    result = _search(mission, params, callbacks, bound, disks, deadline, start)
    result = replace(result, solver=replace(result.solver, wall_s=time.perf_counter() - started))
    log.info("plan: t_f %.6g s, %.2f s", result.mission_time, result.solver.wall_s)
    callbacks.on_end(result.mission_time)
    return result


def _warm_plan(mission: Mission, paths: Mapping[str, np.ndarray], params: PlannerParams,
               bound: LowerBound, disks: Disks) -> Plan | None:
    """The warm start's paths as a plan of this mission, or None (with a warning) where the
    integrator says they do not satisfy it. Raises InputError for paths of vehicles the
    mission does not have or that leave from elsewhere."""
    stats = PlannerStats(params=params, cost_shrink=None, variants=0, routing=None,
                         repairs=0, growth_rounds=0, stage="warm start", wall_s=0.0)
    warm = make_plan(mission, tours_from_paths(mission, paths), bound=bound, solver=stats)
    if not warm.ok or not _within_range(warm.tours):
        short = int((~warm.verification.satisfied).sum())
        why = (f"{short} target(s) short of their requirement" if short else
               "; ".join(warm.verification.end_errors) or "a point out of range")
        log.warning("the warm start does not satisfy this mission (%s); planning without it",
                    why)
        return None
    # The mission's clusters and disks, for the summary and pictures, as the search's plans.
    return replace(warm, clusters=disks.clusters, disk_radii=disks.radii.copy())


def _search(mission: Mission, params: PlannerParams, callbacks: PlanCallbacks,
            bound: LowerBound, disks: Disks, deadline: Deadline | None,
            start: Plan | None = None) -> Plan:
    """The fastest plan `_trajectory` yields before it ends, before the deadline (armed by
    the first plan: that one is always waited for), or before Ctrl-C when the params keep the
    best on interrupt; `start` (a verified warm start) is the best until a faster one comes,
    and the answer when the search finds none of its own."""
    best = start
    if best is not None:
        callbacks.on_best(best.mission_time)
    interrupted = False
    try:
        for candidate in _trajectory(mission, params, callbacks, bound, disks, deadline):
            if best is not None and candidate.tours is best.tours:
                best = candidate  # the same plan, its polish recorded
            elif best is None or candidate.mission_time < best.mission_time:
                best = candidate
                callbacks.on_best(best.mission_time)
            if deadline is not None:
                deadline.arm()
    except OutOfTime:
        pass  # only once armed: there is a plan
    except InfeasibleError:
        if start is None:
            raise
        log.warning("the search found no plan of its own; returning the warm start")
    except KeyboardInterrupt:
        if not (params.keep_best_on_interrupt and best is not None):
            raise
        interrupted = True
    assert best is not None  # _trajectory raises InfeasibleError when it finds no plan
    return replace(best, solver=replace(best.solver, interrupted=interrupted))


def iteration_ladder(iterations: int | None = None) -> Iterator[int]:
    """The rungs of `_trajectory`: 1, 2, 5, 10, 20, 50, ... up to `iterations` (endless
    without). The series is the instrument-dial one, so that round budgets are rungs
    themselves and the last rung is at least 0.4 of the budget."""
    scale = 1
    while True:
        for step in (1, 2, 5):
            if iterations is not None and step * scale > iterations:
                return
            yield step * scale
        scale *= 10


@dataclass
class _Lane:
    """One routing search that `_trajectory` continues from rung to rung: the fleet it routes
    (`idle`: the vehicle an idle trial leaves at its start), its cost factor, and its routes
    so far."""

    mission: Mission
    shrink: float
    initial: DiskState
    pass_radii: np.ndarray
    idle: Vehicle | None = None
    routes: Routes | None = None
    problem: RoutingProblem = field(init=False)
    latest: float = math.inf  # t_f of its plan at the last rung
    draw: int = 0  # k > 0: the rung's k-th short restart (_SHORT iterations, a seed of its own)
    # Its first solution is a cheapest insertion in an order drawn from its seed
    # (`search_routes(shuffled=True)`), not OR-Tools' (the same for every seed): every short
    # restart, and above _SHORT the cost factors' restarts. Short restarts so begun (0c23b15;
    # suite f, 10 missions x 5 seeds at 10 s, beside the code before): mixed_speeds #5 from
    # 52.43 s (3 seeds; 51.28 s the others) to 50.55-51.03 s, #7 and turn_fixed_ends #0 and
    # #3 3-4 % faster; largest spreads mixed_speeds 1.0227 -> 1.0096, turn_fixed_ends 1.0114
    # -> 1.0088, dense40 1.0285 -> 1.0251. The cost factors' restarts too: on dense40 #9
    # (seed 0) their OR-Tools starts (a solution limit of a tenth of the rung's iterations)
    # took 5.1 s at rung 100, past a 10 s limit; beside 0c23b15, dense40's largest spread
    # 1.0251 -> 1.0135, mixed_speeds' and turn_fixed_ends' medians the same. Shuffled from
    # rung 2 on, they lost mixed_speeds #9's 50.78 s, which rung 5 finds from OR-Tools.
    shuffled: bool = False
    retired: bool = False  # no longer continued (`_retire_slow_lanes`)

    def __post_init__(self) -> None:
        self.problem = routing_problem(self.mission, self.initial.radii, self.shrink,
                                       self.initial.loiter_sweep * self.initial.loiter_radius)

    @property
    def settled(self) -> bool:
        """Whether continuing cannot change its routes (they are exact)."""
        return self.routes is not None and self.routes.stats.solver in ("exact", "none")


def _trajectory(mission: Mission, params: PlannerParams, callbacks: PlanCallbacks,
                bound: LowerBound, disks: Disks, deadline: Deadline | None
                ) -> Iterator[Plan]:
    """Verified plans in the order one deterministic search finds them.

    The search is a set of routing lanes (one per cost factor; after the first rung, one per
    free-end vehicle left idle, see `_idle_lanes`), each continued rung by rung: a rung of
    `iteration_ladder` is the iterations every lane has spent by its end. Up to
    _RESTARTS_UP_TO targets each rung also routes every cost factor afresh on its budget,
    and above _SHORT from more seeds on short budgets, each restart there from a first
    solution drawn from its seed (the routes are a proxy of the verified cost, and a
    search that converges further on it can end slower: restarts keep finding other routes);
    above, slow lanes are retired instead (`_retire_slow_lanes`). After each rung every
    lane's routes are refined, verified and repaired (once per distinct routing, `_Memo`);
    the fastest plan so far before any polish has targets moved between vehicles
    (`rebalance`), and from POLISH_FROM_RUNG on it is polished.

    Nothing here reads the clock: an iteration budget's plans are the first ones of any
    larger budget, and a time limit only decides where the same sequence is cut, so more of
    either never gives a worse plan.
    It ends early once no lane can change and the polish has converged; it raises
    InfeasibleError when the first rung gives no plan."""
    initial = initial_state(mission, disks.radii, params.loiter_radius)
    shrinks = _COST_SHRINKS if len(mission.targets) <= _SINGLE_VARIANT_ABOVE else (0.6,)
    lanes = [_Lane(mission, shrink, initial, disks.radii) for shrink in shrinks]
    memo = _Memo()
    polishing = params.polish and len(mission.targets) <= POLISH_MAX_TARGETS
    # The fastest routed plan (the lanes' race is run on it), its lane and its disks; and
    # the fastest plan before any polish (routed or rebalanced), which is rebalanced further
    # and polished.
    routed: tuple[Plan, _Lane, DiskState] | None = None
    leading: tuple[Plan, _Lane, DiskState] | None = None
    failure: InfeasibleError | None = None
    spent = 0
    for rung in iteration_ladder(params.iterations):
        stop = Stop(iterations=rung, deadline=deadline)
        restarts = ([] if rung == 1 or len(mission.targets) > _RESTARTS_UP_TO
                    else [_Lane(mission, shrink, initial, disks.radii, shuffled=rung > _SHORT)
                          for shrink in shrinks])
        if restarts and rung > _SHORT:
            restarts += [_Lane(mission, shrinks[(draw - 1) % len(shrinks)], initial,
                               disks.radii, draw=draw, shuffled=True)
                         for draw in range(1, 1 + min(_SHORT_PER_TEN * rung // 10, _SHORT_MOST))]
        for number, lane in enumerate(lanes + restarts, 1):
            callbacks.on_phase(f"{_iterations(rung)}: routing and repairing, variant "
                               f"{number}/{len(lanes) + len(restarts)}"
                               + ("" if lane.idle is None else f" (without {lane.idle.id})"))
            if not (lane.settled or lane.retired):
                # A lane's budget is the rung: what it has spent so far, and this segment.
                segment = rung if lane.routes is None else rung - spent
                if lane.draw:
                    segment = _SHORT
                routing_stop = Stop(iterations=ROUTING_ITERATIONS_PER_ITERATION * segment,
                                    deadline=deadline)
                # A seed of its own for each rung (tuples of ints hash the same in every
                # process), so that a continued search does not repeat its last moves.
                seed = (params.seed, rung) + ((lane.draw,) if lane.draw else ())
                lane.routes = solve_routing(lane.problem, stop=routing_stop, seed=hash(seed),
                                            start=lane.routes, shuffled=lane.shuffled)
            try:
                variant = _routed_plan(mission, lane, stop, params, memo)
            except InfeasibleError as error:
                failure = error
                continue
            candidate = Plan(mission, tuple(variant.tours), variant.result,
                             clusters=disks.clusters, disk_radii=variant.state.radii.copy(),
                             bound=bound, solver=_stats(params, rung,
                                                        len(lanes) + len(restarts), variant))
            if routed is None or candidate.mission_time < routed[0].mission_time:
                routed = (candidate, lane, variant.state)
            lane.latest = candidate.mission_time
            yield candidate
        if routed is None:
            assert failure is not None
            raise failure
        if len(mission.targets) > _RESTARTS_UP_TO and rung >= _RACE_FROM_RUNG:
            _retire_slow_lanes(lanes, routed)
        if rung == 1:
            lanes += _idle_lanes(mission, routed[1].shrink, params)
        spent = rung
        if leading is None or routed[0].mission_time < leading[0].mission_time:
            leading = routed
        if len(mission.vehicles) > 1:
            callbacks.on_phase(f"{_iterations(rung)}: moving targets between vehicles")
            balanced = _rebalanced(mission, leading, min(REBALANCE_TRIALS, rung), stop, memo,
                                   params.loiter_radius)
            if balanced is not None:
                leading = (balanced[0], leading[1], balanced[1])
                yield balanced[0]
        polished = None
        if polishing and rung >= POLISH_FROM_RUNG:
            callbacks.on_phase(f"{_iterations(rung)}: polishing on the information yields")
            polish_stop = _polish_stop(stop, rung)
            polished = _polished(mission, leading[0], polish_stop, memo)
            if polished.accepted and _within_range(polished.plan.tours):
                yield replace(polished.plan, solver=replace(
                    leading[0].solver, stage="polish", polish=polished.stats()))
            else:  # the same plan, with the record of what the polish did
                yield replace(leading[0], solver=replace(leading[0].solver,
                                                         polish=polished.stats()))
        if all(lane.settled or lane.retired for lane in lanes) and (
                not polishing or (polished is not None
                                  and _polish_final(polished, polish_stop.iterations))):
            return


def _retire_slow_lanes(lanes: list[_Lane], routed: tuple[Plan, _Lane, DiskState]) -> None:
    """Stop continuing the cost-factor lanes whose last plan is more than _RACE_MARGIN slower
    than the fastest routed plan (a rule on the plans found, never on the clock: the
    trajectory stays fixed). The lane that found that plan goes on, whatever its last plan
    (routing on a proxy can end a rung slower than an earlier one: retiring it for that
    once left only idle trials running on 200 dense targets, stuck from rung 10 to 1,000 at
    48.17 s, where the lane continued reached 44.62 s). Idle trials (they guard the plan
    against a vehicle that slows it) are retired only when more than _IDLE_MARGIN slower."""
    fastest, keep, _ = routed
    for lane in lanes:
        margin = _RACE_MARGIN if lane.idle is None else _IDLE_MARGIN
        if lane is not keep and lane.latest > fastest.mission_time * (1 + margin):
            lane.retired = True


def _idle_lanes(mission: Mission, shrink: float, params: PlannerParams) -> list[_Lane]:
    """A lane for each free-end vehicle left at its start, routed at `shrink`.

    Routing and refinement see a proxy of the true cost; with a slow or turn-limited vehicle
    in the fleet they can give it work that makes the mission slower than the same fleet
    without it. A fleet of a few vehicles therefore also plans without each one (its tour is
    its start; the plan is verified on the whole fleet), so that an extra vehicle cannot make
    the reported plan slower than the best one found without it."""
    fleet = mission.vehicles
    if not 2 <= len(fleet) <= _IDLE_TRIALS_UP_TO or len(mission.targets) > _SINGLE_VARIANT_ABOVE:
        return []
    lanes = []
    for idle in (v for v in fleet if v.end is None):
        rest = mission.replace(vehicles=tuple(v for v in fleet if v is not idle))
        pass_radii = visibility_disks(rest).radii
        lanes.append(_Lane(rest, shrink, initial_state(rest, pass_radii, params.loiter_radius),
                           pass_radii, idle))
    return lanes


def _routed_plan(mission: Mission, lane: _Lane, stop: Stop, params: PlannerParams,
                 memo: _Memo) -> _Variant:
    """The lane's routes refined, verified and repaired into a plan of the whole mission
    (with the idle vehicle at its start); InfeasibleError when that fails or leaves the
    accepted coordinates."""
    assert lane.routes is not None
    key = (tuple(v.id for v in lane.mission.vehicles), lane.shrink, lane.routes.orders)
    if key in memo.variants:
        variant = replace(memo.variants[key], routing=lane.routes.stats)
    else:
        variant = _carried_through(lane.mission, lane.initial.copy(), lane.pass_radii,
                                   lane.shrink, lane.routes, stop, params)
        if lane.idle is not None:
            tours = sorted([*variant.tours, Tour(lane.idle.id, np.array([lane.idle.start]))],
                           key=lambda tour: mission.vehicle_index[tour.vehicle_id])
            variant = replace(variant, tours=tours, result=verify(
                mission, {t.vehicle_id: t.points for t in tours}))
        memo.variants[key] = variant
    if not _within_range(variant.tours):
        raise InfeasibleError(
            f"the paths leave the accepted range of +-{MAX_COORDINATE:g} m (turns or loiters "
            "near its edge): move the mission's origin closer to it")
    return variant


def _iterations(rung: int) -> str:
    return f"{rung} iteration" + ("" if rung == 1 else "s")


def _stats(params: PlannerParams, rung: int, lanes: int, variant: _Variant) -> PlannerStats:
    return PlannerStats(params=params, cost_shrink=variant.shrink, variants=lanes,
                        routing=variant.routing, repairs=variant.repairs,
                        growth_rounds=variant.grown, stage="refine-and-repair", wall_s=0.0,
                        rung=rung)


@dataclass
class _Memo:
    """What the rungs of one trajectory share. No stage reads the clock, so refining and
    repairing a routing result, rebalancing and polishing a plan are functions of their
    inputs: a lane that routes as before reuses that work, and a rebalance or polish that its
    budget did not cut short (`budget_limited`) is what any larger one gives."""

    variants: dict[tuple, _Variant] = field(default_factory=dict)
    polishes: dict[tuple, tuple[int | None, PolishResult]] = field(
        default_factory=dict)  # (its iterations, the polish)
    rebalanced: dict[tuple, tuple[int, Rebalanced]] = field(default_factory=dict)  # trials


def _within_range(tours: list[Tour] | tuple[Tour, ...]) -> bool:
    """Whether every path stays within the coordinates the files accept: a plan that leaves
    them could be written but not read back (`verify` would refuse it)."""
    return all(np.abs(tour.points).max() <= MAX_COORDINATE for tour in tours)


def _tours_key(plan: Plan) -> tuple:
    """The plan's paths as a memo key (`_Memo`)."""
    return tuple((tour.vehicle_id, tour.points.tobytes()) for tour in plan.tours)


def _rebalanced(mission: Mission, leading: tuple[Plan, _Lane, DiskState], trials: int,
                stop: Stop, memo: _Memo, loiter_radius: float | None
                ) -> tuple[Plan, DiskState] | None:
    """The plan with targets moved between vehicles (`rebalance`, up to `trials` trials)
    and its disks, or None when no move made it faster; an earlier rung's answer for the same
    plan is reused where it is what this budget gives (see `_Memo`)."""
    best, lane, state = leading
    key = _tours_key(best)
    known = memo.rebalanced.get(key)
    if known is None or (known[0] < trials and known[1].budget_limited):
        orders = [[mission.target_index[t] for t in tour.target_ids] for tour in best.tours]
        memo.rebalanced[key] = (trials, rebalance(
            mission, orders, state, list(best.tours), best.verification, lane.pass_radii, stop,
            trials, chains=len(mission.targets) <= _CHAINS_UP_TO, loiter_radius=loiter_radius))
    balanced = memo.rebalanced[key][1]
    if not balanced.moves or not _within_range(balanced.tours):
        return None
    return replace(best, tours=tuple(balanced.tours), verification=balanced.result,
                   disk_radii=balanced.state.radii.copy(),
                   solver=replace(best.solver, stage="rebalance")), balanced.state


def _polish_stop(stop: Stop, rung: int) -> Stop:
    """The polish's budget at a rung: IPOPT iterations in proportion to it
    (POLISH_ITERATIONS_PER_ITERATION each, at most POLISH_MAX_ITERATIONS), so that a rung
    stays a fixed amount of work; cut only by the run's deadline."""
    return Stop(iterations=min(POLISH_MAX_ITERATIONS, POLISH_ITERATIONS_PER_ITERATION * rung),
                deadline=stop.deadline)


def _polish_final(polished: PolishResult, iterations: int | None) -> bool:
    """Whether no later rung's polish of the same plan can give another result: it was not
    cut short by its budget, or it was not accepted and ran on the largest budget there is,
    `iterations` (every later rung would run the same program on the same budget again)."""
    return not polished.budget_limited or (
        not polished.accepted and iterations == POLISH_MAX_ITERATIONS)


def _polished(mission: Mission, result: Plan, stop: Stop, memo: _Memo) -> PolishResult:
    """`polish`, or an earlier rung's polish of the same plan where that one is what this
    budget would give (see `_Memo`: one not cut short by its budget, or one not accepted on
    the same budget: loiters_mixed #0 ran the same 62 IPOPT iterations again at every rung
    from 200 on, and its 10 s search never ended). Where the earlier polish was cut short by
    its budget and was accepted, this one goes on from its plan rather than from `result`
    again, so that a plan leading for several rungs is polished further at each, not from
    scratch."""
    key = (_tours_key(result), np.asarray(result.disk_radii).tobytes())
    budget, known = memo.polishes.get(key, (None, None))
    if known is not None and (not known.budget_limited or (
            not known.accepted and budget == stop.iterations)):
        return known
    if known is None or not known.accepted:
        polished = polish(mission, result, stop=stop)
    else:
        further = polish(mission, known.plan, stop=stop)
        polished = replace(further, accepted=True, t_f_before=known.t_f_before,
                           iterations=known.iterations + further.iterations,
                           solves=known.solves + further.solves,
                           wall_s=known.wall_s + further.wall_s)
    memo.polishes[key] = (stop.iterations, polished)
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


def _carried_through(mission: Mission, state: DiskState, pass_radii: np.ndarray,
                     shrink: float, routes: Routes, stop: Stop, params: PlannerParams
                     ) -> _Variant:
    """A routing result refined, verified, repaired and grown (repairs always run to a
    verified plan, or to InfeasibleError; each is a checkpoint of the run's deadline)."""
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
        stop.checkpoint()
        repair(mission, state, result, pass_radii)
        tours, result = refine_and_verify(mission, orders, state)
        repairs += 1
    tours, result, grown = grow_surplus(mission, orders, state, tours, result, stop)
    tours, result = trim_loiters(mission, orders, state, tours, result, stop)
    return _Variant(shrink, tours, result, state, routes.stats, repairs, grown)
