"""Closed-loop exploration under uncertainty: fly a plan made on estimates, measure, re-estimate,
steer, re-plan (the paper, Section IV); Monte Carlo over seeds; the output files and plots.

One run:
1. The truth behind each target is drawn from its priors (or read from true_x, true_y, true_k).
2. A plan is made on the current estimates (`tourplan.planner.plan` unless another planner is
   given; with a confidence level, on `conservative_mission` of them).
3. Every step of dt seconds each vehicle moves V dt along its tour. Each waypoint of a tour is
   tied to the target it serves (the nearest of the tour's targets) and moves with that target's
   estimate: the vehicle steers towards estimate + planned offset, which for a waypoint at the
   target is the paper's pursuit law (eq. 65: heading = atan2(B_hat - Y, A_hat - X)).
   Turns are taken as flown by the plan's polyline; the tracking itself does not add a turn
   rate limit.
4. Every vehicle measures every target (`tourplan.estimation`); the filters are updated.
5. When an unsatisfied target's estimate has moved more than `replan_threshold` of its approach
   radius (or its k by that fraction), or a vehicle has finished its tour while some target is
   short by the filter's account, the rest of the mission is re-planned from where the vehicles
   are, with the information still missing. A vehicle stops when the filters say every target
   has what it needs (or goes to its required end point).
The information collected about the TRUE targets is then integrated by `tourplan.verify` on the
flown polylines, never taken from the filters.

Open loop (`closed_loop=False`): the first plan is flown as it is, without steering or
re-planning; that is how a plan's robustness (the success rate of a confidence level) is judged.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import InfeasibleError, InputError
from .estimation import (
    QUANTITIES,
    KalmanBank,
    conservative_mission,
    draw_truth,
    measure,
    step_information,
)
from .mission import Mission
from .outputs import atomic_directory
from .sensing import approach_radius, segment_integrals
from .tours import Plan
from .verify import SATISFACTION_TOLERANCE, Verification, verify

__all__ = [
    "Planner",
    "RunResult",
    "MonteCarloResult",
    "default_planner",
    "true_mission",
    "simulate_run",
    "simulate",
    "simulation_json",
    "estimates_csv",
    "write_simulation",
    "plot_estimates",
    "plot_paths",
    "plot_mission_times",
]

log = logging.getLogger("tourplan")

Planner = Callable[[Mission], Plan]
NOISE_MODELS = ("true", "estimated")
# Estimate histories keep at most this many instants per run (the CSV stays small).
_HISTORY_POINTS = 400
# Steps between two re-plans at least (a re-plan costs a planner call).
_REPLAN_COOLDOWN = 10
# ... and at most about this many re-plans in the planned mission time.
_REPLANS_PER_MISSION = 25


def default_planner(*, time_limit: float = 2.0, iterations: int | None = 200,
                    seed: int = 0) -> Planner:
    """`tourplan.planner.plan` for every (re-)plan. A fixed search budget (`iterations`, the
    default) keeps a seed's simulation reproducible; iterations=None searches by the clock."""
    from .planner import plan

    def planner(mission: Mission) -> Plan:
        return plan(mission, time_limit=time_limit, iterations=iterations, seed=seed)

    return planner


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


