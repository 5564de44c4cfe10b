"""The optimal-control baseline: the paper's minimum-time exploration problem, solved directly.

The problem as the paper poses it: per vehicle the unicycle states X, Y (and the heading psi when
the vehicle has a turn radius), heading (free turns) or heading rate (|psi'| <= V / turn_radius)
as the control, the information about every target summed over vehicles, t_f minimised subject
to I_j(t_f) >= required_j. It is transcribed by direct multiple shooting on N intervals per
vehicle, each vehicle with its own free end time T_v <= t_f and interval i lasting
fraction_i x T_v, the fractions fixed per start (see Starts):

- On an interval the control is constant, so the unicycle flow is integrated exactly (a straight
  leg, or a circular arc written with sinc so that it stays smooth at zero turn rate): the most
  stable integrator there is, and the one whose path the verifier can re-fly exactly.
- The information gathered on an interval is the integral of the rate along the leg: for low-snr
  on a straight leg in closed form; for shannon on a straight leg by Gauss-Legendre in an
  angle about the closest point, graded towards it (exact to 1e-3 whatever the leg's length);
  on an arc by 6-point Gauss-Legendre. Information states (per vehicle and target, as
  fractions of the requirement) are its running sums: J_0 = 0, J_{i+1} = J_i + share_i, and
  sum_v J_v,N >= 1 + margin. They keep every constraint local to one interval, so the Jacobian
  stays banded (built and evaluated in milliseconds, through a CasADi map over the intervals).
- The rate's r -> 0 singularity is smoothed by evaluating it at sqrt(r^2 + eps_j^2), with
  eps_j = REGULARISATION x min(k_j, pass radius_j) = 1 % of it: a pass at the pass radius then
  collects 1.5 eps^2/d^2 = 1.5e-4 less than the exact model says, which the margin and the
  defect correction below absorb. One interval's share is also capped smoothly at _LEG_CAP
  requirements (share / (1 + share / 100)): a leg straight through a target would otherwise
  bring values and derivatives of 1e6 and more into the Newton steps.
- From a cold start, a first solve is made easier: the rate regularised 30 times more (eps_j
  = 0.3 x pass radius), a small penalty on squared heading changes, and headings kept within
  pi/2 of the guess's. Without these, IPOPT's Newton steps in the headings (a heading moves a
  node by only V h per radian) folded legs back and forth and it failed on about a third of
  the starts; with them, every start of the test missions converges, mostly in 10-40
  iterations. The second solve, from the first's solution, is the problem as stated.

Every NLP solution is sampled as the polyline the verifier checks (the nodes, and chords of
each arc within 1e-3 turn radius) and verified by `tourplan.verify`. When a target comes out
short of its requirement, or more than 3 margins over it while its constraint is active, its
requirement in the NLP is scaled by model/exact and the NLP is solved again from its own
solution and multipliers (a defect correction, at most `_CORRECTIONS` rounds; the best verified
round is kept). The reported t_f is the verified one; a result that does not verify is returned
with `plan.ok == False` and `solver["verified"] == False`.

Starts: one local optimum exists per visiting order, so the baseline is a multi-start over the
best few visiting orders by a cheap estimate (polylines through the targets with corners pulled
inward), plus the planner's plan as a warm start when one is given. A start's polyline sets the
grid: either its corners become nodes, or the nodes are spaced equally along it. Each start is
tried in up to four ways (corners or equal spacing, with or without the coarse first solve,
a window on the headings, or L-BFGS; `_WARM_TRIES`, `_COLD_TRIES`) until one verifies, and a warm
start until one also keeps the plan's t_f. The best verified start is then solved again on a
grid twice as fine, each interval split in two, so that the refined solve starts from the
same path. CasADi is imported here only.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InfeasibleError, InputError
from .geometry import visibility_disks
from .mission import Mission
from .nlp import arc_information, ca, sinc, straight_information
from .routing import EXACT_MAX_VISITS, RoutingProblem, exact_routes
from .sensing import approach_radius, pass_radius
from .tours import Plan, Tour, make_plan
from .verification import collected_information

__all__ = [
    "REGULARISATION",
    "Comparison",
    "solve_baseline",
    "compare",
    "warm_start_plan",
    "save_comparison_picture",
    "candidate_orders",
    "guess_paths",
    "turning",
    "visiting_orders",
]

logger = logging.getLogger("tourplan")

# eps_j / min(k_j, pass radius_j): the smoothing of the rate's r -> 0 singularity (see above).
REGULARISATION = 1e-2
# Requirement factor in the NLP: I_j >= required_j (1 + _MARGIN), so that the re-integrated
# polyline verifies at the spec's 1e-6.
_MARGIN = 1e-4
# Defect-correction rounds after a solution that does not verify.
_CORRECTIONS = 3
# Weight of the squared heading changes (times N) in a first, smoothing solve from a cold
# start: it makes the Hessian positive in the heading directions, so that IPOPT does not fold
# legs back and forth; the second solve, from its result, drops it (weight 0).
_SMOOTHING = 1e-4
# Cap of one interval's contribution, in requirements (see the transcription).
_LEG_CAP = 100.0
# In that first solve, the rate is regularised this many times more (eps_j = 0.3 x pass radius:
# a leg through a target then collects at most ~40 times the requirement, not ~1e6 times).
_COARSE_FACTOR = 30.0
# In a solve from a guess, every node stays within this fraction of the mission's extent of
# the guess's node: a trust region. Without it, IPOPT's first steps could carry the path far
# from the guess and not come back (on benchmark d, polishing two-vehicle plans ran out of
# iterations at t_f 30-100 % above the plan's); with it, 19 of 20 polishes converged from
# the first try. The defect-correction re-solves that follow are free of it.
_TRUST_BOX = 0.1
# With a window (`_Transcription.solve`), headings stay within this many radians of the guess's.
_HEADING_WINDOW = 0.5 * math.pi
# Gauss-Legendre points per interval for the quadrature of the rate along an arc.
_GAUSS_POINTS = 6
# Weight of the mean vehicle time next to t_f in the objective: vehicles that are not the last
# to finish stop early. With a tiny weight (1e-3), such a vehicle's path hardly changes the
# objective, and IPOPT's steps in it blew up on two-vehicle missions (3 of the first 4
# polishes of the planner's plan on benchmark d failed); with 0.1 they converged.
_IDLE_WEIGHT = 0.1
# IPOPT settings beyond the defaults.
_IPOPT: dict[str, object] = {"ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-9}
# Chords of an arc stay within this fraction of the turn radius (the spec's 1e-3).
_CHORD_TOLERANCE = 1e-3
# Corners of a guess are pulled inward by this fraction of the target's pass radius.
_PULL = 0.5


@dataclass(frozen=True)
class _Scaling:
    """Lengths in units of `length` from `origin`, times in units of length / speed."""

    origin: np.ndarray
    length: float
    speed: float

    @property
    def time(self) -> float:
        return self.length / self.speed


def _scaling(mission: Mission) -> _Scaling:
    points = np.vstack([mission.positions, [v.start for v in mission.vehicles]]
                       + [[v.end] for v in mission.vehicles if v.end is not None])
    origin = 0.5 * (points.min(axis=0) + points.max(axis=0))
    length = max(float(np.ptp(points, axis=0).max()), float(mission.visibility.max()), 1e-9)
    return _Scaling(origin, length, max(v.speed for v in mission.vehicles))


def _radii(mission: Mission, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Pass radius and approach radius per target for a vehicle of this gain (metres)."""
    needed = mission.required / gain
    passes = np.array([pass_radius(mission.sensor, t.k, n)
                       for t, n in zip(mission.targets, needed, strict=True)])
    approaches = np.array([approach_radius(mission.sensor, t.k, n)
                           for t, n in zip(mission.targets, needed, strict=True)])
    return passes, approaches


