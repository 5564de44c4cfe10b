"""Polish: a verified plan's turning points re-optimised against the information yields.

The planner places turning points inside proxy disks by minimising length and then shrinks
disks until the integrator agrees; a disk is a guess at how close one vehicle must pass, and
passes of neighbours and of other vehicles are ignored when it is drawn. Here the visiting
orders stay fixed and the turning points (the last one is a free-end tour's end) move in one
nonlinear program whose constraints are the information itself:

    minimise   tau + IDLE_WEIGHT * mean_v(t_v)         (in units of the input's t_f)
    subject to tau >= t_v = L_v / V_v                   for every vehicle
               c_j * sum_v gain_v * I_vj >= 1 + margin  (I_vj / required_j, all legs of all
                                                         vehicles: shared passes count)

with the yields of `tourplan.nlp.summed_yields` (exact derivatives, the rate's r -> 0
singularity smoothed at eps_j = REGULARISATION x min(k_j, pass radius_j), as the baseline
does), saturated in logarithms (see _Program), solved by IPOPT with a limited-memory Hessian
inside a trust region, from the planner's points. Loiters stay fixed circles whose length and
information are constants. Turn-radius vehicles are optimised as free-turn polylines and then
fly Dubins curves through their points (`tourplan.geometry.tour_path`); the curves' extra length
enters the next solve as a constant. c_j is 1, except where the plan is tight (there it starts
at verified / model); when the flown paths collect less than the model says (Dubins curves, the
shannon quadrature, pruned pairs), c_j becomes verified / model and the program is solved
again (defect correction). Each solve offers its last iterate and the model-feasible iterate
of least objective it passed (IPOPT's iterates are not feasible in turn, `_Watcher`). The
integrator is the only judge: a result is kept only when it verifies and its t_f is below the
input's, so a failed or stalled solve never costs a plan.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, fields, replace

import numpy as np
from scipy import sparse

from ..geometry import circle_arc, loiter_runs, pass_radii, path_length, tour_path
from ..mission import Mission
from ..nlp import StopCallback, ca, regularisation, summed_yields
from ..sensing import segment_integrals
from ..stop import Stop
from ..tours import Plan, Tour, make_plan
from ..verification import collected_information

__all__ = ["PolishResult", "polish"]

log = logging.getLogger("tourplan")

# Weight of the mean vehicle time beside tau: without it a vehicle that does not finish last
# has no reason to stop early, and its points drift.
IDLE_WEIGHT = 0.1
# Solves at most: each from where the one before ended, while t_f falls by more than _GAIN
# or (after paths that do not verify) with requirements corrected by what they collect.
_SOLVES = 5
_GAIN = 1e-3
# The starting correction c_j = verified / model of a tight target makes up for at most this
# much: the rate's regularisation costs a pass at the pass radius about 1.5e-4.
_START_CORRECTION = 1e-3
# IPOPT iterations of one solve when only the clock bounds the polish.
_SOLVE_ITERATIONS = 500
# Leg lengths are sqrt(|dx|^2 + delta^2), delta in units of the length scale: smooth where
# two points merge (one pass serving two targets), and off by delta at most.
_LEG_SMOOTHING = 1e-5
# A leg-target pair enters the program when the leg is nearer the target than this many of
# max(k_j, pass radius_j) or collects at least _PAIR_FLOOR of its requirement; elsewhere its
# yield at the plan's points is a constant (the far field). Keeping every pair of a
# 30-target, 3-vehicle mission (about 1,000) made its Jacobian 5 times larger for the same
# polish.
_PAIR_REACH = 6.0
_PAIR_FLOOR = 1e-6
# Collected / required beyond about this much no longer moves the constraints (see _Program).
_SATURATION = 10.0
# Each solve keeps every point within this many length units (the input's t_f times the
# fastest speed) of where it started: a trust region against Newton steps that would carry a
# tour across the mission, from where IPOPT does not come back. The variables are the points'
# displacements from the plan in units of this box (see _Program).
_TRUST_BOX = 0.1
_IPOPT = {"ipopt.hessian_approximation": "limited-memory", "ipopt.print_level": 0,
          "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-6,
          "ipopt.constr_viol_tol": 1e-9, "ipopt.acceptable_tol": 1.0,
          "ipopt.acceptable_iter": 10, "ipopt.acceptable_obj_change_tol": 1e-5,
          "ipopt.acceptable_constr_viol_tol": 1e-5}


@dataclass(frozen=True)
class PolishResult:
    """What a polish did: the plan (the input itself unless the polish was accepted), IPOPT's
    status of the last solve, and the verified t_f before and after."""

    plan: Plan
    accepted: bool
    status: str  # IPOPT's return status, "error: ..." or "nothing to move"
    t_f_before: float
    t_f_after: float
    iterations: int  # IPOPT iterations, over all solves
    solves: int
    wall_s: float  # 0 under an iteration budget alone (the clock is not read)
    # Whether the budget may have ended it: False when every solve had its full
    # _SOLVE_ITERATIONS and no clock, so that any larger iteration budget does the same.
    budget_limited: bool = True

    def stats(self) -> dict:
        """The record without the plan, for plan.json's solver section."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "plan"}


