"""Closed-loop exploration under uncertainty: fly a plan made on estimates, measure, re-estimate,
steer, re-plan (the paper, Section IV).

One run:
1. The truth behind each target is drawn from its priors (or read from true_x, true_y, true_k).
2. A plan is made on the current estimates (`tourplan.planner.plan` unless another planner is
   given; with a confidence level, on `conservative_mission` of them).
3. Flight step: every dt seconds each vehicle moves V dt along its tour. Each waypoint of a
   tour is tied to the target it serves (the nearest of the tour's targets) and moves with that
   target's estimate: the vehicle steers towards estimate + planned offset, which for a
   waypoint at the target is the paper's pursuit law (eq. 65: heading = atan2(B_hat - Y,
   A_hat - X)). Turns are taken as flown by the plan's polyline; the tracking itself does not
   add a turn rate limit.
4. Estimation step: every vehicle measures every target (`tourplan.estimation`); the filters
   are updated.
5. Re-planning: when an unsatisfied target's estimate has moved more than `replan_threshold`
   of its approach radius (or its k by that fraction), or a vehicle has finished its tour
   while some target is short by the filter's account, the rest of the mission is re-planned
   from where the vehicles are, with the information still missing. A vehicle stops when the
   filters say every target has what it needs (or goes to its required end point).
The information collected about the TRUE targets is then integrated by `tourplan.verify` on the
flown polylines, never taken from the filters.

Open loop (`closed_loop=False`): the first plan is flown as it is, without steering or
re-planning; that is how a plan's robustness (the success rate of a confidence level) is judged.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InfeasibleError, InputError
from ..estimation import KalmanBank, conservative_mission, draw_truth, measure, step_information
from ..mission import Mission
from ..sensing import approach_radius, segment_integrals
from ..tours import Plan
from ..verification import SATISFACTION_TOLERANCE, Verification, verify

__all__ = ["Planner", "NOISE_MODELS", "RunResult", "true_mission", "simulate_run"]

log = logging.getLogger("tourplan")

Planner = Callable[[Mission], Plan]
NOISE_MODELS = ("true", "estimated")
# An estimate of k is never taken below this fraction of the prior's (a filter's early
# estimates can swing towards 0, where planning and the noise model both break down).
K_FLOOR = 0.05
# Estimate histories keep at most this many instants per run (the CSV stays small).
_HISTORY_POINTS = 400
# Steps between two re-plans at least (a re-plan costs a planner call).
_REPLAN_COOLDOWN = 10
# ... and at most about this many re-plans in the planned mission time.
_REPLANS_PER_MISSION = 25


def true_mission(mission: Mission, truth: np.ndarray) -> Mission:
    """The mission with every target at its true position and visibility (requirements kept)."""
    targets = tuple(replace(t, x=float(a), y=float(b), k=float(k), sigma_pos=0.0, sigma_k=0.0)
                    for t, (_, a, b, k) in zip(mission.targets, truth, strict=True))
    return mission.replace(targets=targets)


@dataclass(frozen=True)
class RunResult:
    """One simulated mission: the truth, the flown paths, what they collected about the TRUE
    targets (by `verify`), the final estimates and their variances, and the histories."""

    truth: np.ndarray  # (n, 4) Z, A, B, k
    paths: dict[str, np.ndarray]
    verification: Verification
    estimate: np.ndarray  # (n, 4)
    variance: np.ndarray  # (n, 4)
    replans: int
    history_times: np.ndarray  # (H,)
    history_mean: np.ndarray  # (H, n, 4)
    history_variance: np.ndarray  # (H, n, 4)
    history_observer: np.ndarray  # (H, n) index of the vehicle that learnt most, -1 for none
    planned_mission_time: float

    @property
    def ok(self) -> bool:
        return self.verification.ok

    @property
    def mission_time(self) -> float:
        return self.verification.mission_time

    @property
    def normalised_errors(self) -> np.ndarray:
        """(n, 4) (estimate - truth)^2 / variance (0 where a quantity is known exactly)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            value = (self.estimate - self.truth) ** 2 / self.variance
        return np.where(self.variance > 0, value, 0.0)