def _regularisation(mission: Mission) -> np.ndarray:
    """eps_j in metres: REGULARISATION x min(k_j, pass radius_j) (k_j where no pass suffices)."""
    passes, _ = _radii(mission, max(v.gain for v in mission.vehicles))
    scale = np.where(passes > 0, np.minimum(mission.visibility, passes), mission.visibility)
    return REGULARISATION * scale


# ---------------------------------------------------------------------------------------------
# Cold starts: visiting orders and polyline guesses through them


def _order_cost(mission: Mission, order: Sequence[Sequence[int]], approach: np.ndarray) -> float:
    """Cheap estimate of t_f for a visiting order: polylines through the target centres, the
    last leg of a free-end vehicle shortened by the approach radius."""
    times = []
    positions = mission.positions
    for vehicle, targets in zip(mission.vehicles, order, strict=True):
        points = [vehicle.start] + [tuple(positions[j]) for j in targets]
        if vehicle.end is not None:
            points.append(vehicle.end)
        steps = np.hypot(*np.diff(np.asarray(points, dtype=float), axis=0).T) if len(
            points) > 1 else np.zeros(0)
        length = float(steps.sum())
        if vehicle.end is None and targets:
            length -= min(float(steps[-1]), float(approach[targets[-1]]))
        times.append(length / vehicle.speed)
    return max(times) + _IDLE_WEIGHT * sum(times) / len(times)


def candidate_orders(mission: Mission, count: int, *, seed: int = 0
                     ) -> list[tuple[tuple[int, ...], ...]]:
    """The `count` best visiting orders (per vehicle, target indices) by the cheap estimate.

    One vehicle and at most 7 targets: all orders are ranked. Otherwise, local optima of a
    relocate search (move one target to any place of any vehicle) from seeded random starts,
    and (for a handful of targets) the exact min-max routes through the centres.
    """
    n, m = len(mission.targets), len(mission.vehicles)
    _, approach = _radii(mission, min(v.gain for v in mission.vehicles))
    scored: dict[tuple[tuple[int, ...], ...], float] = {}
    if n <= EXACT_MAX_VISITS:
        order = _centre_routes(mission)
        scored[order] = _order_cost(mission, order, approach)
    if m == 1 and n <= 7:
        for perm in itertools.permutations(range(n)):
            order = (tuple(perm),)
            scored[order] = _order_cost(mission, order, approach)
    else:
        rng = np.random.default_rng(seed)
        for _ in range(max(10, 4 * count)):
            routes: list[list[int]] = [[] for _ in range(m)]
            for j in rng.permutation(n):
                routes[int(rng.integers(m))].append(int(j))
            cost = _order_cost(mission, routes, approach)
            improved = True
            while improved:
                improved = False
                for v, route in enumerate(routes):
                    for position, j in enumerate(route):
                        rest = [list(r) for r in routes]
                        del rest[v][position]
                        for w in range(m):
                            for place in range(len(rest[w]) + 1):
                                trial = [list(r) for r in rest]
                                trial[w].insert(place, j)
                                trial_cost = _order_cost(mission, trial, approach)
                                if trial_cost < cost - 1e-12:
                                    routes, cost, improved = trial, trial_cost, True
                                    break
                            if improved:
                                break
                        if improved:
                            break
                    if improved:
                        break
            scored[tuple(tuple(r) for r in routes)] = cost
    ranked = sorted(scored, key=lambda order: (scored[order], order))
    return ranked[:max(1, count)]


def _centre_routes(mission: Mission) -> tuple[tuple[int, ...], ...]:
    """The visiting order of least makespan through the target centres (exact)."""
    vehicles = mission.vehicles
    n, m = len(mission.targets), len(vehicles)
    points = np.vstack([mission.positions, [v.start for v in vehicles]]
                       + [[v.end] for v in vehicles if v.end is not None])
    ends, following = [], n + m
    for vehicle in vehicles:
        ends.append(None if vehicle.end is None else following)
        following += vehicle.end is not None
    distances = np.hypot(points[:, None, 0] - points[None, :, 0],
                         points[:, None, 1] - points[None, :, 1])
    problem = RoutingProblem(distances, tuple(range(n)), tuple(range(n, n + m)), tuple(ends),
                             tuple(v.speed for v in vehicles))
    return tuple(tuple(route) for route in exact_routes(problem))


def _unit(vector: np.ndarray) -> np.ndarray:
    norm = float(np.hypot(*vector))
    return vector / norm if norm > 0 else np.zeros(2)