@dataclass
class _Layout:
    """One vehicle's tour as the program sees it: turning points (free unless loitered) with
    their loiters (centre, radius, sweep) in the form `refine.tour_path` takes."""

    points: np.ndarray  # (p, 2) turning points; loitered ones are the circle's entry
    loiters: list[tuple[np.ndarray, float, float] | None]

    @property
    def free(self) -> np.ndarray:
        return np.array([loiter is None for loiter in self.loiters], dtype=bool)


def polish(mission: Mission, plan: Plan, *, stop: Stop, margin: float = 1e-4) -> PolishResult:
    """The plan with its turning points re-optimised on the true objective (min-max time
    under the information constraints), or the plan unchanged when that does not verify
    faster. IPOPT's iterations and wall time come out of `stop` (an iteration budget alone
    sets no wall limit: the result then does not depend on the machine's load)."""
    clocked = stop.clocked
    began = time.perf_counter() if clocked else 0.0
    before = plan.mission_time
    layouts = [_layout(mission, tour) for tour in plan.tours]

    def result(best: Plan, status: str, iterations: int, solves: int) -> PolishResult:
        wall = time.perf_counter() - began if clocked else 0.0
        limited = clocked or stop.remaining_iterations() < _SOLVE_ITERATIONS
        record = PolishResult(best, best is not plan, status, before, best.mission_time,
                              iterations, solves, wall, limited)
        if best is not plan:
            record = replace(record, plan=make_plan(
                mission, best.tours, clusters=plan.clusters, disk_radii=plan.disk_radii,
                solver=plan.solver, bound=plan.bound))
        log.info("polish: %s, t_f %.6g -> %.6g s in %d IPOPT iterations", status, before,
                 record.t_f_after, iterations)
        return record

    if before <= 0 or not any(layout.free.any() for layout in layouts):
        return result(plan, "nothing to move", 0, 0)
    best, status, iterations, solves = _descend(mission, plan, layouts, stop, margin)
    return result(best, status, iterations, solves)


