"""Disk radii and loiters: the state that the planner's verify-and-repair rounds adjust.

Under shannon, a target that even a pass straight through cannot satisfy is loitered over: a
circle through it flown for as many radians as its requirement needs, so that every lap passes
over the target. A loiter is flown at the serving vehicle's own circle (its turn radius; a
free-turn vehicle's the user's loiter radius, else k/2) with that vehicle's gain: before
routing each loiter is sized for the vehicle that would fly it fastest, and once the routes
are known, for the vehicle that flies it.

A circle through the target rather than around it: for k well below the radius (a vehicle
with a wide turn) the centred circle stays at range r all lap, collecting about k^4 / r^4 per
metre, while the circle through it collects about a pass straight through per lap (4.4 k):
on k = 2 m and a 15 m turn radius, 600 times more per lap; still 8 % more at r = k/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import cumulative_trapezoid

from ..errors import InfeasibleError
from ..geometry.polyline import segment_lengths
from ..mission import Mission, Sensor, Vehicle
from ..sensing import rate

__all__ = ["DEFAULT_LOITER_FRACTION", "MAX_LOITER_LAPS", "DiskState", "initial_state",
           "start_loiter", "check_loiter", "loiter_circle", "loiter_rate", "assign_loiters",
           "size_loiter", "loiter_seconds", "loiter_collected",
           "loiter_sweep_for", "circle_collects", "sweep_collecting"]

# Loiter circle radius where the vehicle has no turn radius and the user gave none: this
# fraction of the target's k. At r = k/2 a circle collects w ln 17 per second, so one lap
# (pi k metres) gets about what a pass straight through the target does.
DEFAULT_LOITER_FRACTION = 0.5
MAX_LOITER_LAPS = 10_000


@dataclass
class DiskState:
    """What the repair loop adjusts: disk radii and loiter sweeps per target."""

    radii: np.ndarray  # current disk radius (turning points stay within it)
    loiter_radius: np.ndarray  # circle radius of a loiter (per target, for its vehicle)
    loiter_sweep: np.ndarray  # radians flown around the target; 0 = no loiter
    loiter_gain: np.ndarray  # w/V of the vehicle the loiter is sized for

    def copy(self) -> DiskState:
        return DiskState(self.radii.copy(), self.loiter_radius.copy(), self.loiter_sweep.copy(),
                         self.loiter_gain.copy())


def loiter_circle(vehicle: Vehicle, k: float, loiter_radius: float | None) -> float:
    """The circle a vehicle loiters on: its turn radius, or for free turns the user's loiter
    radius, else DEFAULT_LOITER_FRACTION x k."""
    if vehicle.turn_radius > 0:
        return vehicle.turn_radius
    return loiter_radius if loiter_radius is not None else DEFAULT_LOITER_FRACTION * k


# The circle through a target is scale-free: its lap-averaged shannon rate depends on
# u = radius / k alone. It is tabulated once over these decades of u (40 points each) and
# read off by interpolation in log-log (smooth there: relative error below 2e-4); beyond,
# the asymptotes, within 1e-6 of it there: sqrt(2) / u for wide circles (one pass per lap,
# 2 pi sqrt(2) k nats, over 2 pi r metres), -4 ln u for tight ones (always within r << k).
_TABLE_DECADES = (-3.0, 3.0)
# Half a lap of the circle through a target, at angles t = pi e^s from it for s in this range
# (below e^-40 lies less than 1e-15 of a lap): the nodes of every integral along the circle.
# In s (t dt = ds) the integrand is smooth, and the peak of width ~1/u at the target is
# spread over many nodes.
_HALF_LAP_S = np.linspace(-40.0, 0.0, 3001)
_HALF_LAP_ANGLES = math.pi * np.exp(_HALF_LAP_S)


def _along_half_lap(u: np.ndarray | float) -> np.ndarray:
    """t ln(1 + (2 u sin(t/2))^-4) at the nodes' angles t (the shannon rate at range
    2 u k sin(t/2), times t: the integrand in s), one row per u."""
    ranges = 2.0 * np.asarray(u, dtype=float)[..., None] * np.sin(_HALF_LAP_ANGLES / 2.0)
    return _HALF_LAP_ANGLES * np.log1p(ranges ** -4.0)


@lru_cache(maxsize=1)
def _through_table() -> tuple[np.ndarray, np.ndarray]:
    """log10 u and log10 of the lap-averaged rate: (1/pi) of the half lap's integral."""
    log_u = np.linspace(*_TABLE_DECADES, 241)
    integrand = _along_half_lap(10.0 ** log_u)
    return log_u, np.log10(np.trapezoid(integrand, _HALF_LAP_S, axis=1) / math.pi)