@dataclass
class _Route:
    """A vehicle's waypoints: fixed (target -1) or offsets from a target's estimate."""

    anchors: np.ndarray  # (p,) target index or -1
    offsets: np.ndarray  # (p, 2)
    index: int = 0

    def aim(self, positions: np.ndarray) -> np.ndarray | None:
        if self.index >= len(self.anchors):
            return None
        j = self.anchors[self.index]
        return self.offsets[self.index] + (positions[j] if j >= 0 else 0.0)


def _routes(plan: Plan, mission: Mission, index: dict[str, int], *, follow: bool
            ) -> dict[str, _Route]:
    """Routes from a plan: each waypoint after the start tied to the nearest target its tour
    serves (or fixed: without `follow`, for a required end point, or for a tour serving none)."""
    routes = {}
    ends = {v.id: v.end for v in mission.vehicles}
    for tour in plan.tours:
        points = np.asarray(tour.points)[1:]
        anchors = np.full(len(points), -1)
        offsets = points.copy()
        served = [mission.target_index[t] for t in tour.target_ids if t in mission.target_index]
        if follow and served and len(points):
            centres = mission.positions[served]
            nearest = np.argmin(np.hypot(*(points[:, None, :] - centres[None]).transpose(2, 0, 1)),
                                axis=1)
            anchors = np.array([index[mission.targets[served[i]].id] for i in nearest])
            offsets = points - centres[nearest]
            if ends[tour.vehicle_id] is not None:
                anchors[-1], offsets[-1] = -1, points[-1]
        routes[tour.vehicle_id] = _Route(anchors, offsets)
    return routes


def _fly(position: np.ndarray, route: _Route | None, estimates: np.ndarray, distance: float,
         pursue: int) -> tuple[list[np.ndarray], bool]:
    """Move up to `distance` along the route (waypoints are reached exactly, so corners are
    flown as planned); with no route left, pursue target `pursue` (>= 0) through its estimate.
    Returns the points passed and whether the vehicle is still flying."""
    points = []
    here = position.copy()
    while distance > 1e-12:
        aim = route.aim(estimates) if route is not None else None
        if aim is None:
            if pursue < 0:
                return points, False
            aim = estimates[pursue]
            gap = float(np.hypot(*(aim - here)))
            if gap <= 1e-12:  # on the estimate: keep going the way we came
                heading = (here - position) if points else np.array([1.0, 0.0])
                heading = heading / max(float(np.hypot(*heading)), 1e-300)
                here = here + distance * heading
            else:
                here = here + distance * (aim - here) / gap if gap > distance else (
                    aim + (distance - gap) * (aim - here) / gap)
            points.append(here)
            return points, True
        gap = float(np.hypot(*(aim - here)))
        if gap <= distance:
            here = aim.astype(float)
            distance -= gap
            route.index += 1
            if gap > 0:
                points.append(here)
        else:
            here = here + distance * (aim - here) / gap
            points.append(here)
            distance = 0.0
    return points, True


def _planning_mission(mission: Mission, bank: KalmanBank, positions: np.ndarray,
                      headings: np.ndarray, missing: np.ndarray, active: np.ndarray,
                      confidence: float | None) -> tuple[Mission, list[int]]:
    """The mission still to do, on the current estimates: targets short of their requirement
    (asking for what is missing), the vehicles still flying where they are now. Returns it and
    the indices of its targets in the full mission."""
    todo = [j for j in range(len(mission.targets))
            if missing[j] > SATISFACTION_TOLERANCE * mission.targets[j].info]
    variance = bank.variance
    targets = []
    for j in todo:
        target = mission.targets[j]
        targets.append(replace(
            target, x=float(bank.mean[j, 1]), y=float(bank.mean[j, 2]),
            k=float(max(bank.mean[j, 3], K_FLOOR * target.k)), info=float(missing[j]),
            sigma_pos=float(math.sqrt(max(0.0, 0.5 * (variance[j, 1] + variance[j, 2])))),
            sigma_k=float(math.sqrt(max(0.0, variance[j, 3]))),
            true_x=None, true_y=None, true_k=None))
    vehicles = tuple(
        replace(v, x=float(p[0]), y=float(p[1]),
                heading=float(h) if (v.turn_radius > 0 and math.isfinite(h)) else v.heading)
        for v, p, h in zip([mission.vehicles[i] for i in active], positions[active],
                           headings[active], strict=True))
    now = mission.replace(targets=tuple(targets), vehicles=vehicles)
    if confidence is not None:
        now = conservative_mission(now, confidence)
    return now, todo