def _descend(mission: Mission, plan: Plan, layouts: list[_Layout], stop: Stop,
             margin: float) -> tuple[Plan, str, int, int]:
    """Solves from the plan's points, each from the best verified point so far (a new trust
    region), while they gain; a solve whose paths do not verify is followed by one with
    corrected requirements. Returns the best plan (the input when none verified faster), the
    last IPOPT status, and the iterations and solves spent."""
    try:
        program = _Program(mission, plan, layouts, margin=margin, stop=stop)
    except _OutOfTime:
        return plan, "out of time while building the program", 0, 0
    except RuntimeError as error:
        return plan, f"error: {error}", 0, 0
    best, status, iterations, solves = plan, "not solved", 0, 0
    x = start = program.x0
    # The regularised model undercounts passes: where the plan is tight, start from what it
    # really collects, so that its points are (nearly) feasible in the program.
    verified = plan.verification
    correction = np.where(verified.ratios < 1 + 10 * margin, np.clip(
        verified.collected / np.maximum(program.collected(x), 1e-300), 1.0,
        1.0 + _START_CORRECTION), 1.0)
    overhead = program.overhead(x, verified.path_lengths)
    for _ in range(_SOLVES):
        allowed = stop.grant(min(_SOLVE_ITERATIONS, stop.remaining_iterations()))
        seconds = stop.remaining_seconds()
        if allowed == 0 or seconds <= 0:
            break
        try:
            x, watched, status, used = program.solve(
                start, correction, overhead, max_iter=allowed,
                max_wall_time=seconds if stop.clocked else None, stop=stop)
        except RuntimeError as error:  # IPOPT could not even start: keep what we have
            return best, f"error: {error}", iterations, solves
        stop.checkpoint()  # a solve that a deadline ended is abandoned, not used
        iterations += used
        solves += 1
        candidate = make_plan(mission, program.tours(x, plan.tours))
        if watched is not None:
            # IPOPT's iterates are not feasible in turn: a solve can pass a faster feasible
            # point and end at an infeasible one (dense200 #0: 500 iterations ended short of
            # a target, where 100 ended 2.3 % faster).
            earlier = make_plan(mission, program.tours(watched, plan.tours))
            if earlier.ok and (not candidate.ok
                               or earlier.mission_time < candidate.mission_time):
                candidate, x = earlier, watched
        overhead = program.overhead(x, candidate.verification.path_lengths)
        log.debug("polish: solve %d, %s after %d iterations: vehicle times %s s (model %s), "
                  "worst margin %.3g", solves, status, used,
                  np.round(candidate.verification.path_times, 4),
                  np.round(x[-1] * program.time, 4), candidate.verification.worst_margin)
        if candidate.ok:
            gained = candidate.mission_time < best.mission_time * (1 - _GAIN)
            if candidate.mission_time < best.mission_time:
                best = candidate
            if not gained:
                break
            start = x
            continue
        # The flown paths collect less than the model says: ask that much more of the model
        # (c_j = verified / model there), from where this solve ended.
        model = program.collected(x)
        short = ~candidate.verification.satisfied
        verified_share = candidate.verification.collected / np.maximum(model, 1e-300)
        correction[short] = np.clip(np.minimum(correction, verified_share)[short]
                                    * (1 - 10 * margin), 0.5, None)
        start = x
    return best, status, iterations, solves


def _layout(mission: Mission, tour: Tour) -> _Layout:
    """The tour's turning points and loiters, read back from its polyline.

    Free-turn tours fly straight between their turning points, so every vertex that is not on
    a loiter circle is one. Turn-radius tours fly Dubins curves through theirs: each target the
    tour serves is assigned, in visiting order, to one of its vertices (the nearest, keeping
    the order)."""
    vehicle = mission.vehicles[mission.vehicle_index[tour.vehicle_id]]
    points = np.asarray(tour.points, dtype=float)
    last = len(points) - (vehicle.end is not None and len(points) > 1)
    served = [mission.target_index[t] for t in tour.target_ids]
    runs = loiter_runs(points[:last], mission.positions[served]) if served else []
    if vehicle.turn_radius <= 0:
        turning, loiters, i = [], [], 1
        for first, final, loiter, _ in runs + [(last, last, None, None)]:
            turning.extend(points[i:first])
            loiters.extend([None] * (first - i))
            if loiter is not None:
                turning.append(points[first])
                loiters.append(loiter)
            i = final + 1
        return _Layout(np.array(turning, dtype=float).reshape(-1, 2), loiters)
    # Targets between loiters go to vertices between them, in order.
    turning, loiters, i = [], [], 1
    pending: list[int] = []
    run_of = {served[run[3]]: run[:3] for run in runs}
    for j in served:
        run = run_of.pop(j, None)
        if run is None:
            pending.append(j)
            continue
        first, final, loiter = run
        chosen = _assign(points[i:first], mission.positions[pending])
        turning.extend(chosen)
        loiters.extend([None] * len(chosen))
        turning.append(points[first])
        loiters.append(loiter)
        pending, i = [], final + 1
    chosen = _assign(points[i:last], mission.positions[pending])
    turning.extend(chosen)
    loiters.extend([None] * len(chosen))
    return _Layout(np.array(turning, dtype=float).reshape(-1, 2), loiters)


def _assign(vertices: np.ndarray, targets: np.ndarray) -> list[np.ndarray]:
    """One vertex per target, in order (indices non-decreasing), minimising the summed
    distance (dynamic programming); consecutive targets on one vertex share one point."""
    if not len(targets):
        return []
    if not len(vertices):
        return [t.copy() for t in targets]
    cost = np.hypot(targets[:, None, 0] - vertices[None, :, 0],
                    targets[:, None, 1] - vertices[None, :, 1])
    total = cost.copy()
    for t in range(1, len(targets)):
        total[t] += np.minimum.accumulate(total[t - 1])
    choice = [int(np.argmin(total[-1]))]
    for t in range(len(targets) - 2, -1, -1):
        choice.append(int(np.argmin(total[t, : choice[-1] + 1])))
    chosen = sorted(set(choice))
    return [vertices[v].copy() for v in chosen]