def loiter_rate(sensor: Sensor | str, k: np.ndarray | float,
                radius: np.ndarray | float) -> np.ndarray:
    """Information per metre of path (at unit gain w/V) on a circle of `radius` through the
    target, averaged over a lap (at angle t from the target the range is 2 r sin(t/2)).
    Under low-snr a pass through the target already collects without bound (no loiter is
    ever needed there); the centred circle's rate stands in, a lower bound."""
    if Sensor(sensor) is Sensor.LOW_SNR:
        return rate(sensor, k, radius)
    log_u = np.log10(np.asarray(radius, dtype=float) / np.asarray(k, dtype=float))
    grid, log_rate = _through_table()
    inside = 10.0 ** np.interp(log_u, grid, log_rate)
    u = 10.0 ** log_u
    return np.where(log_u > grid[-1], math.sqrt(2.0) / u,
                    np.where(log_u < grid[0], -4.0 * np.log(u), inside))


@lru_cache(maxsize=256)  # 24 kB each: the circles of a mission's few k and vehicles
def _half_lap(u: float) -> np.ndarray:
    """The shannon information (per unit gain, per metre of radius) that a circle of radius
    u k through a target collects from it up to each of the nodes' angles: a vehicle leaving
    the target collects the most in its first radians."""
    return cumulative_trapezoid(_along_half_lap(u), _HALF_LAP_S, initial=0.0)


def loiter_collected(sensor: Sensor | str, k: float, radius: float, sweep: float) -> float:
    """Information (per unit gain) that `sweep` radians of the circle of `radius` through a
    target collect from it, from the target on (laps, then the part of one). Under low-snr the
    lap-averaged rate (see loiter_rate), linear in the sweep."""
    if Sensor(sensor) is Sensor.LOW_SNR:
        return float(loiter_rate(sensor, k, radius)) * radius * sweep
    angle, collected = _HALF_LAP_ANGLES, _half_lap(radius / k)
    lap = 2.0 * collected[-1]
    laps, rest = divmod(sweep, 2.0 * math.pi)
    part = (np.interp(rest, angle, collected) if rest <= math.pi else
            lap - np.interp(2.0 * math.pi - rest, angle, collected))
    return radius * (laps * lap + float(part))


def loiter_sweep_for(sensor: Sensor | str, k: float, radius: float, info: float) -> float:
    """Radians of the circle of `radius` through a target, from the target on, that collect
    `info` (per unit gain) from it: the inverse of loiter_collected."""
    if Sensor(sensor) is Sensor.LOW_SNR:
        return info / (float(loiter_rate(sensor, k, radius)) * radius)
    angle, collected = _HALF_LAP_ANGLES, _half_lap(radius / k)
    half, lap = collected[-1], 2.0 * collected[-1]
    laps, rest = divmod(max(info, 0.0) / radius, lap)
    part = (np.interp(rest, collected, angle) if rest <= half else
            2.0 * math.pi - np.interp(lap - rest, collected, angle))
    return 2.0 * math.pi * laps + float(part)


def loiter_seconds(mission: Mission, vehicle: Vehicle, j: int, radius: float) -> float:
    """Seconds `vehicle` loiters over target j on a circle of `radius` to collect its
    requirement there."""
    target = mission.targets[j]
    sweep = loiter_sweep_for(mission.sensor, target.k, radius, target.info / vehicle.gain)
    return sweep * radius / vehicle.speed


def initial_state(mission: Mission, pass_radii: np.ndarray,
                  loiter_radius: float | None) -> DiskState:
    """Pass radii as disks; loiters where no pass can suffice, each sized for the vehicle
    that would fly it fastest (routing sees that loiter's length). Every other target's
    circle and gain, should a repair turn it into a loiter, are those of the vehicle with the
    best lap-averaged rate (one array operation per vehicle, for missions of any size)."""
    n = len(mission.targets)
    state = DiskState(radii=pass_radii.astype(float).copy(), loiter_radius=np.zeros(n),
                      loiter_sweep=np.zeros(n), loiter_gain=np.zeros(n))
    k, info = mission.visibility, mission.required
    fastest = np.full(n, np.inf)
    for v in mission.vehicles:  # the least (seconds, circle, gain), the first vehicle on ties
        circle = (np.full(n, v.turn_radius) if v.turn_radius > 0 else
                  np.full(n, float(loiter_radius)) if loiter_radius is not None else
                  DEFAULT_LOITER_FRACTION * k)
        seconds = info / (v.bandwidth * loiter_rate(mission.sensor, k, circle))
        better = (seconds < fastest) | ((seconds == fastest) & (
            (circle < state.loiter_radius)
            | ((circle == state.loiter_radius) & (v.gain < state.loiter_gain))))
        fastest[better], state.loiter_radius[better] = seconds[better], circle[better]
        state.loiter_gain[better] = v.gain
    for j in np.flatnonzero(state.radii <= 0):
        fastest_vehicle = mission.vehicles[int(np.argmin(seconds_each(mission, j, loiter_radius)))]
        size_loiter(mission, state, j, fastest_vehicle, loiter_radius)
    return state