def guess_paths(mission: Mission, order: Sequence[Sequence[int]]) -> dict[str, np.ndarray]:
    """Polylines through the targets of a visiting order, corners pulled inward.

    A corner at a target is moved towards the inside of the turn by half the target's pass
    radius (a guess through the centres is where the regularised rate peaks, and IPOPT is slow
    or fails from there); a straight-through corner is moved sideways. A free-end path ends
    short of its last target, near its approach radius on the way in. A vehicle with no
    targets gets a short stub towards the targets' centroid.
    """
    paths = {}
    centroid = mission.positions.mean(axis=0)
    for vehicle, targets in zip(mission.vehicles, order, strict=True):
        passes, approaches = _radii(mission, vehicle.gain)
        start = np.array(vehicle.start)
        if not targets:
            direction = _unit(centroid - start)
            if not direction.any():
                direction = np.array([1.0, 0.0])
            stub = start + 1e-3 * mission.scale * direction
            paths[vehicle.id] = np.array([start, stub] if vehicle.end is None
                                         else [start, vehicle.end])
            continue
        centres = [mission.positions[j] for j in targets]
        anchors = [start] + centres + ([np.array(vehicle.end)] if vehicle.end is not None else [])
        points = [start]
        for i, j in enumerate(targets, start=1):
            here = anchors[i]
            offset = _PULL * (passes[j] if passes[j] > 0 else mission.targets[j].k)
            back = _unit(anchors[i - 1] - here)
            if not back.any():
                back = np.array([-1.0, 0.0])
            side = np.array([-back[1], back[0]])
            if i + 1 == len(anchors):  # the free end: stop short, on the way in
                reach = approaches[j] if approaches[j] > 0 else offset
                points.append(here + reach * (0.9 * back + 0.1 * side))
                continue
            inward = _unit(back + _unit(anchors[i + 1] - here))
            if not inward.any():  # straight through: step sideways
                inward = side
            points.append(here + offset * inward)
        if vehicle.end is not None:
            points.append(np.array(vehicle.end))
        paths[vehicle.id] = np.array(points)
    return paths


def _place_nodes(points: np.ndarray, nodes: int, *, corners: bool
                 ) -> tuple[np.ndarray, float, np.ndarray]:
    """nodes + 1 points along a polyline with its corners among them; its length; and the
    grid, the intervals' shares of that length.

    The sharpest nodes // 2 corners become nodes, and the pieces between them get intervals
    in proportion to their lengths (at least one each), equally spaced. Resampling at equal
    arc length instead cuts every corner: a guess that turned inside a poorly visible
    target's small pass radius would miss the target by a grid step and start with no
    information about it, nor a gradient to find it.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    steps = np.hypot(*np.diff(points, axis=0).T) if len(points) > 1 else np.zeros(0)
    keep = np.concatenate([[True], steps > 0])
    points = points[keep]
    steps = steps[steps > 0]
    uniform = np.full(nodes, 1.0 / nodes)
    if len(points) < 2:
        return np.repeat(points[:1], nodes + 1, axis=0), 0.0, uniform
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    length = float(arc[-1])
    headings = np.unwrap(np.arctan2(*np.diff(points, axis=0).T[::-1]))
    bends = np.abs(np.diff(headings))  # at the interior vertices 1..len-2
    sharpest = np.argsort(-bends, kind="stable")[:nodes // 2 if corners else 0]
    corners = np.sort(sharpest[bends[sharpest] > 1e-9]) + 1
    breaks = np.concatenate([[0.0], arc[corners], [length]])
    pieces = np.diff(breaks)
    share = pieces / length * (nodes - len(pieces))
    counts = 1 + np.floor(share).astype(int)
    leftover = nodes - int(counts.sum())
    counts[np.argsort(-(share - np.floor(share)), kind="stable")[:leftover]] += 1
    where = np.concatenate([np.linspace(a, b, n, endpoint=False)
                            for a, b, n in zip(breaks[:-1], breaks[1:], counts, strict=True)]
                           + [[length]])
    placed = np.column_stack([np.interp(where, arc, points[:, 0]),
                              np.interp(where, arc, points[:, 1])])
    return placed, length, np.diff(where) / length


# ---------------------------------------------------------------------------------------------
# The transcription


@dataclass
class _Layout:
    """Where each vehicle's variables sit in the decision vector."""

    time: int  # T_v
    xy: slice  # 2 (N+1): X nodes then Y nodes
    heading: slice  # psi: N controls (free turns) or N + 1 states (turn radius)
    rate: slice | None  # omega: N controls (turn radius only)
    turning: bool
    fractions: slice  # h_i / T_v: fixed per start (the grid), so held by equal bounds
    information: slice | None = None  # J: n x (N + 1) information states, column-major


