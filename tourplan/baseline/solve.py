"""The baseline's search: starts, the ways each is tried, defect correction, refinement.

Every NLP solution is sampled as the polyline the verifier checks and verified by
`tourplan.verify`; every t_f reported is the verified one. The search is a multi-start over
the best few visiting orders (`tourplan.baseline.starts`) plus the planner's plan as a warm
start when one is given; the best verified result wins, and it is never worse than the warm
start: when no solve beats the warm start's tours, those are returned (re-verified). A result
that does not verify is returned too, marked (`plan.ok` and `stats.verified` False).

`BaselineParams.time_limit` is the whole search's budget (a `tourplan.stop.Stop`, asked
before each IPOPT run but the first, and by IPOPT's iteration callback within each run): once
spent, the running solve ends, no new one begins, and the best so far is returned. Each IPOPT
run is also capped by `solve_time_limit` on its own.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ..bounds import lower_bound
from ..errors import InputError
from ..geometry import visibility_disks
from ..mission import Mission
from ..stop import Stop
from ..tours import Plan, Tour, make_plan
from .model import MARGIN
from .params import BaselineParams
from .starts import candidate_orders, guess_paths
from .stats import BaselineStats, SolveRecord, StartRecord
from .transcription import Transcription
from .visits import visiting_orders

__all__ = ["solve_baseline"]

logger = logging.getLogger("tourplan")

# Defect-correction rounds after a solution that does not verify.
_CORRECTIONS = 3
# A warm start's result must come within this factor of the plan's t_f, or the next way is tried.
_WARM_SLACK = 1e-4
# A start whose first solve comes out this many times longer than the best verified t_f so far
# is abandoned: the re-solves only polish the local optimum it is in, and on the 20 missions of
# benchmark d they shortened a start's t_f by at most 3.6 % (median 0.3 %). Such a start can
# be costly: on a 3-target mission (tests), t_f 96.6 against 34.5 took 5 of the 7.4 s.
_ABANDON_FACTOR = 1.1
# How a start is tried: (nodes at the polyline's corners, extra nodes around poorly visible
# targets, coarse first solve, heading window, L-BFGS Hessian), in turn until one converges
# and verifies. IPOPT's success from a given guess is erratic here, and each way rescued
# starts that the others lost: on the 20 missions of benchmark d, corners found poorly visible
# targets, the coarse solve eased a rough cold guess in, and L-BFGS converged in under a
# second on two-vehicle polishes where the exact Hessian ran out of iterations (and failed on
# others that it solved). On the Corollary 1 test missions (4 targets, pass radius 0.53 m, a
# grid step of 2 m) the TSP order's first way ran out of 300 iterations on two of four; the
# second way (corners, extra nodes, coarse, no window: the window slowed that coarse solve
# from 20 to 930 iterations) converged in 20; the extra nodes alone, in the first way, lost
# another mission, so they are a way of their own.
_WARM_TRIES = ((True, False, False, False, False), (True, False, False, False, True),
               (True, False, False, True, False), (False, False, True, True, False))
_COLD_TRIES = ((False, False, True, True, False), (True, True, True, False, False),
               (True, False, False, False, False), (True, False, False, False, True))


def _rank(plan: Plan) -> tuple[int, float]:
    """Verified first, then by t_f (or, unverified, by how short the worst target is)."""
    if plan.ok:
        return (0, plan.mission_time)
    return (1, -plan.verification.worst_margin)


@dataclass
class _Attempt:
    """One start's outcome: the NLP solution and what the verifier says about its paths."""

    label: str
    x: np.ndarray
    paths: dict[str, np.ndarray]
    plan: Plan
    solves: list[SolveRecord]
    abandoned: bool = False

    @property
    def key(self) -> tuple[int, float]:
        return _rank(self.plan)

    @property
    def converged(self) -> bool:
        """Whether IPOPT's last run here ended at a local optimum."""
        return bool(self.solves) and self.solves[-1].converged

    def record(self) -> StartRecord:
        return StartRecord(self.label, tuple(self.solves), self.plan.mission_time,
                           self.plan.ok, self.abandoned)


def _spent(stop: Stop | None) -> bool:
    return stop is not None and stop()


