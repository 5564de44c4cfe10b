"""The baseline's NLP: the paper's minimum-time problem by direct multiple shooting.

Per vehicle the unicycle states X, Y (and the heading psi when the vehicle has a turn radius),
heading (free turns) or heading rate (|psi'| <= V / turn_radius) as the control, its own free
end time T_v <= t_f, and interval i lasting fraction_i x T_v, the fractions fixed per start
(the start's grid, see `tourplan.baseline.starts.place_nodes`).

- On an interval the control is constant, so the unicycle flow is integrated exactly (a
  straight leg, or a circular arc written with sinc so that it stays smooth at zero turn
  rate): the most stable integrator there is, and the one whose path the verifier re-flies.
- The information gathered on an interval is the integral of the rate along the leg
  (`tourplan.nlp`). Information states (per vehicle and target, as fractions of the
  requirement) are its running sums, J_0 = 0, J_{i+1} = J_i + share_i, sum_v J_v,N >=
  factor: every constraint stays local to one interval, so the Jacobian stays banded (built
  and evaluated in milliseconds, through a CasADi map over the intervals).
- One interval's share is capped smoothly at _LEG_CAP requirements (share / (1 + share /
  100)): a leg straight through a target would otherwise bring values and derivatives of 1e6
  and more into the Newton steps.
- A coarse solve (the first from a cold start) regularises the rate _COARSE_FACTOR times
  more and adds a small penalty on squared heading changes; a window can keep headings near
  the guess's. Without these, IPOPT's Newton steps in the headings (a heading moves a node by
  only V h per radian) folded legs back and forth and it failed on about a third of the
  starts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..geometry import CHORD_TOLERANCE, path_length
from ..mission import Mission, Vehicle
from ..nlp import StopCallback, arc_information, ca, sinc, straight_information
from ..stop import Stop
from .model import radii, regularisation, scaling
from .starts import IDLE_WEIGHT, place_nodes
from .stats import SolveRecord

__all__ = ["Transcription"]

# Weight of the squared heading changes (times N) in a coarse solve: it makes the Hessian
# positive in the heading directions, so that IPOPT does not fold legs back and forth.
_SMOOTHING = 1e-4
# Cap of one interval's contribution, in requirements.
_LEG_CAP = 100.0
# In a coarse solve the rate is regularised this many times more (eps_j = 0.3 x pass radius:
# a leg through a target then collects at most ~40 times the requirement, not ~1e6 times).
_COARSE_FACTOR = 30.0
# In a solve from a guess, every node stays within this fraction of the mission's extent of
# the guess's node: a trust region. Without it, IPOPT's first steps could carry the path far
# from the guess and not come back (on benchmark d, polishing two-vehicle plans ran out of
# iterations at t_f 30-100 % above the plan's); with it, 19 of 20 polishes converged from
# the first try. The defect-correction re-solves that follow are free of it.
_TRUST_BOX = 0.1
# With a window, headings stay within this many radians of the guess's.
_HEADING_WINDOW = 0.5 * math.pi
# Gauss-Legendre points per interval for the quadrature of the rate along an arc.
_GAUSS_POINTS = 6
# IPOPT settings beyond the defaults.
_IPOPT: dict[str, object] = {"ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-9}
# Chords of an arc stay within this fraction of the turn radius (the spec's 1e-3).


@dataclass
class _Layout:
    """Where one vehicle's variables sit in the decision vector."""

    time: int  # T_v
    xy: slice  # 2 (N+1): X nodes then Y nodes
    heading: slice  # psi: N controls (free turns) or N + 1 states (turn radius)
    rate: slice | None  # omega: N controls (turn radius only)
    turning: bool
    fractions: slice  # h_i / T_v: fixed per start (the grid), so held by equal bounds
    information: slice  # J: n x (N + 1) information states, column-major


@dataclass
class _Builder:
    """The NLP's pieces as they are declared: variables with bounds, constraints with bounds."""

    variables: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)
    constraints: list = field(default_factory=list)
    g_lower: list = field(default_factory=list)
    g_upper: list = field(default_factory=list)
    size: int = 0

    def variable(self, symbol: ca.MX, lo: np.ndarray | float, hi: np.ndarray | float) -> slice:
        """Declare a vector of variables; its slice in the decision vector."""
        count = symbol.shape[0]
        self.variables.append(symbol)
        self.lower.append(np.broadcast_to(lo, count).astype(float))
        self.upper.append(np.broadcast_to(hi, count).astype(float))
        self.size += count
        return slice(self.size - count, self.size)

    def constrain(self, expression: ca.MX, lo: float, hi: float) -> None:
        self.constraints.append(expression)
        self.g_lower += [lo] * expression.shape[0]
        self.g_upper += [hi] * expression.shape[0]