class _Transcription:
    """The multiple-shooting NLP for one mission and grid size, built once, solved per start."""

    def __init__(self, mission: Mission, nodes: int, *, max_iterations: int,
                 time_limit: float | None) -> None:
        self.mission = mission
        self.nodes = nodes
        self.scaling = scale = _scaling(mission)
        fine = _regularisation(mission) / scale.length
        self.eps2 = {False: fine**2, True: (fine * _COARSE_FACTOR) ** 2}
        eps2 = ca.MX.sym("eps2", len(mission.targets))
        targets = (mission.positions - scale.origin) / scale.length
        k = mission.visibility / scale.length
        gauss_x, gauss_w = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
        tau, weights = 0.5 * (gauss_x + 1.0), 0.5 * gauss_w

        variables, lower, upper = [], [], []
        constraints, c_lower, c_upper = [], [], []
        self.layouts: list[_Layout] = []
        information = 0
        offset = 0

        def add(symbol: ca.MX, lo: np.ndarray, hi: np.ndarray) -> slice:
            nonlocal offset
            variables.append(symbol)
            lower.append(np.broadcast_to(lo, symbol.shape[0]).astype(float))
            upper.append(np.broadcast_to(hi, symbol.shape[0]).astype(float))
            offset += symbol.shape[0]
            return slice(offset - symbol.shape[0], offset)

        # Bounds that are never active at a sensible optimum but keep IPOPT from wandering off:
        # positions within the mission's box grown by its size, each T_v at most ten times the
        # time of the slowest vehicle visiting every target centre in index order.
        box_lo, box_hi = np.full(2, -1.5), np.full(2, 1.5)
        tour = np.vstack([[-0.0, 0.0], targets])
        longest = 10.0 * (float(np.hypot(*np.diff(tour, axis=0).T).sum()) + 2.0) * (
            scale.speed / min(v.speed for v in mission.vehicles))
        t_final = ca.MX.sym("t_f")
        bends = []
        self._contributions: list[ca.MX] = []
        for v, vehicle in enumerate(mission.vehicles):
            speed = vehicle.speed / scale.speed
            turning = vehicle.turn_radius > 0
            total = ca.MX.sym(f"T{v}")
            time_slot = add(total, np.array([0.0]), np.array([longest])).start
            xs, ys = ca.MX.sym(f"x{v}", nodes + 1), ca.MX.sym(f"y{v}", nodes + 1)
            start = (np.array(vehicle.start) - scale.origin) / scale.length
            x_lo, x_hi = np.full(nodes + 1, box_lo[0]), np.full(nodes + 1, box_hi[0])
            y_lo, y_hi = np.full(nodes + 1, box_lo[1]), np.full(nodes + 1, box_hi[1])
            x_lo[0] = x_hi[0] = start[0]
            y_lo[0] = y_hi[0] = start[1]
            if vehicle.end is not None:
                end = (np.array(vehicle.end) - scale.origin) / scale.length
                x_lo[-1] = x_hi[-1] = end[0]
                y_lo[-1] = y_hi[-1] = end[1]
            xy_slot = add(ca.vertcat(xs, ys), np.concatenate([x_lo, y_lo]),
                          np.concatenate([x_hi, y_hi]))
            # Turning vehicles: heading states psi_0..psi_N and turn-rate controls; free turns:
            # one heading control per interval (psi_0 fixed by a given start heading either way).
            psi = ca.MX.sym(f"psi{v}", nodes + 1 if turning else nodes)
            psi_lo, psi_hi = np.full(psi.shape[0], -np.inf), np.full(psi.shape[0], np.inf)
            if vehicle.heading is not None:
                psi_lo[0] = psi_hi[0] = vehicle.heading
            heading_slot = add(psi, psi_lo, psi_hi)
            rate_slot = None
            if turning:
                omega = ca.MX.sym(f"omega{v}", nodes)
                bound = speed / (vehicle.turn_radius / scale.length)
                rate_slot = add(omega, np.array([-bound]), np.array([bound]))
            # The grid: interval i lasts fractions_i x T_v. The fractions are variables held
            # fixed (equal bounds, set per start from its guess), so that one NLP serves
            # every start while each start's nodes sit at its own corners.
            fractions = ca.MX.sym(f"f{v}", nodes)
            fraction_slot = add(fractions, np.array([0.0]), np.array([1.0]))
            self.layouts.append(_Layout(time_slot, xy_slot, heading_slot, rate_slot, turning,
                                        fraction_slot))
            # Heading changes between intervals, for the smoothing term of the objective.
            bends.append(psi[1:] - psi[:-1])

            # One interval's flow and information, mapped over the N intervals (a map keeps the
            # derivative graphs small, so the NLP is built in a fraction of a second).
            interval = self._interval(turning, speed, targets, k, tau, weights).map(nodes)
            controls = omega.T if turning else ca.DM.zeros(1, nodes)
            following, gathered = interval(xs[:-1].T, ys[:-1].T, psi[:nodes].T, controls,
                                           (total * fractions).T, ca.repmat(eps2, 1, nodes))
            constraints += [xs[1:] - following[0, :].T, ys[1:] - following[1, :].T]
            c_lower += [0.0] * (2 * nodes)
            c_upper += [0.0] * (2 * nodes)
            if turning:
                constraints.append(psi[1:] - following[2, :].T)
                c_lower += [0.0] * nodes
                c_upper += [0.0] * nodes
            # Information states (the paper's I_j, per vehicle, as fractions of the
            # requirement): J_0 = 0, J_{i+1} = J_i + what interval i gathers. They keep every
            # constraint local to one interval, so the Jacobian stays banded and cheap.
            count = len(mission.targets)
            states = ca.MX.sym(f"I{v}", count * (nodes + 1))
            info_lo = np.full((count, nodes + 1), -np.inf)
            info_lo[:, 0] = 0.0
            info_hi = np.full((count, nodes + 1), np.inf)
            info_hi[:, 0] = 0.0
            info_slot = add(states, info_lo.ravel(order="F"), info_hi.ravel(order="F"))
            grid = ca.reshape(states, count, nodes + 1)
            per_requirement = ca.DM(vehicle.gain * scale.length / mission.required)
            raw = gathered * ca.repmat(per_requirement, 1, nodes)
            # A smooth cap of one interval's share at _LEG_CAP requirements: a leg through a
            # target (1e6 requirements and more, with derivatives to match) stays a tame
            # number, while ordinary legs are changed by less than share / _LEG_CAP.
            contribution = raw / (1 + raw / _LEG_CAP)
            constraints.append(ca.vec(grid[:, 1:] - grid[:, :-1] - contribution))
            c_lower += [0.0] * (count * nodes)
            c_upper += [0.0] * (count * nodes)
            self.layouts[-1].information = info_slot
            self._contributions.append(contribution)
            information = information + grid[:, -1] * ca.DM(mission.required)
            constraints.append(total - t_final)
            c_lower.append(-np.inf)
            c_upper.append(0.0)

        self.final_slot = add(t_final, np.array([0.0]), np.array([longest])).start
        factors = ca.MX.sym("factors", len(mission.targets))
        smoothing = ca.MX.sym("smoothing")
        required = mission.required
        constraints.append(information / ca.DM(required) - factors)
        c_lower += [0.0] * len(required)
        c_upper += [np.inf] * len(required)
        x = ca.vertcat(*variables)
        self._contribution = ca.Function("contributions", [x, eps2], self._contributions)
        totals = ca.vertcat(*[x[layout.time] for layout in self.layouts])
        objective = (t_final + _IDLE_WEIGHT * ca.sum1(totals) / len(self.layouts)
                     + smoothing * nodes * ca.sumsqr(ca.vertcat(*bends)))
        g = ca.vertcat(*constraints)
        self.lower, self.upper = np.concatenate(lower), np.concatenate(upper)
        self.g_lower = np.array(c_lower, dtype=float)
        self.g_upper = np.array(c_upper, dtype=float)
        self._information = ca.Function("information", [x, eps2], [information])
        options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                   "ipopt.max_iter": int(max_iterations), **_IPOPT}
        if time_limit is not None:
            options["ipopt.max_wall_time"] = float(time_limit)
        nlp = {"x": x, "f": objective, "g": g, "p": ca.vertcat(factors, smoothing, eps2)}
        self._nlp, self._options = nlp, options
        self._solvers: dict[tuple[bool, bool], ca.Function] = {}

    def _solver(self, warm: bool, quasi_newton: bool) -> ca.Function:
        """IPOPT for this NLP, built on first use. warm: re-solves from a solution (defect
        correction, dropping the smoothing) start from its multipliers with a small barrier
        parameter, so they stay at that local optimum. quasi_newton: L-BFGS instead of the
        exact Hessian (always positive definite: no huge steps along directions of negative
        curvature, at the price of slower convergence)."""
        key = (warm, quasi_newton)
        if key not in self._solvers:
            options = dict(self._options)
            if warm:
                options.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
                                "ipopt.warm_start_bound_push": 1e-9,
                                "ipopt.warm_start_mult_bound_push": 1e-9})
            if quasi_newton:
                options["ipopt.hessian_approximation"] = "limited-memory"
            self._solvers[key] = ca.nlpsol(f"baseline_{len(self._solvers)}", "ipopt", self._nlp,
                                           options)
        return self._solvers[key]

    def _interval(self, turning: bool, speed: float, targets: np.ndarray, k: np.ndarray,
                  tau: np.ndarray, weights: np.ndarray) -> ca.Function:
        """(x, y, psi, omega, h) -> (the state after h, the integral of the rate on the way):
        the exact unicycle flow, an arc at turn rate omega or a straight leg at heading psi."""
        x0, y0, psi, omega, step = (ca.SX.sym(name) for name in ("x", "y", "psi", "omega", "h"))
        eps2 = ca.SX.sym("eps2", len(k))
        leg = speed * step
        if turning:
            turn = omega * step
            chord = leg * sinc(turn / 2)
            following = ca.vertcat(x0 + chord * ca.cos(psi + turn / 2),
                                   y0 + chord * ca.sin(psi + turn / 2), psi + turn)
            gathered = arc_information(self.mission.sensor, x0, y0, psi, turn, leg, targets,
                                       k, eps2, tau, weights)
        else:
            dx, dy = leg * ca.cos(psi), leg * ca.sin(psi)
            following = ca.vertcat(x0 + dx, y0 + dy, psi)
            gathered = straight_information(self.mission.sensor, x0, y0, dx, dy, leg, targets, k,
                                             eps2)
        return ca.Function("interval", [x0, y0, psi, omega, step, eps2],
                           [following, gathered])

    # -- guesses and solutions -----------------------------------------------------------------

    def guess(self, paths: Mapping[str, np.ndarray], *, corners: bool, coarse: bool
              ) -> np.ndarray:
        """Decision vector from polylines: nodes and grid by `_place_nodes` (at the corners, or
        at equal arc length), headings from the legs, turn rates from heading differences
        (clipped to the bound); the information states under the first solve's regularisation."""
        scale = self.scaling
        x0 = np.zeros(len(self.lower))
        finals = []
        for vehicle, layout in zip(self.mission.vehicles, self.layouts, strict=True):
            points = np.asarray(paths.get(vehicle.id, [vehicle.start]), dtype=float)
            nodes, length, fractions = _place_nodes((points - scale.origin) / scale.length,
                                                    self.nodes, corners=corners)
            total = max(length, 1e-6) / (vehicle.speed / scale.speed)
            x0[layout.time] = total
            x0[layout.fractions] = fractions
            x0[layout.xy] = np.concatenate([nodes[:, 0], nodes[:, 1]])
            delta = np.diff(nodes, axis=0)
            headings = np.unwrap(np.arctan2(delta[:, 1], delta[:, 0]))
            if vehicle.heading is not None:
                headings += 2 * np.pi * np.round((vehicle.heading - headings[0]) / (2 * np.pi))
            if not layout.turning:
                x0[layout.heading] = headings
            else:
                states = np.concatenate([headings, headings[-1:]])
                x0[layout.heading] = states
                bound = self.upper[layout.rate]
                x0[layout.rate] = np.clip(np.diff(states) / (total * fractions), -bound, bound)
            finals.append(total)
        x0[self.final_slot] = max(finals)
        return self._with_information(np.clip(x0, self.lower, self.upper), coarse=coarse)

    def _with_information(self, x: np.ndarray, *, coarse: bool) -> np.ndarray:
        """x with the information states its path gives (under the coarse or the fine
        regularisation, whichever the next solve uses)."""
        shares = self._contribution.call([x, self.eps2[coarse]])
        for layout, contribution in zip(self.layouts, shares, strict=True):
            gathered = np.asarray(contribution, dtype=float)
            states = np.concatenate([np.zeros((gathered.shape[0], 1)),
                                     np.cumsum(gathered, axis=1)], axis=1)
            x[layout.information] = states.ravel(order="F")
        return x

    def model_information(self, x: np.ndarray) -> np.ndarray:
        """What the NLP's model (finely regularised) says the solution x collects, nats."""
        return np.asarray(self._information(x, self.eps2[False]), dtype=float).ravel()

    def solve(self, x0: np.ndarray, factors: np.ndarray, *, coarse: bool = False,
              window: bool = False, quasi_newton: bool = False,
              multipliers: tuple[np.ndarray, np.ndarray] | None = None
              ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], dict]:
        """One IPOPT run from x0 (and multipliers, for a warm start) with requirement factors;
        returns the solution, its multipliers and IPOPT's report.

        coarse: the first solve from a cold start. It adds the smoothing term and regularises
        the rate _COARSE_FACTOR times more (so that a leg through a target does not make
        the constraint's derivatives explode). window: keep the headings within
        _HEADING_WINDOW of x0's, since IPOPT's Newton steps in the headings can be huge (a
        heading moves a node by only V h per radian) and fold legs over. quasi_newton: see
        `_solver`. A solve from a guess (no multipliers) keeps every node within _TRUST_BOX
        of x0's; the re-solves that follow are free of it."""
        started = time.perf_counter()
        solver = self._solver(multipliers is not None, quasi_newton)
        extra = {} if multipliers is None else {"lam_x0": multipliers[0],
                                                "lam_g0": multipliers[1]}
        lower, upper = self.lower.copy(), self.upper.copy()
        for layout in self.layouts:  # the start's grid, held fixed
            lower[layout.fractions] = upper[layout.fractions] = x0[layout.fractions]
        if window:
            for layout in self.layouts:
                free = self.lower[layout.heading] < self.upper[layout.heading]
                centre = x0[layout.heading]
                lower[layout.heading] = np.where(free, centre - _HEADING_WINDOW,
                                                 self.lower[layout.heading])
                upper[layout.heading] = np.where(free, centre + _HEADING_WINDOW,
                                                 self.upper[layout.heading])
        if multipliers is None:  # from a guess: a trust region around it
            for layout in self.layouts:
                lower[layout.xy] = np.maximum(lower[layout.xy], x0[layout.xy] - _TRUST_BOX)
                upper[layout.xy] = np.minimum(upper[layout.xy], x0[layout.xy] + _TRUST_BOX)
        parameters = np.concatenate([factors, [_SMOOTHING if coarse else 0.0],
                                     self.eps2[coarse]])

        result = solver(x0=x0, lbx=lower, ubx=upper, lbg=self.g_lower,
                        ubg=self.g_upper, p=parameters, **extra)
        stats = solver.stats()
        info = {"status": str(stats.get("return_status")), "iterations": int(
            stats.get("iter_count", -1)), "success": bool(stats.get("success", False)),
            "wall_time": time.perf_counter() - started}
        duals = (np.asarray(result["lam_x"], dtype=float).ravel(),
                 np.asarray(result["lam_g"], dtype=float).ravel())
        return np.asarray(result["x"], dtype=float).ravel(), duals, info

    def paths(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The polylines the verifier checks: the shooting nodes, with each arc of a turning
        vehicle replaced by chords within _CHORD_TOLERANCE x turn radius."""
        scale = self.scaling
        out = {}
        for vehicle, layout in zip(self.mission.vehicles, self.layouts, strict=True):
            xy = x[layout.xy].reshape(2, -1).T
            if layout.turning:
                steps = x[layout.time] * x[layout.fractions]
                psi, omega = x[layout.heading], x[layout.rate]
                radius = vehicle.turn_radius / scale.length
                pieces = [xy[:1]]
                for i in range(self.nodes):
                    leg = vehicle.speed / scale.speed * steps[i]
                    turn = omega[i] * steps[i]
                    # A sub-arc of angle a on radius rho has sagitta rho (1 - cos(a/2)).
                    rho = leg / abs(turn) if abs(turn) > 1e-12 else np.inf
                    count = 1
                    if np.isfinite(rho):
                        allowed = 2 * math.acos(max(-1.0, 1 - _CHORD_TOLERANCE * radius / rho))
                        count = max(1, math.ceil(abs(turn) / allowed))
                    t = np.arange(1, count) / count
                    half = turn * t / 2
                    chord = leg * t * np.sinc(half / np.pi)
                    inner = np.column_stack([xy[i, 0] + chord * np.cos(psi[i] + half),
                                             xy[i, 1] + chord * np.sin(psi[i] + half)])
                    pieces += [inner, xy[i + 1:i + 2]]
                xy = np.vstack(pieces)
            points = xy * scale.length + scale.origin
            points[0] = vehicle.start
            if vehicle.end is not None:
                points[-1] = vehicle.end
            out[vehicle.id] = points
        return out

    def refined(self, coarse: _Transcription, x: np.ndarray) -> np.ndarray:
        """A start on this grid, twice as fine, from a solution on the coarse one: every
        interval split in two halves of the same flow, so the start is the same path."""
        assert self.nodes == 2 * coarse.nodes
        fine = np.zeros(len(self.lower))
        fine[self.final_slot] = x[coarse.final_slot]
        for vehicle, mine, theirs in zip(self.mission.vehicles, self.layouts, coarse.layouts,
                                         strict=True):
            fine[mine.time] = total = x[theirs.time]
            fractions = x[theirs.fractions]
            fine[mine.fractions] = np.repeat(fractions / 2, 2)
            xy = x[theirs.xy].reshape(2, -1)
            heading = x[theirs.heading]
            half_leg = vehicle.speed / self.scaling.speed * total * fractions / 2
            if mine.turning:
                omega = x[theirs.rate]
                half_turn = omega * total * fractions / 2
                chord = half_leg * np.sinc(half_turn / (2 * np.pi))
                angle = heading[:-1] + half_turn / 2
                middle = heading[:-1] + half_turn
                states = np.empty(2 * coarse.nodes + 1)
                states[0::2], states[1::2] = heading, middle
                fine[mine.heading] = states
                fine[mine.rate] = np.repeat(omega, 2)
            else:
                chord, angle = half_leg, heading
                fine[mine.heading] = np.repeat(heading, 2)
            nodes = np.empty((2, 2 * coarse.nodes + 1))
            nodes[:, 0::2] = xy
            nodes[:, 1::2] = xy[:, :-1] + chord * np.array([np.cos(angle), np.sin(angle)])
            fine[mine.xy] = nodes.ravel()
        return self._with_information(fine, coarse=False)


# ---------------------------------------------------------------------------------------------
# Solving


def visiting_orders(plan_or_mission: Plan | Mission,
                    paths: Mapping[str, np.ndarray] | None = None) -> dict[str, tuple[str, ...]]:
    """Per vehicle, the targets it serves in the order it serves them: each target goes to the
    vehicle that collects most about it, ordered by where on its path that vehicle passes the
    target closest."""
    if isinstance(plan_or_mission, Plan):
        mission, paths = plan_or_mission.mission, plan_or_mission.paths
    else:
        mission = plan_or_mission
    assert paths is not None
    gathered = np.zeros((len(mission.vehicles), len(mission.targets)))
    closest = np.zeros_like(gathered)
    for v, vehicle in enumerate(mission.vehicles):
        points = np.asarray(paths.get(vehicle.id, [vehicle.start]), dtype=float).reshape(-1, 2)
        gathered[v] = collected_information(mission.sensor, points, vehicle.gain,
                                            mission.positions, mission.visibility)
        distance = np.hypot(points[:, None, 0] - mission.positions[None, :, 0],
                            points[:, None, 1] - mission.positions[None, :, 1])
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
        closest[v] = arc[np.argmin(distance, axis=0)]
    owner = np.argmax(gathered, axis=0)
    orders = {}
    for v, vehicle in enumerate(mission.vehicles):
        mine = [j for j in range(len(mission.targets)) if owner[j] == v]
        mine.sort(key=lambda j: (closest[v, j], j))
        orders[vehicle.id] = tuple(mission.targets[j].id for j in mine)
    return orders


@dataclass
class _Attempt:
    """One start's outcome: the NLP solution and what the verifier says about its paths."""

    label: str
    x: np.ndarray
    paths: dict[str, np.ndarray]
    plan: Plan
    solves: list[dict]
    abandoned: bool = False

    @property
    def key(self) -> tuple[int, float]:
        """Verified first, then by t_f (or by how short the worst target is)."""
        if self.plan.ok:
            return (0, self.plan.mission_time)
        return (1, -self.plan.verification.worst_margin)


def _verified(problem: _Transcription, x: np.ndarray, info: dict) -> tuple[dict, Plan]:
    """The paths of solution x and what the verifier says about them (noted in info)."""
    paths = problem.paths(x)
    plan = make_plan(problem.mission, [Tour(vid, points) for vid, points in paths.items()])
    info["mission_time"] = plan.mission_time
    info["verified"] = plan.ok
    return paths, plan


def _solve_start(problem: _Transcription, x0: np.ndarray, label: str, *,
                 coarse: bool = False, window: bool = False, quasi_newton: bool = False,
                 abandon_above: float = math.inf) -> _Attempt:
    """Solve from x0, then correct the requirements of the model by what the verifier says.

    After each solve, a target whose exact information is short, or (its constraint being
    active) more than 3 margins over, gets its requirement in the NLP scaled by model/exact,
    and the NLP is solved again from its own solution and multipliers. The best verified
    round is kept (the last one when none verifies). A start whose first solve ends with a
    t_f above abandon_above is given up (`_Attempt.abandoned`): the re-solves only polish the
    local optimum it is in.
    """
    mission = problem.mission
    required = mission.required
    factors = np.full(len(mission.targets), 1.0 + _MARGIN)
    solves: list[dict] = []
    x, duals = x0, None
    if coarse:
        x, duals, info = problem.solve(x, factors, coarse=True, window=window,
                                       quasi_newton=quasi_newton)
        info["coarse"] = True
        solves.append(info)
        paths, plan = _verified(problem, x, info)
        behind = plan.mission_time > abandon_above
        if not info["success"] or behind:  # do not spend more runs on this start
            return _Attempt(label, x, paths, plan, solves, abandoned=behind)
    best: _Attempt | None = None
    for round_ in range(_CORRECTIONS + 1):
        x, duals, info = problem.solve(x, factors, window=window and duals is None,
                                       quasi_newton=quasi_newton, multipliers=duals)
        paths, plan = _verified(problem, x, info)
        solves.append(info)
        logger.info("baseline %s (N=%d, round %d): %s after %d iterations, t_f=%.6g, %s",
                    label, problem.nodes, round_, info["status"], info["iterations"],
                    plan.mission_time, "verified" if plan.ok else "NOT verified")
        attempt = _Attempt(label, x, paths, plan, solves)
        if best is None or attempt.key < best.key or not best.plan.ok:
            best = attempt
        if plan.verification.end_errors or not info["success"]:
            break
        if round_ == 0 and not coarse and plan.mission_time > abandon_above:
            best.abandoned = True
            break
        exact = plan.verification.collected
        model = problem.model_information(x)
        active = model <= required * factors * (1.0 + 1e-6)
        off = (exact < required) | (active & (exact > required * (1.0 + 3 * _MARGIN)))
        if not off.any():
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(exact > 0, model / exact, 2.0)
        factors = np.where(off, ratio * (1.0 + _MARGIN), factors)
    assert best is not None
    best.solves = solves
    return best


# How a start is tried: (nodes at the polyline's corners, coarse first solve, heading window,
# L-BFGS Hessian), in turn until one verifies. IPOPT's success from a given guess is erratic
# here, and each way rescued starts that the others lost on the 20 missions of benchmark d:
# corners are what finds poorly visible targets, whose pass radius is smaller than a grid
# step (equal spacing cuts the corner that reaches into it); the coarse solve eases a rough
# cold guess in; L-BFGS converged in under a second on two-vehicle polishes where the exact
# Hessian ran out of iterations, and failed on others that the exact Hessian solved.
# A warm start's result must come within this factor of the plan's t_f, or the next way is tried.
_WARM_SLACK = 1e-4
# A start whose first solve comes out this many times longer than the best verified t_f so far
# is abandoned: the re-solves only polish the local optimum it is in, and on the 20 missions of
# benchmark d they shortened a start's t_f by at most 3.6 % (median 0.3 %). Such a start can
# be costly: on a 3-target mission (tests), t_f 96.6 against 34.5 took 5 of the 7.4 s.
_ABANDON_FACTOR = 1.1
_WARM_TRIES = ((True, False, False, False), (True, False, False, True),
               (True, False, True, False), (False, True, True, False))
_COLD_TRIES = ((False, True, True, False), (True, False, False, False),
               (True, False, False, True))


def _solve_guess(problem: _Transcription, paths: Mapping[str, np.ndarray], label: str, *,
                 warm: bool, good_enough: float = math.inf,
                 abandon_above: float = math.inf) -> list[_Attempt]:
    """The attempts made from one start's paths: the ways of _WARM_TRIES (the planner's plan,
    near an optimum) or _COLD_TRIES, in turn, until one verifies with a t_f of at most
    good_enough (for a warm start: about the plan's own, which it must not lose), or one is
    abandoned (see `_solve_start`)."""
    attempts = []
    tries = _WARM_TRIES if warm else _COLD_TRIES
    for number, (corners, coarse, window, quasi_newton) in enumerate(tries):
        x0 = problem.guess(paths, corners=corners, coarse=coarse)
        attempts.append(_solve_start(problem, x0, label + (f" (try {number + 1})" if number
                                                           else ""),
                                     coarse=coarse, window=window, quasi_newton=quasi_newton,
                                     abandon_above=abandon_above))
        if attempts[-1].abandoned or (attempts[-1].plan.ok
                                      and attempts[-1].plan.mission_time <= good_enough):
            break
    return attempts


def solve_baseline(mission: Mission, *, initial: Plan | None = None, starts: int = 3,
                   nodes: int = 100, refine: bool = True, seed: int = 0,
                   max_iterations: int = 500, time_limit: float | None = None) -> Plan:
    """The optimal-control baseline for a mission, verified by the exact integrator.

    starts: cold starts, one per visiting order, the best few by the cheap estimate (0 with an
    `initial` plan uses the warm start only); initial: a plan (e.g. the planner's) used as a
    warm start in addition. nodes: shooting intervals per vehicle; refine: solve the best start
    again on 2 x nodes. max_iterations and time_limit (seconds; None: no limit, which keeps a
    run reproducible) bound each IPOPT solve. The plan's
    `solver` dict records every start (status, iterations, wall time, verified t_f) and which
    one won; `plan.ok` is False when even the best result does not verify.
    """
    if nodes < 4:
        raise InputError(f"nodes must be >= 4, got {nodes}")
    if starts < 0 or (starts == 0 and initial is None):
        raise InputError(f"starts must be >= 1 (or 0 with an initial plan), got {starts}")
    if initial is not None and initial.mission.vehicles != mission.vehicles:
        raise InputError("the initial plan is for a different fleet")
    began = time.perf_counter()
    problem = _Transcription(mission, nodes, max_iterations=max_iterations,
                             time_limit=time_limit)
    guesses: list[tuple[str, dict[str, np.ndarray]]] = []
    if initial is not None:
        guesses.append(("warm", initial.paths))
    orders = candidate_orders(mission, starts, seed=seed) if starts else []
    ids = [t.id for t in mission.targets]
    for order in orders:
        label = " | ".join(",".join(ids[j] for j in route) or "-" for route in order)
        guesses.append((f"order {label}", guess_paths(mission, order)))
    attempts: list[_Attempt] = []
    for label, paths in guesses:
        warm = label == "warm"
        verified = [a.plan.mission_time for a in attempts if a.plan.ok]
        attempts += _solve_guess(problem, paths, label, warm=warm, good_enough=(
            initial.mission_time * (1 + _WARM_SLACK) if warm and initial else math.inf),
            abandon_above=_ABANDON_FACTOR * min(verified, default=math.inf))
    best = min(attempts, key=lambda a: a.key)
    final, refinement = best, None
    if refine:
        fine = _Transcription(mission, 2 * nodes, max_iterations=max_iterations,
                              time_limit=time_limit)
        refined = _solve_start(fine, fine.refined(problem, best.x), f"{best.label} refined")
        refinement = refined.solves
        if refined.key <= best.key:
            final = refined
    wall = time.perf_counter() - began
    orders_found = visiting_orders(mission, final.paths)
    tours = [Tour(v.id, final.paths[v.id], orders_found[v.id]) for v in mission.vehicles]
    disks = visibility_disks(mission)
    solver = {
        "name": "baseline",
        "method": "direct multiple shooting, exact unicycle flow per interval, IPOPT",
        "nodes": nodes,
        "refine": refine,
        "final_nodes": 2 * nodes if final is not best else nodes,
        "starts": len(guesses),
        "warm_start": initial is not None,
        "seed": seed,
        "max_iterations": max_iterations,
        "solve_time_limit": time_limit,
        "regularisation": REGULARISATION,
        "margin": _MARGIN,
        "best_start": best.label,
        "attempts": [{"start": a.label, "solves": a.solves,
                      "mission_time": a.plan.mission_time, "verified": a.plan.ok,
                      "abandoned": a.abandoned} for a in attempts],
        "refinement": refinement,
        "verified": final.plan.ok,
        "wall_time": wall,
    }
    if not final.plan.ok:
        logger.warning("baseline: the best result does not verify (worst margin %.3g)",
                       final.plan.verification.worst_margin)
    return make_plan(mission, tours, clusters=disks.clusters, disk_radii=disks.radii,
                     solver=solver)


def turning(plan: Plan, radii: np.ndarray) -> dict[str, float]:
    """Total absolute heading change of the plan's paths inside and outside the disks of the
    given radii around the targets (radians): the paper's Proposition 1 says an optimal path
    of isolated targets turns inside the disks and flies nearly straight between them."""
    inside = outside = 0.0
    positions = plan.mission.positions
    radii = np.asarray(radii, dtype=float)
    for tour in plan.tours:
        points = tour.points
        if len(points) < 3:
            continue
        keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 0])
        points = points[keep]
        if len(points) < 3:
            continue
        delta, vertices = np.diff(points, axis=0), points[1:-1]
        angles = np.abs(np.diff(np.unwrap(np.arctan2(delta[:, 1], delta[:, 0]))))
        distance = np.hypot(vertices[:, None, 0] - positions[None, :, 0],
                            vertices[:, None, 1] - positions[None, :, 1])
        within = (distance <= radii[None, :]).any(axis=1)
        inside += float(angles[within].sum())
        outside += float(angles[~within].sum())
    return {"inside": inside, "outside": outside}