@dataclass(frozen=True)
class MonteCarloResult:
    """Runs of one mission over seeds: the first run in full, the success rate and t_f."""

    mission: Mission
    runs: tuple[RunResult, ...]
    settings: dict = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        return float(np.mean([r.ok for r in self.runs]))

    @property
    def mission_times(self) -> np.ndarray:
        return np.array([r.mission_time for r in self.runs])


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
            k=float(max(bank.mean[j, 3], 0.05 * target.k)), info=float(missing[j]),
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
    n, m = len(mission.targets), len(mission.vehicles)
    truth = draw_truth(mission.targets, rng)
    bank = KalmanBank.from_targets(mission.targets)
    required = mission.required
    positions = np.array([v.start for v in mission.vehicles], dtype=float)
    headings = np.array([v.heading if v.heading is not None else math.nan
                         for v in mission.vehicles])
    speeds = np.array([v.speed for v in mission.vehicles])
    gains = np.array([v.gain for v in mission.vehicles])
    index = mission.target_index

    plan = first_plan
    if plan is None:
        plan = planner(conservative_mission(mission, confidence) if confidence else mission)
    planned_time = plan.mission_time
    routes: dict[str, _Route | None] = dict(_routes(plan, mission, index, follow=closed_loop))
    plan_positions, plan_k = bank.positions, bank.mean[:, 3].copy()
    radii = np.array([approach_radius(mission.sensor, t.k, t.info / gains.min())
                      for t in mission.targets])
    if dt is None:
        dt = float(max(0.25 * radii.min(), 1e-3 * mission.scale) / speeds.max())
    max_time = max_time if max_time is not None else 10.0 * planned_time + 100.0 * dt
    flown = [[positions[i].copy()] for i in range(m)]
    flying = np.ones(m, dtype=bool)
    replans, last_replan, t, steps = 0, 0, 0.0, 0
    measured = [1] * m
    observer = np.full(n, -1)
    times, means, variances, observers = [0.0], [bank.mean.copy()], [bank.variance], [
        np.full(n, -1)]
    record_every = max(1, int(planned_time / dt / _HISTORY_POINTS))
    cooldown = max(_REPLAN_COOLDOWN, int(planned_time / dt / _REPLANS_PER_MISSION))
    while flying.any() and t < max_time:
        estimates = bank.positions
        missing = required - bank.z_information
        short = missing > SATISFACTION_TOLERANCE * required
        for i, vehicle in enumerate(mission.vehicles):
            if not flying[i]:
                continue
            route = routes.get(vehicle.id)
            pursue = -1
            if closed_loop and short.any():  # used only once the route is flown
                near = np.hypot(*(estimates - positions[i]).T)
                pursue = int(np.argmin(np.where(short, near, np.inf)))
            passed, still = _fly(positions[i], route, estimates, speeds[i] * dt, pursue)
            if passed:
                step = passed[-1] - (passed[-2] if len(passed) > 1 else positions[i])
                if np.hypot(*step) > 0:
                    headings[i] = math.atan2(step[1], step[0])
                flown[i].extend(passed)
                positions[i] = passed[-1]
            flying[i] = still
        # This step's movement, as straight pieces per vehicle, measured about every target.
        seg_starts, seg_ends, seg_owner = [], [], []
        for i in range(m):
            pieces = np.array(flown[i][measured[i] - 1:])
            measured[i] = len(flown[i])
            if len(pieces) > 1:
                seg_starts.append(pieces[:-1])
                seg_ends.append(pieces[1:])
                seg_owner.extend([i] * (len(pieces) - 1))
        information = np.zeros(n)
        believed = information
        observer = np.full(n, -1)
        if seg_owner:
            a, b = np.vstack(seg_starts), np.vstack(seg_ends)
            owner = np.array(seg_owner)
            per_piece = gains[owner, None] * segment_integrals(
                mission.sensor, a, b, truth[:, 1:3], truth[:, 3])
            per_vehicle = np.zeros((m, n))
            np.add.at(per_vehicle, owner, per_piece)
            information = per_vehicle.sum(axis=0)
            observer = np.where(information > 0, per_vehicle.argmax(axis=0), -1)
            if noise_model == "estimated":
                believed = step_information(mission.sensor, a, b, gains[owner],
                                            bank.positions, np.maximum(bank.mean[:, 3],
                                                                       0.05 * mission.visibility))
        z = measure(truth, information, rng)
        bank.step(dt, z, believed if noise_model == "estimated" else information)
        t += dt
        steps += 1
        if steps % record_every == 0:
            times.append(t)
            means.append(bank.mean.copy())
            variances.append(bank.variance)
            observers.append(observer)
        missing = required - bank.z_information
        short = missing > SATISFACTION_TOLERANCE * required
        if not short.any():
            # Done by the filters' account: vehicles with a required end go there, others stop.
            for i, vehicle in enumerate(mission.vehicles):
                if flying[i] and vehicle.end is None:
                    flying[i] = False
                elif flying[i]:
                    routes[vehicle.id] = _Route(np.array([-1]), np.array([vehicle.end], float))
            continue
        if not closed_loop:
            continue
        estimates = bank.positions
        # A smaller k or a moved target can leave the plan short; a larger k cannot.
        moved = (np.hypot(*(estimates - plan_positions).T) > replan_threshold * radii) | (
            bank.mean[:, 3] < (1.0 - replan_threshold) * plan_k)
        finished = any(flying[i] and (routes.get(v.id) is None
                                      or routes[v.id].aim(estimates) is None)
                       for i, v in enumerate(mission.vehicles))
        if steps - last_replan < cooldown or not ((moved & short).any() or finished):
            continue
        active = np.flatnonzero(flying)
        now, todo = _planning_mission(mission, bank, positions, headings, missing, active,
                                      confidence)
        last_replan = steps
        try:
            replanned = planner(now)
        except InfeasibleError as error:
            log.info("t=%.1f s: re-planning failed (%s); flying on", t, error)
            continue
        routes = _routes(replanned, now, {tt.id: j for tt, j in zip(now.targets, todo,
                                                                    strict=True)},
                         follow=True)
        for i in active:  # a vehicle with nothing left to do stops (or goes to its end)
            vehicle = mission.vehicles[i]
            tour = routes.get(vehicle.id)
            if tour is None or len(tour.anchors) == 0:
                routes.pop(vehicle.id, None)
                flying[i] = vehicle.end is not None and bool(
                    np.hypot(*(positions[i] - vehicle.end)) > 0)
                if flying[i]:
                    routes[vehicle.id] = _Route(np.array([-1]), np.array([vehicle.end], float))
        plan_positions, plan_k = bank.positions, bank.mean[:, 3].copy()
        replans += 1
        log.info("t=%.1f s: re-planned (%d targets left, plan t_f %.1f s)", t, len(todo),
                 replanned.mission_time)
    if steps % record_every:
        times.append(t)
        means.append(bank.mean.copy())
        variances.append(bank.variance)
        observers.append(observer)
    paths = {v.id: np.array(flown[i]) for i, v in enumerate(mission.vehicles)}
    result = verify(true_mission(mission, truth), paths)
    if flying.any():
        log.warning("simulation stopped at the time limit %.1f s with targets short", max_time)
    return RunResult(truth, paths, result, bank.mean.copy(), bank.variance, replans,
                     np.array(times), np.array(means), np.array(variances),
                     np.array(observers), planned_time)