@dataclass
class _Block:
    """One vehicle's part of the NLP: its layout, end time and terms of the objective."""

    layout: _Layout
    total: ca.MX
    bends: ca.MX
    contribution: ca.MX
    information: ca.MX  # per target, nats, at the vehicle's end


class Transcription:
    """The multiple-shooting NLP for one mission and grid size, built once, solved per start."""

    def __init__(self, mission: Mission, nodes: int, *, max_iterations: int,
                 solve_time_limit: float | None) -> None:
        self.mission = mission
        self.nodes = nodes
        self.scaling = scale = scaling(mission)
        fine = regularisation(mission) / scale.length
        self.eps2 = {False: fine**2, True: (fine * _COARSE_FACTOR) ** 2}
        self._targets = (mission.positions - scale.origin) / scale.length
        self._k = mission.visibility / scale.length
        gauss_x, gauss_w = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
        self._tau, self._weights = 0.5 * (gauss_x + 1.0), 0.5 * gauss_w
        eps2 = ca.MX.sym("eps2", len(mission.targets))
        t_final = ca.MX.sym("t_f")
        builder = _Builder()
        longest = self._longest_time()
        blocks = [self._vehicle_block(builder, v, vehicle, t_final, eps2, longest)
                  for v, vehicle in enumerate(mission.vehicles)]
        self.layouts = [block.layout for block in blocks]
        self.final_slot = builder.variable(t_final, 0.0, longest).start
        self._assemble(builder, blocks, t_final, eps2, max_iterations, solve_time_limit)

    def _longest_time(self) -> float:
        """A bound on every T_v, never active at a sensible optimum but keeping IPOPT from
        wandering off: ten times the time of the slowest vehicle visiting every target centre
        in index order (scaled)."""
        tour = np.vstack([[0.0, 0.0], self._targets])
        return 10.0 * (path_length(tour) + 2.0) * (
            self.scaling.speed / min(v.speed for v in self.mission.vehicles))

    def _vehicle_block(self, builder: _Builder, v: int, vehicle: Vehicle, t_final: ca.MX,
                       eps2: ca.MX, longest: float) -> _Block:
        """Variables and constraints of one vehicle: the nodes (within the mission's box grown
        by its size, pinned at the start and a given end), headings, turn rates, the grid
        fractions, the flow between nodes and the information states."""
        nodes, scale = self.nodes, self.scaling
        speed = vehicle.speed / scale.speed
        turning = vehicle.turn_radius > 0
        total = ca.MX.sym(f"T{v}")
        time_slot = builder.variable(total, 0.0, longest).start
        xs, ys = ca.MX.sym(f"x{v}", nodes + 1), ca.MX.sym(f"y{v}", nodes + 1)
        lo, hi = np.full((2, nodes + 1), -1.5), np.full((2, nodes + 1), 1.5)
        lo[:, 0] = hi[:, 0] = (np.array(vehicle.start) - scale.origin) / scale.length
        if vehicle.end is not None:
            lo[:, -1] = hi[:, -1] = (np.array(vehicle.end) - scale.origin) / scale.length
        xy_slot = builder.variable(ca.vertcat(xs, ys), lo.ravel(), hi.ravel())
        # Turning vehicles: heading states psi_0..psi_N and turn-rate controls; free turns:
        # one heading control per interval (psi_0 fixed by a given start heading either way).
        psi = ca.MX.sym(f"psi{v}", nodes + 1 if turning else nodes)
        psi_lo, psi_hi = np.full(psi.shape[0], -np.inf), np.full(psi.shape[0], np.inf)
        if vehicle.heading is not None:
            psi_lo[0] = psi_hi[0] = vehicle.heading
        heading_slot = builder.variable(psi, psi_lo, psi_hi)
        rate_slot, controls = None, ca.DM.zeros(1, nodes)
        if turning:
            omega = ca.MX.sym(f"omega{v}", nodes)
            bound = speed / (vehicle.turn_radius / scale.length)
            rate_slot, controls = builder.variable(omega, -bound, bound), omega.T
        # The grid: variables held fixed (equal bounds, set per start from its guess), so
        # that one NLP serves every start while each start's nodes sit where it put them.
        fractions = ca.MX.sym(f"f{v}", nodes)
        fraction_slot = builder.variable(fractions, 0.0, 1.0)

        interval = self._interval(turning, speed).map(nodes)
        following, gathered = interval(xs[:-1].T, ys[:-1].T, psi[:nodes].T, controls,
                                       (total * fractions).T, ca.repmat(eps2, 1, nodes))
        builder.constrain(xs[1:] - following[0, :].T, 0.0, 0.0)
        builder.constrain(ys[1:] - following[1, :].T, 0.0, 0.0)
        if turning:
            builder.constrain(psi[1:] - following[2, :].T, 0.0, 0.0)
        count = len(self.mission.targets)
        states = ca.MX.sym(f"I{v}", count * (nodes + 1))
        first = np.full((count, nodes + 1), np.inf)
        first[:, 0] = 0.0
        info_slot = builder.variable(states, -first.ravel(order="F"), first.ravel(order="F"))
        grid = ca.reshape(states, count, nodes + 1)
        raw = gathered * ca.repmat(ca.DM(vehicle.gain * scale.length / self.mission.required),
                                   1, nodes)
        contribution = raw / (1 + raw / _LEG_CAP)
        builder.constrain(ca.vec(grid[:, 1:] - grid[:, :-1] - contribution), 0.0, 0.0)
        builder.constrain(total - t_final, -np.inf, 0.0)
        layout = _Layout(time_slot, xy_slot, heading_slot, rate_slot, turning, fraction_slot,
                         info_slot)
        return _Block(layout, total, psi[1:] - psi[:-1], contribution,
                      grid[:, -1] * ca.DM(self.mission.required))

    def _assemble(self, builder: _Builder, blocks: list[_Block], t_final: ca.MX, eps2: ca.MX,
                  max_iterations: int, solve_time_limit: float | None) -> None:
        """The requirement constraints, the objective (t_f, plus the idle weight on the mean
        vehicle time, plus the coarse solve's smoothing) and IPOPT's options."""
        required = self.mission.required
        factors = ca.MX.sym("factors", len(required))
        smoothing = ca.MX.sym("smoothing")
        information = sum((block.information for block in blocks), ca.MX.zeros(len(required)))
        builder.constrain(information / ca.DM(required) - factors, 0.0, np.inf)
        x = ca.vertcat(*builder.variables)
        totals = ca.vertcat(*[block.total for block in blocks])
        objective = (t_final + IDLE_WEIGHT * ca.sum1(totals) / len(blocks)
                     + smoothing * self.nodes * ca.sumsqr(ca.vertcat(*[b.bends for b in blocks])))
        self.lower, self.upper = np.concatenate(builder.lower), np.concatenate(builder.upper)
        self.g_lower = np.array(builder.g_lower, dtype=float)
        self.g_upper = np.array(builder.g_upper, dtype=float)
        self._contribution = ca.Function("contributions", [x, eps2],
                                         [block.contribution for block in blocks])
        self._information = ca.Function("information", [x, eps2], [information])
        options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                   "ipopt.max_iter": int(max_iterations), **_IPOPT}
        if solve_time_limit is not None:
            options["ipopt.max_wall_time"] = float(solve_time_limit)
        self._nlp = {"x": x, "f": objective, "g": ca.vertcat(*builder.constraints),
                     "p": ca.vertcat(factors, smoothing, eps2)}
        self._deadline = StopCallback(self._nlp)
        self._options = {**options, "iteration_callback": self._deadline}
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

    def _interval(self, turning: bool, speed: float) -> ca.Function:
        """(x, y, psi, omega, h) -> (the state after h, the integral of the rate on the way):
        the exact unicycle flow, an arc at turn rate omega or a straight leg at heading psi."""
        x0, y0, psi, omega, step = (ca.SX.sym(name) for name in ("x", "y", "psi", "omega", "h"))
        eps2 = ca.SX.sym("eps2", len(self._k))
        sensor, targets, k = self.mission.sensor, self._targets, self._k
        leg = speed * step
        if turning:
            turn = omega * step
            chord = leg * sinc(turn / 2)
            following = ca.vertcat(x0 + chord * ca.cos(psi + turn / 2),
                                   y0 + chord * ca.sin(psi + turn / 2), psi + turn)
            gathered = arc_information(sensor, x0, y0, psi, turn, leg, targets, k, eps2,
                                       self._tau, self._weights)
        else:
            dx, dy = leg * ca.cos(psi), leg * ca.sin(psi)
            following = ca.vertcat(x0 + dx, y0 + dy, psi)
            gathered = straight_information(sensor, x0, y0, dx, dy, leg, targets, k, eps2)
        return ca.Function("interval", [x0, y0, psi, omega, step, eps2], [following, gathered])

    # -- guesses and solutions -----------------------------------------------------------------

    def guess(self, paths: Mapping[str, np.ndarray], *, corners: bool, focus: bool,
              coarse: bool) -> np.ndarray:
        """Decision vector from polylines: nodes and grid by `place_nodes` (at the corners, or
        at equal arc length; with focus, extra nodes around poorly visible targets), headings from
        the legs, turn rates from heading differences (clipped to the bound); the information
        states under the next solve's regularisation."""
        scale = self.scaling
        x0 = np.zeros(len(self.lower))
        finals = []
        for vehicle, layout in zip(self.mission.vehicles, self.layouts, strict=True):
            passes, _ = radii(self.mission, vehicle.gain)
            points = np.asarray(paths.get(vehicle.id, [vehicle.start]), dtype=float)
            nodes, length, fractions = place_nodes(
                (points - scale.origin) / scale.length, self.nodes, corners=corners,
                focus=np.column_stack([self._targets, passes / scale.length]) if focus else None)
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

    def _bounds(self, x0: np.ndarray, *, window: bool, trust: bool
                ) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds for a solve from x0: its grid held fixed, optionally the heading
        window and the trust region around its nodes."""
        lower, upper = self.lower.copy(), self.upper.copy()
        for layout in self.layouts:
            lower[layout.fractions] = upper[layout.fractions] = x0[layout.fractions]
            if window:
                free = self.lower[layout.heading] < self.upper[layout.heading]
                centre = x0[layout.heading]
                lower[layout.heading] = np.where(free, centre - _HEADING_WINDOW,
                                                 self.lower[layout.heading])
                upper[layout.heading] = np.where(free, centre + _HEADING_WINDOW,
                                                 self.upper[layout.heading])
            if trust:
                lower[layout.xy] = np.maximum(lower[layout.xy], x0[layout.xy] - _TRUST_BOX)
                upper[layout.xy] = np.minimum(upper[layout.xy], x0[layout.xy] + _TRUST_BOX)
        return lower, upper

    def solve(self, x0: np.ndarray, factors: np.ndarray, *, coarse: bool = False,
              window: bool = False, quasi_newton: bool = False,
              multipliers: tuple[np.ndarray, np.ndarray] | None = None,
              stop: Stop | None = None
              ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], SolveRecord]:
        """One IPOPT run from x0 (and multipliers, for a re-solve) with requirement factors;
        the solution, its multipliers and the run's record (not yet verified).

        coarse: the coarse solve (see the module). window: keep the headings within
        _HEADING_WINDOW of x0's. quasi_newton: see `_solver`. A solve from a guess (no
        multipliers) keeps every node within _TRUST_BOX of x0's. stop: the run's budget;
        the solve ends (User_Requested_Stop) at the first iteration after its clock is
        spent."""
        started = time.perf_counter()
        solver = self._solver(multipliers is not None, quasi_newton)
        extra = {} if multipliers is None else {"lam_x0": multipliers[0],
                                                "lam_g0": multipliers[1]}
        lower, upper = self._bounds(x0, window=window, trust=multipliers is None)
        parameters = np.concatenate([factors, [_SMOOTHING if coarse else 0.0],
                                     self.eps2[coarse]])
        self._deadline.stop = stop
        try:
            result = solver(x0=x0, lbx=lower, ubx=upper, lbg=self.g_lower, ubg=self.g_upper,
                            p=parameters, **extra)
        finally:
            self._deadline.stop = None
        stats = solver.stats()
        record = SolveRecord(status=str(stats.get("return_status")),
                             iterations=int(stats.get("iter_count", -1)),
                             converged=bool(stats.get("success", False)),
                             wall_s=time.perf_counter() - started, coarse=coarse)
        duals = (np.asarray(result["lam_x"], dtype=float).ravel(),
                 np.asarray(result["lam_g"], dtype=float).ravel())
        return np.asarray(result["x"], dtype=float).ravel(), duals, record

    def paths(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The polylines the verifier checks: the shooting nodes, with each arc of a turning
        vehicle replaced by chords within CHORD_TOLERANCE x turn radius."""
        scale = self.scaling
        out = {}
        for vehicle, layout in zip(self.mission.vehicles, self.layouts, strict=True):
            xy = x[layout.xy].reshape(2, -1).T
            if layout.turning:
                xy = self._chords(vehicle, layout, x, xy)
            points = xy * scale.length + scale.origin
            points[0] = vehicle.start
            if vehicle.end is not None:
                points[-1] = vehicle.end
            out[vehicle.id] = points
        return out

    def _chords(self, vehicle: Vehicle, layout: _Layout, x: np.ndarray, xy: np.ndarray
                ) -> np.ndarray:
        """A turning vehicle's nodes with chords of each arc between them (scaled units)."""
        scale = self.scaling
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
                allowed = 2 * math.acos(max(-1.0, 1 - CHORD_TOLERANCE * radius / rho))
                count = max(1, math.ceil(abs(turn) / allowed))
            t = np.arange(1, count) / count
            half = turn * t / 2
            chord = leg * t * np.sinc(half / np.pi)
            inner = np.column_stack([xy[i, 0] + chord * np.cos(psi[i] + half),
                                     xy[i, 1] + chord * np.sin(psi[i] + half)])
            pieces += [inner, xy[i + 1:i + 2]]
        return np.vstack(pieces)

    def refined(self, coarse: Transcription, x: np.ndarray) -> np.ndarray:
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
                states = np.empty(2 * coarse.nodes + 1)
                states[0::2], states[1::2] = heading, heading[:-1] + half_turn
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