# ---------------------------------------------------------------------------------------------
# Planner and baseline side by side


@dataclass(frozen=True)
class Comparison:
    """The planner's plan and the baseline's for one mission, with their wall times (s)."""

    planner: Plan
    baseline: Plan
    planner_wall_time: float
    baseline_wall_time: float

    def rows(self) -> list[tuple[str, float, str, bool, float]]:
        """(method, verified t_f, satisfied targets, verified, wall time) per method."""
        out = []
        for name, plan, wall in (("planner", self.planner, self.planner_wall_time),
                                 ("baseline", self.baseline, self.baseline_wall_time)):
            satisfied = f"{int(plan.verification.satisfied.sum())}/{len(plan.mission.targets)}"
            out.append((name, plan.mission_time, satisfied, plan.ok, wall))
        return out

    @property
    def gap(self) -> float:
        """(planner t_f - baseline t_f) / baseline t_f: how much faster the baseline is."""
        return (self.planner.mission_time - self.baseline.mission_time) / max(
            self.baseline.mission_time, 1e-300)


def compare(mission: Mission, *, time_limit: float = 10.0, iterations: int | None = None,
            seed: int = 0, starts: int = 3, nodes: int = 100, refine: bool = True,
            max_iterations: int = 500, solve_time_limit: float | None = None,
            loiter_radius: float | None = None) -> Comparison:
    """Run the planner, then the baseline warm-started from its plan (plus `starts` cold
    starts), on the same mission. time_limit and iterations are the planner's;
    solve_time_limit bounds each IPOPT solve (seconds)."""
    from .planner import plan  # the planner is only needed here and for warm starts

    began = time.perf_counter()
    planned = plan(mission, time_limit=time_limit, iterations=iterations, seed=seed,
                   loiter_radius=loiter_radius)
    middle = time.perf_counter()
    baseline = solve_baseline(mission, initial=planned, starts=starts, nodes=nodes,
                              refine=refine, seed=seed, max_iterations=max_iterations,
                              time_limit=solve_time_limit)
    return Comparison(planned, baseline, middle - began, time.perf_counter() - middle)