class _Fleet:
    """The vehicles during a run: where they are and head, what they have flown (and how much
    of it the sensors have already measured), which still fly, and the routes they follow."""

    def __init__(self, mission: Mission, routes: dict[str, _Route]) -> None:
        self.mission = mission
        self.positions = np.array([v.start for v in mission.vehicles], dtype=float)
        self.headings = np.array([v.heading if v.heading is not None else math.nan
                                  for v in mission.vehicles])
        self.speeds = np.array([v.speed for v in mission.vehicles])
        self.gains = np.array([v.gain for v in mission.vehicles])
        self.flown = [[p.copy()] for p in self.positions]
        self.measured = [1] * len(mission.vehicles)
        self.flying = np.ones(len(mission.vehicles), dtype=bool)
        self.routes: dict[str, _Route | None] = dict(routes)

    def fly(self, estimates: np.ndarray, short: np.ndarray, dt: float, *,
            closed_loop: bool) -> None:
        """The flight step: each flying vehicle moves V dt along its route; in closed loop, a
        vehicle whose route is flown pursues the nearest target still short."""
        for i, vehicle in enumerate(self.mission.vehicles):
            if not self.flying[i]:
                continue
            pursue = -1
            if closed_loop and short.any():  # used only once the route is flown
                near = np.hypot(*(estimates - self.positions[i]).T)
                pursue = int(np.argmin(np.where(short, near, np.inf)))
            passed, still = _fly(self.positions[i], self.routes.get(vehicle.id), estimates,
                                 self.speeds[i] * dt, pursue)
            if passed:
                step = passed[-1] - (passed[-2] if len(passed) > 1 else self.positions[i])
                if np.hypot(*step) > 0:
                    self.headings[i] = math.atan2(step[1], step[0])
                self.flown[i].extend(passed)
                self.positions[i] = passed[-1]
            self.flying[i] = still

    def unmeasured_pieces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The straight pieces flown since the last call (starts, ends, vehicle index), or
        None when nobody moved."""
        starts, ends, owners = [], [], []
        for i, flown in enumerate(self.flown):
            pieces = np.array(flown[self.measured[i] - 1:])
            self.measured[i] = len(flown)
            if len(pieces) > 1:
                starts.append(pieces[:-1])
                ends.append(pieces[1:])
                owners.extend([i] * (len(pieces) - 1))
        if not owners:
            return None
        return np.vstack(starts), np.vstack(ends), np.array(owners)

    def head_home(self, i: int) -> None:
        """Vehicle i flies straight to its required end point (or stops, having none or being
        there)."""
        vehicle = self.mission.vehicles[i]
        self.routes.pop(vehicle.id, None)
        self.flying[i] = vehicle.end is not None and bool(
            np.hypot(*(self.positions[i] - vehicle.end)) > 0)
        if self.flying[i]:
            self.routes[vehicle.id] = _Route(np.array([-1]), np.array([vehicle.end], float))

    def route_flown(self, estimates: np.ndarray) -> bool:
        """Whether some vehicle still flying has no waypoint left."""
        return any(self.flying[i] and (self.routes.get(v.id) is None
                                       or self.routes[v.id].aim(estimates) is None)
                   for i, v in enumerate(self.mission.vehicles))

    def paths(self) -> dict[str, np.ndarray]:
        return {v.id: np.array(self.flown[i]) for i, v in enumerate(self.mission.vehicles)}


def _sense(mission: Mission, fleet: _Fleet, truth: np.ndarray, bank: KalmanBank,
           noise_model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What this step's flight tells the filters: the nats collected about each TRUE target,
    the nats the filters take them to be worth (the same, unless the noise model is
    "estimated": then computed from their own estimates), and per target the vehicle that
    learnt most (-1 for none)."""
    n = len(mission.targets)
    pieces = fleet.unmeasured_pieces()
    if pieces is None:
        return np.zeros(n), np.zeros(n), np.full(n, -1)
    starts, ends, owner = pieces
    per_piece = fleet.gains[owner, None] * segment_integrals(
        mission.sensor, starts, ends, truth[:, 1:3], truth[:, 3])
    per_vehicle = np.zeros((len(mission.vehicles), n))
    np.add.at(per_vehicle, owner, per_piece)
    information = per_vehicle.sum(axis=0)
    observer = np.where(information > 0, per_vehicle.argmax(axis=0), -1)
    believed = information
    if noise_model == "estimated":
        believed = step_information(mission.sensor, starts, ends, fleet.gains[owner],
                                    bank.positions,
                                    np.maximum(bank.mean[:, 3], K_FLOOR * mission.visibility))
    return information, believed, observer