def seconds_each(mission: Mission, j: int, loiter_radius: float | None) -> list[float]:
    """Seconds each vehicle loiters over target j, on its own circle and at its own gain
    (integrated along the circle: `loiter_seconds`)."""
    k = mission.targets[j].k
    return [loiter_seconds(mission, vehicle, j, loiter_circle(vehicle, k, loiter_radius))
            for vehicle in mission.vehicles]


def assign_loiters(mission: Mission, orders: list[list[int]], state: DiskState,
                   loiter_radius: float | None) -> None:
    """Give each loiter to the vehicle that flies it fastest (routing saw one length for all
    vehicles, so a slow vehicle with a wide circle may have got it), inserted where its centre
    adds least to that vehicle's route; then size it for that vehicle: its circle and gain."""
    centres = mission.positions
    for v, order in enumerate(orders):
        for j in [j for j in order if state.loiter_sweep[j] > 0]:
            seconds = seconds_each(mission, j, loiter_radius)
            best = int(np.argmin(seconds))
            if seconds[best] >= seconds[v] * (1 - 1e-9):
                continue
            order.remove(j)
            _insert_cheapest(orders[best], j, np.asarray(mission.vehicles[best].start),
                             centres)
    for vehicle, order in zip(mission.vehicles, orders, strict=True):
        for j in order:
            if state.loiter_sweep[j] > 0:
                size_loiter(mission, state, j, vehicle, loiter_radius)


def size_loiter(mission: Mission, state: DiskState, j: int, vehicle: Vehicle,
                loiter_radius: float | None) -> None:
    """Make target j's loiter the one `vehicle` flies: on its circle, at its gain, for as
    many radians as the requirement needs there."""
    state.loiter_radius[j] = loiter_circle(vehicle, mission.targets[j].k, loiter_radius)
    state.loiter_gain[j] = vehicle.gain
    state.loiter_sweep[j] = 0.0
    start_loiter(mission, state, j)


def _insert_cheapest(order: list[int], j: int, start: np.ndarray, centres: np.ndarray) -> None:
    """Put target j where its centre lengthens start -> order (between centres) least."""
    route = np.vstack([start, centres[order]]) if order else start[None]
    point = centres[j]
    into = np.hypot(*(route - point).T)
    added = np.r_[into[:-1] + into[1:] - segment_lengths(route), into[-1]]
    order.insert(int(np.argmin(added)), j)


def start_loiter(mission: Mission, state: DiskState, j: int) -> None:
    """Turn target j into a loiter: enough angle to collect its requirement on its circle
    at its loiter's gain. The tour goes to the target itself (disk radius 0): the circle
    starts and ends there."""
    state.radii[j] = 0.0
    state.loiter_sweep[j] = max(state.loiter_sweep[j],
                                sweep_collecting(mission, state, j, mission.targets[j].info))
    check_loiter(mission, state, j)


def circle_collects(mission: Mission, state: DiskState, j: int, sweep: float) -> float:
    """What `sweep` radians of target j's loiter circle collect from it, at its gain."""
    return state.loiter_gain[j] * loiter_collected(
        mission.sensor, mission.targets[j].k, float(state.loiter_radius[j]), sweep)


def sweep_collecting(mission: Mission, state: DiskState, j: int, info: float) -> float:
    """The sweep of target j's loiter circle (from the target on) that collects `info`."""
    return loiter_sweep_for(mission.sensor, mission.targets[j].k,
                            float(state.loiter_radius[j]), info / state.loiter_gain[j])


def check_loiter(mission: Mission, state: DiskState, j: int) -> None:
    """A loiter of more than MAX_LOITER_LAPS laps is not a plan anyone would fly (and its
    sampled circles would not fit in a file): infeasible as asked, with what would help."""
    laps = state.loiter_sweep[j] / (2 * math.pi)
    if laps > MAX_LOITER_LAPS:
        target = mission.targets[j]
        raise InfeasibleError(
            f"target {target.id!r} would need {laps:.3g} loiter laps of radius "
            f"{state.loiter_radius[j]:.3g} m (more than {MAX_LOITER_LAPS}): its requirement "
            f"{target.info:g} is out of reach for k = {target.k:g}; lower it, or set "
            "--loiter-radius")