def simulate(mission: Mission, *, runs: int = 1, seed: int = 0, planner: Planner | None = None,
             time_limit: float = 2.0, iterations: int | None = 200, dt: float | None = None,
             closed_loop: bool = True,
             replan_threshold: float = 0.25, noise_model: str = "true",
             confidence: float | None = None,
             on_run: Callable[[int], None] | None = None) -> MonteCarloResult:
    """`runs` seeded missions (run i draws from SeedSequence(seed).spawn(runs)[i], so a seed
    gives the same results on any machine); the first plan, made on the priors, is shared.
    `on_run(i)` is called after each run (for a progress bar)."""
    if runs < 1:
        raise InputError(f"runs must be >= 1, got {runs}", column="runs")
    if confidence is not None and not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must be in (0, 1), got {confidence!r}",
                         column="confidence")
    planner = planner or default_planner(time_limit=time_limit, iterations=iterations, seed=seed)
    started = time.perf_counter()
    first_plan = planner(conservative_mission(mission, confidence) if confidence else mission)
    results = []
    for i, child in enumerate(np.random.SeedSequence(seed).spawn(runs)):
        results.append(simulate_run(
            mission, rng=np.random.default_rng(child), planner=planner, first_plan=first_plan,
            dt=dt, closed_loop=closed_loop, replan_threshold=replan_threshold,
            noise_model=noise_model, confidence=confidence))
        if on_run is not None:
            on_run(i)
    settings = {"runs": runs, "seed": seed, "closed_loop": closed_loop, "dt": dt,
                "replan_threshold": replan_threshold, "noise_model": noise_model,
                "confidence": confidence, "planner_time_limit": time_limit,
                "planner_iterations": iterations,
                "planned_mission_time": first_plan.mission_time,
                "wall_time": time.perf_counter() - started}
    return MonteCarloResult(mission, tuple(results), settings)


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def simulation_json(result: MonteCarloResult) -> dict:
    """The spec's simulation.json object (per-target rows from the first run)."""
    first = result.runs[0]
    times = result.mission_times
    targets = []
    for j, target in enumerate(result.mission.targets):
        targets.append({
            "id": target.id,
            "k_true": float(first.truth[j, 3]), "k_est": float(first.estimate[j, 3]),
            "k_var": float(first.variance[j, 3]),
            "x_true": float(first.truth[j, 1]), "y_true": float(first.truth[j, 2]),
            "x_est": float(first.estimate[j, 1]), "y_est": float(first.estimate[j, 2]),
            "pos_var": float(0.5 * (first.variance[j, 1] + first.variance[j, 2])),
            "collected": _number(first.verification.collected[j]),
            "required": float(first.verification.required[j]),
            "satisfied": bool(first.verification.satisfied[j]),
        })
    nees = np.array([r.normalised_errors.sum() for r in result.runs])
    return {
        "runs": len(result.runs),
        "success_rate": result.success_rate,
        "mission_time": {"mean": float(times.mean()), "p95": float(np.percentile(times, 95)),
                         "min": float(times.min()), "max": float(times.max()),
                         "planned": result.settings.get("planned_mission_time")},
        "replans": {"mean": float(np.mean([r.replans for r in result.runs]))},
        "normalised_error": {"mean": float(nees.mean()),
                             "dof": int((first.history_variance[0] > 0).sum())},
        "targets": targets,
        "settings": result.settings,
    }


