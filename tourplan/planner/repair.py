"""Verify and repair: shrink the disks of short targets until the integrator is satisfied, then
grow the disks of targets with a surplus while the plan stays verified and gets faster."""

from __future__ import annotations

import numpy as np

from ..mission import Mission, Sensor
from ..stop import Stop
from ..tours import Tour
from ..verification import Verification
from .loiters import DiskState, check_loiter, loiter_per_metre, start_loiter
from .tours import refine_and_verify

__all__ = ["repair", "grow_surplus", "trim_loiters"]

_SHRINK_FLOOR = 1e-3  # a disk shrunk below this fraction of its pass radius becomes a loiter


def repair(mission: Mission, state: DiskState, result: Verification,
           pass_radii: np.ndarray) -> None:
    """Shrink the disk of each short target (info grows roughly as 1/r^3), or lengthen its
    loiter by the missing information at the circle's rate; a disk shrunk to almost nothing
    becomes a loiter."""
    ratios = result.ratios  # a property: computed once, not once per short target
    for j in np.flatnonzero(~result.satisfied):
        ratio = float(ratios[j])
        target = mission.targets[j]
        if state.loiter_sweep[j] > 0:
            missing = target.info - result.collected[j]
            per_metre = float(loiter_per_metre(mission, state, j))
            state.loiter_sweep[j] += 1.1 * missing / per_metre / state.loiter_radius[j] + 1e-3
            check_loiter(mission, state, j)
            continue
        factor = min(0.97, 0.97 * max(ratio, 1e-3) ** (1.0 / 3.0))
        state.radii[j] *= max(factor, 0.3)
        reference = pass_radii[j] if pass_radii[j] > 0 else target.k
        if state.radii[j] < _SHRINK_FLOOR * reference or (
                mission.sensor is Sensor.SHANNON and ratio < 1e-9):
            start_loiter(mission, state, j)


def grow_surplus(mission: Mission, orders: list[list[int]], state: DiskState, tours: list[Tour],
                 result: Verification, stop: Stop, rounds: int = 3
                 ) -> tuple[list[Tour], Verification, int]:
    """Grow the disks of targets that collect much more than needed (neighbours' passes add
    up); keep a round only if the plan still verifies and its mission time falls. Each round
    is a checkpoint of `stop`'s deadline."""
    accepted = 0
    for _ in range(rounds):
        stop.checkpoint()
        surplus = (result.ratios > 1.15) & (state.loiter_sweep == 0)
        if not surplus.any():
            break
        trial = DiskState(state.radii.copy(), state.loiter_radius, state.loiter_sweep,
                          state.loiter_gain)
        trial.radii[surplus] *= np.minimum(1.25, (result.ratios[surplus] / 1.05) ** (1 / 3))
        trial_tours, trial_result = refine_and_verify(mission, orders, trial)
        if not _faster(trial_result, result):
            break
        state.radii[:] = trial.radii
        tours, result = trial_tours, trial_result
        accepted += 1
    return tours, result, accepted


def trim_loiters(mission: Mission, orders: list[list[int]], state: DiskState, tours: list[Tour],
                 result: Verification, stop: Stop, rounds: int = 3
                 ) -> tuple[list[Tour], Verification]:
    """Shorten the loiters of targets that collect more than needed: a loiter is sized as if
    its circle alone collected the requirement (`start_loiter`), but the approach and other
    passes count too. Each round takes a share of the surplus off every such sweep (at the
    circle's lap-averaged rate), the largest share that verifies; a round is kept only if
    the plan still verifies and its mission time falls. Each trial is a checkpoint of
    `stop`'s deadline."""
    for _ in range(rounds):
        surplus = np.flatnonzero((result.ratios > 1.001) & (state.loiter_sweep > 0))
        if not len(surplus):
            break
        per_radian = state.loiter_radius[surplus] * loiter_per_metre(mission, state, surplus)
        spare = (result.collected[surplus] - mission.required[surplus]) / per_radian
        for share in (0.9, 0.5, 0.25):
            stop.checkpoint()
            trial = state.copy()
            trial.loiter_sweep[surplus] = np.maximum(trial.loiter_sweep[surplus] - share * spare,
                                                     0.1 * trial.loiter_sweep[surplus])
            trial_tours, trial_result = refine_and_verify(mission, orders, trial)
            if _faster(trial_result, result):
                break
        else:
            break
        state.loiter_sweep[:] = trial.loiter_sweep
        tours, result = trial_tours, trial_result
    return tours, result


def _faster(trial: Verification, than: Verification) -> bool:
    """Whether a trial plan verifies and ends earlier than `than` (beyond rounding)."""
    return trial.ok and trial.mission_time < than.mission_time * (1 - 1e-9)