def warm_start_plan(mission: Mission, *, time_limit: float = 10.0,
                    iterations: int | None = None, seed: int = 0,
                    loiter_radius: float | None = None) -> Plan | None:
    """The planner's plan as a warm start, or None (logged) when the planner finds the
    mission infeasible: the baseline then runs from cold starts only."""
    from .planner import plan

    try:
        return plan(mission, time_limit=time_limit, iterations=iterations, seed=seed,
                    loiter_radius=loiter_radius)
    except InfeasibleError as error:
        logger.warning("baseline: no warm start, the planner says: %s", error)
        return None


def save_comparison_picture(comparison: Comparison, path: str) -> None:
    """One PNG with the planner's paths (left) and the baseline's (right), same axes."""
    import matplotlib.pyplot as plt  # only when a picture is made

    from .plotting import plot_plan

    fig, axes = plt.subplots(1, 2, figsize=(15, 6.5))
    try:
        for ax, name, plan, wall in zip(
                axes, ("planner", "baseline"), (comparison.planner, comparison.baseline),
                (comparison.planner_wall_time, comparison.baseline_wall_time), strict=True):
            verdict = "verified" if plan.ok else "NOT verified"
            plot_plan(plan, ax, title=f"{name}: t_f = {plan.mission_time:.5g} s, {verdict}, "
                      f"{wall:.3g} s wall")
        # The same window on both sides, so the paths compare at a glance.
        points = np.vstack([t.points for p in (comparison.planner, comparison.baseline)
                            for t in p.tours] + [comparison.baseline.mission.positions])
        low, high = points.min(axis=0), points.max(axis=0)
        pad = 0.05 * max(float((high - low).max()), 1e-9)
        for ax in axes:
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlim(low[0] - pad, high[0] + pad)
            ax.set_ylim(low[1] - pad, high[1] + pad)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)