def _verified(problem: Transcription, x: np.ndarray, run: SolveRecord
              ) -> tuple[dict[str, np.ndarray], Plan, SolveRecord]:
    """The paths of solution x, what the verifier says about them, and the run's record."""
    paths = problem.paths(x)
    plan = make_plan(problem.mission, [Tour(vid, points) for vid, points in paths.items()])
    return paths, plan, replace(run, mission_time=plan.mission_time, verified=plan.ok)


def _corrected(problem: Transcription, x: np.ndarray, plan: Plan, factors: np.ndarray
               ) -> np.ndarray | None:
    """Requirement factors for the next round, or None when none is off: a target whose exact
    information is short, or (its constraint being active) more than 3 margins over, gets its
    requirement in the NLP scaled by model/exact."""
    required = problem.mission.required
    exact = plan.verification.collected
    model = problem.model_information(x)
    active = model <= required * factors * (1.0 + 1e-6)
    off = (exact < required) | (active & (exact > required * (1.0 + 3 * MARGIN)))
    if not off.any():
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(exact > 0, model / exact, 2.0)
    return np.where(off, ratio * (1.0 + MARGIN), factors)


def _solve_start(problem: Transcription, x0: np.ndarray, label: str, *,
                 coarse: bool = False, window: bool = False, quasi_newton: bool = False,
                 abandon_above: float = math.inf, stop: Stop | None = None) -> _Attempt:
    """Solve from x0, then correct the model's requirements by what the verifier says
    (`_corrected`; the NLP is solved again from its own solution and multipliers, at most
    _CORRECTIONS rounds). The best verified round is kept (the last one when none verifies).
    A start whose first solve ends with a t_f above abandon_above is given up: the re-solves
    only polish the local optimum it is in. No re-solve begins once `stop` is spent."""
    factors = np.full(len(problem.mission.targets), 1.0 + MARGIN)
    solves: list[SolveRecord] = []
    x, duals = x0, None
    if coarse:
        x, duals, run = problem.solve(x, factors, coarse=True, window=window,
                                      quasi_newton=quasi_newton, stop=stop)
        paths, plan, run = _verified(problem, x, run)
        solves.append(run)
        behind = plan.mission_time > abandon_above
        if not run.converged or behind or _spent(stop):
            return _Attempt(label, x, paths, plan, solves, abandoned=behind)
    best: _Attempt | None = None
    for round_ in range(_CORRECTIONS + 1):
        if round_ and _spent(stop):
            break
        x, duals, run = problem.solve(x, factors, window=window and duals is None,
                                      quasi_newton=quasi_newton, multipliers=duals, stop=stop)
        paths, plan, run = _verified(problem, x, run)
        solves.append(run)
        logger.info("baseline %s (N=%d, round %d): %s after %d iterations, t_f=%.6g, %s",
                    label, problem.nodes, round_, run.status, run.iterations,
                    plan.mission_time, "verified" if plan.ok else "NOT verified")
        attempt = _Attempt(label, x, paths, plan, solves)
        if best is None or attempt.key < best.key or not best.plan.ok:
            best = attempt
        if plan.verification.end_errors or not run.converged:
            break
        if round_ == 0 and not coarse and plan.mission_time > abandon_above:
            best.abandoned = True
            break
        factors = _corrected(problem, x, plan, factors)
        if factors is None:
            break
    assert best is not None
    best.solves = solves
    return best


def _solve_guess(problem: Transcription, paths: Mapping[str, np.ndarray], label: str, *,
                 warm: bool, good_enough: float, abandon_above: float, stop: Stop | None,
                 first: bool) -> list[_Attempt]:
    """The attempts made from one start's paths: the ways of _WARM_TRIES (the planner's plan,
    near an optimum) or _COLD_TRIES, in turn, until one converges and verifies with a t_f of
    at most good_enough (for a warm start: about the plan's own, which it must not lose), or
    one is abandoned, or the budget is spent (the very first try of a run always runs).

    A try whose IPOPT run ended before convergence (out of iterations) is not the start's
    local optimum even when its path happens to verify: the next way is tried."""
    attempts: list[_Attempt] = []
    for number, (corners, focus, coarse, window, quasi_newton) in enumerate(
            _WARM_TRIES if warm else _COLD_TRIES):
        if not (first and number == 0) and _spent(stop):
            break
        x0 = problem.guess(paths, corners=corners, focus=focus, coarse=coarse)
        attempt = _solve_start(problem, x0, label + (f" (try {number + 1})" if number else ""),
                               coarse=coarse, window=window, quasi_newton=quasi_newton,
                               abandon_above=abandon_above, stop=stop)
        attempts.append(attempt)
        if attempt.abandoned or (attempt.plan.ok and attempt.converged
                                 and attempt.plan.mission_time <= good_enough):
            break
    return attempts


