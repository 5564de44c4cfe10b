"""Verify and repair: shrink the disks of short targets until the integrator is satisfied, then
grow the disks of targets with a surplus and shorten the loiters of those that have one, while
the plan stays verified and gets faster."""

from __future__ import annotations

import numpy as np

from ..mission import Mission, Sensor
from ..stop import Stop
from ..tours import Tour
from ..verification import Verification
from .loiters import DiskState, check_loiter, circle_collects, start_loiter, sweep_collecting
from .tours import refine_and_verify

__all__ = ["repair", "grow_surplus", "trim_loiters"]

_SHRINK_FLOOR = 1e-3  # a disk shrunk below this fraction of its pass radius becomes a loiter
# The shares of a loiter's surplus that trim_loiters tries to take off it, in turn.
TRIM_SHARES = (0.9, 0.5, 0.25)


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
            circle = circle_collects(mission, state, j, state.loiter_sweep[j])
            state.loiter_sweep[j] = max(
                sweep_collecting(mission, state, j, circle + 1.1 * missing),
                state.loiter_sweep[j]) + 1e-3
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
    passes count too. A round is kept only if the plan still verifies and its mission time
    falls (see _trimmed)."""
    for _ in range(rounds):
        surplus = np.flatnonzero((result.ratios > 1.001) & (state.loiter_sweep > 0))
        trimmed = _trimmed(mission, orders, state, result, surplus, stop) if len(surplus) else None
        if trimmed is None:
            break
        state.loiter_sweep[:] = trimmed[0].loiter_sweep
        tours, result = trimmed[1], trimmed[2]
    return tours, result


def _trimmed(mission: Mission, orders: list[list[int]], state: DiskState, result: Verification,
             surplus: np.ndarray, stop: Stop
             ) -> tuple[DiskState, list[Tour], Verification] | None:
    """The plan with a share of each `surplus` target's surplus taken off what its circle
    collects (the sweep that collects that much less, from the circle's own integral), or
    None unless one verifies faster. Where a trial leaves targets short (the leg out of a
    tight circle starts elsewhere and collects less), their shares fall to the next of
    TRIM_SHARES and the others keep theirs (all fall when none of those can give less). Each trial
    is a checkpoint of `stop`'s deadline."""
    spare = result.collected[surplus] - mission.required[surplus]
    circles = [circle_collects(mission, state, j, state.loiter_sweep[j]) for j in surplus]
    level = np.zeros(len(surplus), dtype=int)  # each target's place in TRIM_SHARES
    while (level < len(TRIM_SHARES)).any():
        stop.checkpoint()
        shares = np.r_[TRIM_SHARES, 0.0][level]
        trial = state.copy()
        trial.loiter_sweep[surplus] = [
            max(sweep_collecting(mission, state, j, circle - share * extra), 1e-3) if share
            else state.loiter_sweep[j]
            for j, circle, extra, share in zip(surplus, circles, spare, shares, strict=True)]
        tours, trial_result = refine_and_verify(mission, orders, trial)
        if trial_result.ok:
            return (trial, tours, trial_result) if _faster(trial_result, result) else None
        # Those left short that can still give less; all, where none can (every trial then
        # raises some level: the loop ends).
        short = ~trial_result.satisfied[surplus] & (level < len(TRIM_SHARES))
        level[short if short.any() else slice(None)] += 1
        np.minimum(level, len(TRIM_SHARES), out=level)
    return None


def _faster(trial: Verification, than: Verification) -> bool:
    """Whether a trial plan verifies and ends earlier than `than` (beyond rounding)."""
    return trial.ok and trial.mission_time < than.mission_time * (1 - 1e-9)