class _History:
    """The filters' estimates at every `every`-th step (and at the start and the end)."""

    def __init__(self, bank: KalmanBank, every: int) -> None:
        self.every = every
        self.times, self.means, self.variances = [0.0], [bank.mean.copy()], [bank.variance]
        self.observers = [np.full(len(bank.mean), -1)]

    def record(self, t: float, bank: KalmanBank, observer: np.ndarray) -> None:
        self.times.append(t)
        self.means.append(bank.mean.copy())
        self.variances.append(bank.variance)
        self.observers.append(observer)


class _Replanning:
    """When the closed loop re-plans, and the re-plan itself."""

    def __init__(self, bank: KalmanBank, radii: np.ndarray, *, planner: Planner,
                 threshold: float, cooldown: int, confidence: float | None) -> None:
        self.radii = radii  # the targets' approach radii: how far an estimate may move
        self.planner, self.threshold, self.cooldown = planner, threshold, cooldown
        self.confidence = confidence
        self.count, self.last = 0, 0
        self._planned_on(bank)

    def _planned_on(self, bank: KalmanBank) -> None:
        self.positions, self.k = bank.positions, bank.mean[:, 3].copy()

    def due(self, bank: KalmanBank, short: np.ndarray, fleet: _Fleet, steps: int) -> bool:
        """After the cooldown: a short target's estimate moved (or its k dropped) by the
        threshold since the last plan, or a vehicle still flying has flown its route."""
        if steps - self.last < self.cooldown:
            return False
        estimates = bank.positions
        # A smaller k or a moved target can leave the plan short; a larger k cannot.
        moved = (np.hypot(*(estimates - self.positions).T) > self.threshold * self.radii) | (
            bank.mean[:, 3] < (1.0 - self.threshold) * self.k)
        return bool((moved & short).any()) or fleet.route_flown(estimates)

    def replan(self, mission: Mission, fleet: _Fleet, bank: KalmanBank, missing: np.ndarray,
               steps: int, t: float) -> None:
        """Plan what is still missing from where the flying vehicles are, and give them the
        new routes (an infeasible re-plan leaves the old ones)."""
        active = np.flatnonzero(fleet.flying)
        now, todo = _planning_mission(mission, bank, fleet.positions, fleet.headings, missing,
                                      active, self.confidence)
        self.last = steps
        try:
            replanned = self.planner(now)
        except InfeasibleError as error:
            log.info("t=%.1f s: re-planning failed (%s); flying on", t, error)
            return
        fleet.routes = _routes(replanned, now, {target.id: j for target, j in
                                                zip(now.targets, todo, strict=True)},
                               follow=True)
        for i in active:  # a vehicle with nothing left to do stops (or goes to its end)
            tour = fleet.routes.get(mission.vehicles[i].id)
            if tour is None or len(tour.anchors) == 0:
                fleet.head_home(i)
        self._planned_on(bank)
        self.count += 1
        log.info("t=%.1f s: re-planned (%d targets left, plan t_f %.1f s)", t, len(todo),
                 replanned.mission_time)