def estimates_csv(result: MonteCarloResult) -> str:
    """run,vehicle,target,t,quantity,estimate,variance: each run's estimate histories; vehicle
    is the one that learnt most about the target in that step (empty before any)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["run", "vehicle", "target", "t", "quantity", "estimate", "variance"])
    vehicle_ids = [v.id for v in result.mission.vehicles]
    for run, r in enumerate(result.runs):
        for h, t in enumerate(r.history_times):
            for j, target in enumerate(result.mission.targets):
                who = r.history_observer[h, j]
                name = vehicle_ids[who] if who >= 0 else ""
                for q, quantity in enumerate(QUANTITIES):
                    writer.writerow([run, name, target.id, f"{t:.6g}", quantity,
                                     repr(float(r.history_mean[h, j, q])),
                                     repr(float(r.history_variance[h, j, q]))])
    return buffer.getvalue()


def plot_estimates(run: RunResult, mission: Mission, path: Path) -> None:
    """Estimate minus truth with 2-sigma bands over time, one panel per quantity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {"z": "Z (target state)", "x": "A (x position), m", "y": "B (y position), m",
              "k": "k (visibility)"}
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for q, (ax, quantity) in enumerate(zip(axes, QUANTITIES, strict=True)):
        for j, target in enumerate(mission.targets):
            error = run.history_mean[:, j, q] - run.truth[j, q]
            band = 2.0 * np.sqrt(run.history_variance[:, j, q])
            (line,) = ax.plot(run.history_times, error, lw=1, label=target.id)
            ax.fill_between(run.history_times, -band, band, color=line.get_color(), alpha=0.12)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(f"error in {labels[quantity]}")
    axes[0].set_title("Estimate - truth, with 2-sigma bands (run 0)")
    axes[-1].set_xlabel("t, s")
    if len(mission.targets) <= 12:
        axes[0].legend(fontsize="small", ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_paths(run: RunResult, mission: Mission, path: Path) -> None:
    """Flown paths, prior and final estimates and the true targets, with 2-sigma circles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 7))
    for vehicle_id, points in run.paths.items():
        ax.plot(points[:, 0], points[:, 1], lw=1.2, label=f"path {vehicle_id}")
    ax.scatter(mission.positions[:, 0], mission.positions[:, 1], marker="x", c="grey",
               label="prior estimate")
    ax.scatter(run.estimate[:, 1], run.estimate[:, 2], marker="+", c="tab:blue", s=60,
               label="final estimate")
    colours = np.where(run.verification.satisfied, "tab:green", "tab:red")
    ax.scatter(run.truth[:, 1], run.truth[:, 2], marker="o", facecolors="none",
               edgecolors=colours, s=50, label="true target (red: short)")
    radius = 2.0 * np.sqrt(0.5 * (run.variance[:, 1] + run.variance[:, 2]))
    for j, target in enumerate(mission.targets):
        if radius[j] > 0:
            ax.add_patch(plt.Circle(run.estimate[j, 1:3], radius[j], fill=False, lw=0.5,
                                    color="tab:blue"))
        ax.annotate(target.id, run.truth[j, 1:3], fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_title(f"Simulated mission (run 0): t_f = {run.mission_time:.1f} s, "
                 f"{int(run.verification.satisfied.sum())}/{len(mission.targets)} satisfied")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_mission_times(result: MonteCarloResult, path: Path) -> None:
    """The t_f distribution over the runs, with the planned t_f."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    times = result.mission_times
    ax.hist(times, bins=max(5, min(40, len(times) // 3)), color="tab:blue", alpha=0.7)
    planned = result.settings.get("planned_mission_time")
    if planned is not None:
        ax.axvline(planned, color="k", ls="--", label=f"planned t_f {planned:.1f} s")
    ax.axvline(np.percentile(times, 95), color="tab:red", ls=":", label="95th percentile")
    ax.set_xlabel("t_f, s")
    ax.set_ylabel("runs")
    ax.set_title(f"{len(times)} runs: success rate {100 * result.success_rate:.1f} %")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_simulation(result: MonteCarloResult, out_dir: str | Path, *,
                     pictures: bool = True) -> Path:
    """simulation.json, estimates.csv and the plots (estimates.png, paths.png,
    mission_times.png), written atomically."""
    with atomic_directory(out_dir) as staging:
        (staging / "simulation.json").write_text(
            json.dumps(simulation_json(result), indent=2) + "\n", encoding="utf-8")
        (staging / "estimates.csv").write_text(estimates_csv(result), encoding="utf-8")
        if pictures:
            plot_estimates(result.runs[0], result.mission, staging / "estimates.png")
            plot_paths(result.runs[0], result.mission, staging / "paths.png")
            plot_mission_times(result, staging / "mission_times.png")
    return Path(out_dir)
