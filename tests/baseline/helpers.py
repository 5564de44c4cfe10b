"""Shared pieces of the baseline tests: the vehicle of the tiny missions and the closed-form
approach stop."""

from __future__ import annotations

from scipy.optimize import brentq

from tourplan import Sensor, Vehicle
from tourplan.baseline import BaselineParams
from tourplan.sensing import segment_integrals

SPEED, BANDWIDTH = 2.0, 1.5
GAIN = BANDWIDTH / SPEED
QUICK = BaselineParams(nodes=40, starts=1, refine=False, max_iterations=300)


def vehicle(**extra: object) -> Vehicle:
    return Vehicle("v", 0.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH, **extra)


def approach_stop(sensor: Sensor, k: float, info: float, distance: float) -> float:
    """Where a vehicle flying straight at a target `distance` away has collected `info`."""
    def short(r: float) -> float:
        gathered = segment_integrals(sensor, [[0.0, 0.0]], [[distance - r, 0.0]],
                                     [[distance, 0.0]], [k])[0, 0]
        return GAIN * gathered - info

    return brentq(short, 1e-9, distance - 1e-9, xtol=1e-13)