class _Watcher(StopCallback):
    """The iteration callback of the polish: StopCallback's clock, and the iterate of least
    objective among those that meet `lbg` (`best`, None until one does), kept since `begin`."""

    def __init__(self, nlp: dict, lbg: np.ndarray) -> None:
        super().__init__(nlp)
        self.lbg = lbg
        self.best: np.ndarray | None = None
        self._objective = math.inf

    def begin(self, stop: Stop | None) -> None:
        """Forget the last solve's iterates; watch `stop`'s clock."""
        self.stop, self.best, self._objective = stop, None, math.inf

    def eval(self, arg: list) -> list[int]:
        objective = float(arg[1])
        if objective < self._objective and (
                np.asarray(arg[2], dtype=float).ravel() >= self.lbg).all():
            self.best = np.asarray(arg[0], dtype=float).ravel().copy()
            self._objective = objective
        return super().eval(arg)


class _OutOfTime(Exception):
    """The run's clock ran out before the program was built."""


class _Program:
    """The nonlinear program of one plan: variables, yields, IPOPT."""

    def __init__(self, mission: Mission, plan: Plan, layouts: list[_Layout], *,
                 margin: float, stop: Stop | None = None) -> None:
        """Raises _OutOfTime when `stop`'s clock runs out while the yields are built (on
        dense missions that takes seconds: the time limit bounds it too)."""
        self.mission, self.layouts = mission, layouts
        targets, k, required = mission.positions, mission.visibility, mission.required
        n = len(targets)
        self.time = plan.mission_time
        # A variable is a turning point's displacement from the plan in units of the trust
        # region (`scale` metres): IPOPT's steps and its limited-memory Hessian then start at
        # the size of the moves the region allows, not at the mission's.
        self.length = self.time * max(v.speed for v in mission.vehicles)
        self.scale = _TRUST_BOX * self.length
        self.anchors = np.array([p for layout in layouts
                                 for p in layout.points[layout.free]]).reshape(-1, 2)
        gain = max(v.gain for v in mission.vehicles)
        radii = pass_radii(mission, gain)
        eps = regularisation(mission)
        reach = _PAIR_REACH * np.maximum(k, radii)
        count = sum(int(layout.free.sum()) for layout in layouts)
        z = ca.MX.sym("z", 2 * count)
        tau = ca.MX.sym("tau")
        slot = 0
        lengths = []
        self.fixed = np.zeros(n)
        smoothing = _LEG_SMOOTHING * self.length
        # The leg-target pairs of the yields: each leg's ends as (constant, slot or -1).
        pair_legs: list[tuple[tuple[np.ndarray, int], tuple[np.ndarray, int]]] = []
        pair_targets: list[np.ndarray] = []
        pair_gains: list[np.ndarray] = []
        for vehicle, layout in zip(mission.vehicles, layouts, strict=True):
            # Nodes along the tour: (entry, exit) as (point, its slot: -1 where fixed).
            start = np.asarray(vehicle.start, dtype=float)
            nodes: list[tuple[tuple[np.ndarray, int], tuple[np.ndarray, int]]] = [
                ((start, -1), (start, -1))]
            length: object = 0.0
            for point, loiter in zip(layout.points, layout.loiters, strict=True):
                if loiter is None:
                    nodes.append(((point, slot), (point, slot)))
                    slot += 1
                    continue
                centre, radius, sweep = loiter
                arc = circle_arc(centre, radius, math.atan2(*(point - centre)[::-1]), sweep)
                length = length + path_length(arc)
                self.fixed += collected_information(mission.sensor, arc, vehicle.gain,
                                                    targets, k)
                nodes.append(((arc[0], -1), (arc[-1], -1)))
            if vehicle.end is not None:
                end = np.asarray(vehicle.end, dtype=float)
                nodes.append(((end, -1), (end, -1)))
            for leg in range(len(nodes) - 1):
                (a, a_slot), (b, b_slot) = nodes[leg][1], nodes[leg + 1][0]
                if a_slot < 0 and b_slot < 0:
                    length = length + float(np.hypot(*(b - a)))
                    self.fixed += collected_information(mission.sensor, np.vstack([a, b]),
                                                        vehicle.gain, targets, k)
                    continue
                ends = [self._point(z, a, a_slot), self._point(z, b, b_slot)]
                dx, dy = ends[1][0] - ends[0][0], ends[1][1] - ends[0][1]
                length = length + ca.sqrt(dx * dx + dy * dy + smoothing**2)
                if stop is not None and stop.clocked and stop.remaining_seconds() <= 0:
                    raise _OutOfTime
                if stop is not None:
                    stop.checkpoint()
                near = self._pairs(a, b, reach, vehicle.gain)
                pair_legs.extend([((a, a_slot), (b, b_slot))] * len(near))
                pair_targets.append(near)
                pair_gains.append(np.full(len(near), vehicle.gain))
            lengths.append(length)
        information = self._yields(z, pair_legs, pair_targets, pair_gains, eps, smoothing)
        x = ca.vertcat(z, tau)
        self.x0 = np.r_[np.zeros(2 * count), 1.0]  # the times are the plan's (`overhead`)
        self._lengths = ca.Function("lengths", [x], [ca.vertcat(*lengths)])
        # Metres the flown path has beyond the model's polyline (Dubins curves), per vehicle.
        extra = ca.MX.sym("extra", len(lengths))
        times = [(length + extra[v]) / vehicle.speed / self.time
                 for v, (length, vehicle) in enumerate(zip(lengths, mission.vehicles,
                                                           strict=True))]
        self.correction = ca.MX.sym("c", n)
        share = (information + ca.DM(self.fixed)) / ca.DM(required)
        self._collected = ca.Function("collected", [x], [share * ca.DM(required)])
        # Saturated, in logarithms: a target passed very close collects 1e5 times its
        # requirement, and even with the constraint slack, its yield's curvature would enter
        # the barrier's Newton steps; -log(1/s + 1/cap) is monotone in s, flat beyond the cap.
        saturated = -ca.log(1.0 / (self.correction * share) + 1.0 / _SATURATION)
        g = ca.vertcat(saturated, *[tau - t for t in times])
        objective = tau + IDLE_WEIGHT * ca.sum1(ca.vertcat(*times)) / len(times)
        floor = -math.log(1.0 / (1.0 + margin) + 1.0 / _SATURATION)  # i.e. s >= 1 + margin
        self.lbg = np.r_[np.full(n, floor), np.zeros(len(times))]
        self._nlp = {"x": x, "f": objective, "g": g, "p": ca.vertcat(self.correction, extra)}
        # Model-feasible: information rows within half the margin of their floor (the
        # verified requirement is s >= 1, the floor's s >= 1 + margin), times met.
        self._watcher = _Watcher(self._nlp, self.lbg - np.r_[np.full(n, margin / 2),
                                                             np.zeros(len(times))])
        self._solvers: dict[tuple[int, float | None], ca.Function] = {}

    def _point(self, z: ca.MX, point: np.ndarray, slot: int) -> ca.MX:
        """A node of a tour: its variables where free (slot >= 0), else the point."""
        if slot < 0:
            return ca.DM(point)
        return ca.DM(self.anchors[slot]) + self.scale * z[2 * slot:2 * slot + 2]

    def _yields(self, z: ca.MX, legs: list, targets: list[np.ndarray],
                gains: list[np.ndarray], eps: np.ndarray, smoothing: float) -> ca.MX:
        """The information the free legs collect about each target (`summed_yields`)."""
        n = len(self.mission.targets)
        near = np.concatenate(targets) if targets else np.zeros(0, dtype=int)
        if not len(near):
            return ca.MX.zeros(n)
        offset = np.empty(4 * len(near))
        rows, cols = [], []
        for p, ends in enumerate(legs):
            for side, (point, slot) in enumerate(ends):
                for axis in (0, 1):
                    at = 4 * p + 2 * side + axis
                    if slot < 0:
                        offset[at] = point[axis]
                    else:
                        offset[at] = self.anchors[slot, axis]
                        rows.append(at)
                        cols.append(2 * slot + axis)
        matrix = sparse.csr_matrix((np.full(len(rows), self.scale), (rows, cols)),
                                   shape=(4 * len(near), z.numel()))
        table = np.column_stack([self.mission.positions[near], self.mission.visibility[near],
                                 eps[near] ** 2])
        weights = sparse.csr_matrix((np.concatenate(gains), (near, np.arange(len(near)))),
                                    shape=(n, len(near)))
        # A Python callback: CasADi's expressions do not keep it alive, the program does.
        self._summed = summed_yields(self.mission.sensor, (offset, matrix), table, weights,
                                     smoothing)
        return self._summed(z)

    def _pairs(self, a: np.ndarray, b: np.ndarray, reach: np.ndarray,
               gain: float) -> np.ndarray:
        """Targets whose yield along the leg a -> b enters the program (see _PAIR_REACH);
        the others' yields at the plan's points are added to the constant `fixed`."""
        targets = self.mission.positions
        offset, step = targets - a, b - a
        along = np.clip(offset @ step / max(float(step @ step), 1e-300), 0.0, 1.0)
        distance = np.hypot(*(offset - along[:, None] * step).T)
        collected = gain * segment_integrals(self.mission.sensor, a, b, targets,
                                             self.mission.visibility)[0]
        near = (distance <= reach) | (collected >= _PAIR_FLOOR * self.mission.required)
        self.fixed[~near] += collected[~near]
        return np.flatnonzero(near)

    def solve(self, x0: np.ndarray, correction: np.ndarray, overhead: np.ndarray, *,
              max_iter: int, max_wall_time: float | None,
              stop: Stop | None = None
              ) -> tuple[np.ndarray, np.ndarray | None, str, int]:
        """IPOPT from x0: the last iterate, the model-feasible iterate of least objective
        when that is another one (else None: see _Watcher), the return status and the
        iteration count; the solve also ends at the first iteration after `stop` is out of
        time (StopCallback).

        Building a solver costs about as much as a hundred iterations, so solvers are kept,
        with the wall limit rounded down to a power of two to be found again."""
        if max_wall_time is not None:
            max_wall_time = 2.0 ** math.floor(math.log2(max_wall_time))
        key = (int(max_iter), max_wall_time)
        if key not in self._solvers:
            options = dict(_IPOPT, **{"ipopt.max_iter": key[0]},
                           iteration_callback=self._watcher)
            if max_wall_time is not None:
                options["ipopt.max_wall_time"] = max_wall_time
            self._solvers[key] = ca.nlpsol("polish", "ipopt", self._nlp, options)
        solver = self._solvers[key]
        box = np.r_[np.ones(len(x0) - 1), np.inf]
        self._watcher.begin(stop)
        try:
            solution = solver(x0=x0, p=np.r_[correction, overhead], lbg=self.lbg, ubg=np.inf,
                              lbx=np.maximum(x0 - box,
                                             np.r_[np.full(len(x0) - 1, -np.inf), 0.0]),
                              ubx=x0 + box)
        finally:
            self._watcher.stop = None
        stats = solver.stats()
        x = np.asarray(solution["x"], dtype=float).ravel()
        if not np.isfinite(x).all():
            x = x0
        watched = self._watcher.best
        if watched is not None and np.array_equal(watched, x):
            watched = None
        return (x, watched, str(stats.get("return_status", "unknown")),
                int(stats.get("iter_count", 0)))

    def overhead(self, x: np.ndarray, flown: np.ndarray) -> np.ndarray:
        """Metres per vehicle that the paths flown (lengths `flown`) have beyond the model's
        polylines at x: a constant in the next solve, so that its times are the flown ones."""
        return flown - np.asarray(self._lengths(x), dtype=float).ravel()

    def collected(self, x: np.ndarray) -> np.ndarray:
        """Nats per target that the program's model says the polylines at x collect."""
        return np.asarray(self._collected(x), dtype=float).ravel()

    def tours(self, x: np.ndarray, tours: tuple[Tour, ...]) -> list[Tour]:
        """The tours flown through the turning points at x (Dubins curves for a turn radius)."""
        points = self.anchors + self.scale * x[:-1].reshape(-1, 2)
        result, slot = [], 0
        for vehicle, layout, tour in zip(self.mission.vehicles, self.layouts, tours,
                                         strict=True):
            turning = layout.points.copy()
            free = layout.free
            turning[free] = points[slot:slot + int(free.sum())]
            slot += int(free.sum())
            path = tour_path(np.asarray(vehicle.start), turning, layout.loiters,
                             turn_radius=vehicle.turn_radius, start_heading=vehicle.heading,
                             end=None if vehicle.end is None else np.asarray(vehicle.end))
            result.append(Tour(vehicle.id, path, tour.target_ids))
        return result