def simulate_run(mission: Mission, *, rng: np.random.Generator, planner: Planner,
                 first_plan: Plan | None = None, dt: float | None = None,
                 closed_loop: bool = True, replan_threshold: float = 0.25,
                 noise_model: str = "true", confidence: float | None = None,
                 max_time: float | None = None) -> RunResult:
    """One closed-loop (or open-loop) mission with noisy measurements; see the module docstring.

    `first_plan` (made on the priors) may be shared by the runs of a Monte Carlo study.
    `noise_model`: "true" (the paper: the filters know R_v at the true range and k) or
    "estimated" (they compute it from their own estimates, as a real vehicle must).
    """
    if noise_model not in NOISE_MODELS:
        raise InputError(f"noise_model must be one of {NOISE_MODELS}, got {noise_model!r}")
    if replan_threshold <= 0:
        raise InputError("replan_threshold must be > 0")
    truth = draw_truth(mission.targets, rng)
    bank = KalmanBank.from_targets(mission.targets)
    required = mission.required
    plan = first_plan
    if plan is None:
        plan = planner(conservative_mission(mission, confidence) if confidence else mission)
    planned_time = plan.mission_time
    fleet = _Fleet(mission, _routes(plan, mission, mission.target_index, follow=closed_loop))
    gain = min(v.gain for v in mission.vehicles)
    radii = np.array([approach_radius(mission.sensor, t.k, t.info / gain)
                      for t in mission.targets])
    if dt is None:
        dt = float(max(0.25 * radii.min(), 1e-3 * mission.scale) / fleet.speeds.max())
    replanning = _Replanning(bank, radii, planner=planner, threshold=replan_threshold,
                             cooldown=max(_REPLAN_COOLDOWN,
                                          int(planned_time / dt / _REPLANS_PER_MISSION)),
                             confidence=confidence)
    max_time = max_time if max_time is not None else 10.0 * planned_time + 100.0 * dt
    history = _History(bank, every=max(1, int(planned_time / dt / _HISTORY_POINTS)))
    t, steps = 0.0, 0
    observer = np.full(len(mission.targets), -1)
    while fleet.flying.any() and t < max_time:
        short = required - bank.z_information > SATISFACTION_TOLERANCE * required
        fleet.fly(bank.positions, short, dt, closed_loop=closed_loop)
        information, believed, observer = _sense(mission, fleet, truth, bank, noise_model)
        bank.step(dt, measure(truth, information, rng), believed)
        t += dt
        steps += 1
        if steps % history.every == 0:
            history.record(t, bank, observer)
        missing = required - bank.z_information
        short = missing > SATISFACTION_TOLERANCE * required
        if not short.any():
            # Done by the filters' account: vehicles with a required end go there, others stop.
            for i, vehicle in enumerate(mission.vehicles):
                if fleet.flying[i] and vehicle.end is None:
                    fleet.flying[i] = False
                elif fleet.flying[i]:
                    fleet.routes[vehicle.id] = _Route(np.array([-1]),
                                                      np.array([vehicle.end], float))
        elif closed_loop and replanning.due(bank, short, fleet, steps):
            replanning.replan(mission, fleet, bank, missing, steps, t)
    if steps % history.every:
        history.record(t, bank, observer)
    paths = fleet.paths()
    result = verify(true_mission(mission, truth), paths)
    if fleet.flying.any():
        log.warning("simulation stopped at the time limit %.1f s with targets short", max_time)
    return RunResult(truth, paths, result, bank.mean.copy(), bank.variance, replanning.count,
                     np.array(history.times), np.array(history.means),
                     np.array(history.variances), np.array(history.observers), planned_time)