def _guesses(mission: Mission, params: BaselineParams, initial: Plan | None
             ) -> list[tuple[str, dict[str, np.ndarray]]]:
    """The starts in the order they are tried: the warm start, then the cold orders."""
    guesses = [("warm", initial.paths)] if initial is not None else []
    ids = [t.id for t in mission.targets]
    for order in candidate_orders(mission, params.starts, seed=params.seed) if params.starts \
            else []:
        label = " | ".join(",".join(ids[j] for j in route) or "-" for route in order)
        guesses.append((f"order {label}", guess_paths(mission, order)))
    return guesses


def _check(mission: Mission, params: BaselineParams, initial: Plan | None) -> None:
    if params.starts == 0 and initial is None:
        raise InputError("starts must be >= 1 (or 0 with an initial plan), got 0")
    if initial is not None and params.cold:
        raise InputError("a cold baseline (cold=True) takes no initial plan")
    if initial is not None and initial.mission.vehicles != mission.vehicles:
        raise InputError("the initial plan is for a different fleet")


def solve_baseline(mission: Mission, *, params: BaselineParams | None = None,
                   initial: Plan | None = None) -> Plan:
    """The optimal-control baseline for a mission, verified by the exact integrator.

    params: the settings (`BaselineParams`; defaults when None). initial: a plan (e.g. the
    planner's) used as a warm start besides the cold starts; the result is never worse than
    it. The plan's `solver` is a `BaselineStats`; `plan.ok` is False when even the best result
    does not verify.
    """
    params = params or BaselineParams()
    _check(mission, params, initial)
    began = time.perf_counter()
    stop = Stop(seconds=params.time_limit) if params.time_limit is not None else None
    problem = Transcription(mission, params.nodes, max_iterations=params.max_iterations,
                            solve_time_limit=params.solve_time_limit)
    guesses = _guesses(mission, params, initial)
    attempts: list[_Attempt] = []
    for label, paths in guesses:
        if attempts and _spent(stop):
            break
        warm = label == "warm"
        verified = [a.plan.mission_time for a in attempts if a.plan.ok]
        attempts += _solve_guess(
            problem, paths, label, warm=warm, stop=stop, first=not attempts,
            good_enough=initial.mission_time * (1 + _WARM_SLACK) if warm and initial
            else math.inf, abandon_above=_ABANDON_FACTOR * min(verified, default=math.inf))
    best = min(attempts, key=lambda a: a.key)
    final, refinement = best, None
    if params.refine and not _spent(stop):
        fine = Transcription(mission, 2 * params.nodes, max_iterations=params.max_iterations,
                             solve_time_limit=params.solve_time_limit)
        refined = _solve_start(fine, fine.refined(problem, best.x), f"{best.label} refined",
                               stop=stop)
        refinement = refined.record()
        if refined.key <= best.key:
            final = refined
    orders = visiting_orders(mission, final.paths)
    tours = [Tour(v.id, final.paths[v.id], orders[v.id]) for v in mission.vehicles]
    kept = False
    if initial is not None:
        replayed = make_plan(mission, initial.tours)
        if _rank(replayed) < final.key:
            logger.warning("baseline: the reference did not improve on the planner (best "
                           "t_f %.6g s%s, against %.6g s): the planner's tours are kept",
                           final.plan.mission_time,
                           "" if final.plan.ok else ", which does not verify",
                           replayed.mission_time)
            tours, kept = list(initial.tours), True
    disks = visibility_disks(mission)
    plan = make_plan(mission, tours, clusters=disks.clusters, disk_radii=disks.radii,
                     bound=lower_bound(mission))
    if not plan.ok:
        logger.warning("baseline: the best result does not verify (worst margin %.3g)",
                       plan.verification.worst_margin)
    stats = BaselineStats(
        params=params, starts=tuple(a.record() for a in attempts), refinement=refinement,
        winner="warm start (kept)" if kept else final.label,
        final_nodes=2 * params.nodes if final is not best else params.nodes,
        verified=plan.ok, warm_start=initial is not None, warm_start_kept=kept,
        budget_spent=stop is not None and stop.remaining_seconds() <= 0,
        wall_s=time.perf_counter() - began)
    return replace(plan, solver=stats)
