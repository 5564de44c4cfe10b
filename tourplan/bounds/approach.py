"""Where some vehicle must go by time T: within R_j(T) of every target j, and in time.

The radial argument. A vehicle i starting D from target j is at least max(0, D - s) from it
after flying s metres (triangle inequality); with a fixed end E from the target and a path L
long, also at least E - (L - s). Suppose no vehicle comes within rho of j. Then vehicle i is
at least h(s) = max(rho, D - s, E - (L - s)) away at every s, and since the rate f decreases
with range it collects at most gain_i int_0^L f(h(s)) ds (gain = w/V). That bound grows with
L (a longer path lowers h at every s of a shorter one, and adds length), so L = V_i T gives
the most. Sum it over vehicles: G_T(rho), decreasing in rho and increasing in T.
- If G_T(rho) < I_j, some vehicle comes within rho. So some vehicle comes within
  R_j(T) = sup{rho : G_T(rho) >= I_j}, which grows with T; if G_T(0) < I_j, no fleet
  satisfies j by T (coming to rho = 0 would make G infinite).
- f(h) <= f(rho) gives G_T(rho) <= sum_i w_i T f(rho): R_j(T) is at most the plain disk
  radius solving sum_i w_i T f(R) = I_j, where the bisection on rho starts.
- Reach: the vehicle that comes within R_j flies at least (D_ij - R_j)+ to get there and
  (E_ij - R_j)+ on to its end; that must fit in V_i T for some i. The requirement weakens
  as T grows (R_j grows and V_i T grows), so the set of T it allows is an interval [T0, inf).

One target straight ahead, free end: no loiter term survives, and the bound is the exact
optimum (fly at it, stop where gain int_a^D f = I).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numba import njit

from ..mission import Mission, Sensor
from ..sensing import segment_integrals

__all__ = ["Approach"]

_RHO_STEPS = 40  # bisection halvings of rho at most: R_j to 1e-10 of the plain disk radius
# The shannon tail Psi(u) = int_u^inf ln(1 + t^-4) dt (k = 1) is tabulated on this grid and
# read conservatively (see _tail); below the grid Psi(0) = pi sqrt 2 is used.
_GRID = np.geomspace(1e-8, 1e5, 16_000)
_PSI_ZERO = np.pi * np.sqrt(2.0)


@cache
def _shannon_table() -> np.ndarray:
    """Psi at the grid points: exact pieces (sensing.segment_integrals, a segment on a ray out
    of the target) summed from the far end, plus the tail beyond it (1/(3 u^3) to 1e-30)."""
    starts = np.column_stack([_GRID[:-1], np.zeros(len(_GRID) - 1)])
    ends = np.column_stack([_GRID[1:], np.zeros(len(_GRID) - 1)])
    pieces = segment_integrals(Sensor.SHANNON, starts, ends, np.zeros((1, 2)), np.ones(1))[:, 0]
    tail = 1.0 / (3.0 * _GRID[-1] ** 3)
    return np.append(np.cumsum(pieces[::-1])[::-1], 0.0) + tail


@njit(cache=True, error_model="numpy")
def _tail(shannon: bool, u: float, upper: bool, table: np.ndarray) -> float:
    """Psi(u) = int_u^inf f_1, rounded up (upper) or down: an interval of f is bounded above
    by tail(lo, up) - tail(hi, down). Shannon reads the grid point on the safe side (Psi
    decreases); beyond the grid, ln(1+x) in [x - x^2/2, x] gives 1/(3u^3) - 1/(14u^7) and
    1/(3u^3)."""
    low_snr = 1.0 / (3.0 * u**3)
    if not shannon:
        return low_snr
    if u > _GRID[-1]:
        return low_snr if upper else max(0.0, low_snr - 1.0 / (14.0 * u**7))
    if upper:
        index = np.searchsorted(_GRID, u, side="right") - 1
        return _PSI_ZERO if index < 0 else table[index]
    return table[np.searchsorted(_GRID, u, side="left")]


@njit(cache=True, error_model="numpy")
def _collected(shannon: bool, table: np.ndarray, rho: float, k: float, lengths: np.ndarray,
               distance: np.ndarray, end: np.ndarray, fixed: np.ndarray,
               far: np.ndarray, gain: np.ndarray) -> float:
    """G_T(rho) of one target: lengths = V_i T, distance/end = D_i, E_i (E = 0 for a free end),
    far = the tails at D_i and E_i already rounded down."""
    total = 0.0
    rate = (k / rho) ** 4
    if shannon:
        rate = math.log1p(rate)
    for i in range(len(lengths)):
        length, d, e = lengths[i], distance[i], end[i]
        bottom = 0.5 * (d + e - length) if fixed[i] else d - length
        low = max(rho, bottom)
        low_d, low_e = min(d, low), min(e, low)
        flat = length - (d - low_d) - (e - low_e)
        part = 0.0
        if low_d < d:
            part += k * (_tail(shannon, low_d / k, True, table) - far[0, i])
        if low_e < e:
            part += k * (_tail(shannon, low_e / k, True, table) - far[1, i])
        if flat > 0.0:
            part += flat * rate
        total += gain[i] * part
    return total


@njit(cache=True, error_model="numpy")
def _radii(shannon: bool, table: np.ndarray, seconds: float, speed: np.ndarray,
           distance: np.ndarray, end: np.ndarray, fixed: np.ndarray, gain: np.ndarray,
           k: np.ndarray, required: np.ndarray, highs: np.ndarray) -> np.ndarray:
    """R_j(T) by bisection from [0, disk radius], rounded up; nan where G_T(0) < I_j."""
    lengths = speed * seconds
    out = np.empty(len(k))
    far = np.empty((2, len(speed)))
    for j in range(len(k)):
        for i in range(len(speed)):
            far[0, i] = _tail(shannon, distance[j, i] / k[j], False, table)
            far[1, i] = _tail(shannon, end[j, i] / k[j], False, table)
        if _collected(shannon, table, 0.0, k[j], lengths, distance[j], end[j], fixed, far,
                      gain) < required[j]:
            out[j] = np.nan
            continue
        low, high = 0.0, highs[j]
        for _ in range(_RHO_STEPS):
            if high - low <= 1e-10 * high:
                break
            middle = 0.5 * (low + high)
            if _collected(shannon, table, middle, k[j], lengths, distance[j], end[j], fixed,
                          far, gain) >= required[j]:
                low = middle
            else:
                high = middle
        out[j] = high
    return out


class Approach:
    """The radial bound of one mission: radii R_j(T) and the reach requirement, for any T."""

    def __init__(self, mission: Mission, required: np.ndarray) -> None:
        self.shannon = mission.sensor is Sensor.SHANNON
        self.table = _shannon_table() if self.shannon else np.zeros(1)
        self.required = np.ascontiguousarray(required, dtype=float)
        self.k = np.asarray(mission.visibility, dtype=float)
        starts = np.array([v.start for v in mission.vehicles])
        self.speed = np.array([v.speed for v in mission.vehicles])
        self.gain = np.array([v.gain for v in mission.vehicles])
        self.fixed = np.array([v.end is not None for v in mission.vehicles])
        ends = np.array([v.end if v.end is not None else v.start for v in mission.vehicles])
        centres = mission.positions
        self.start_distance = np.hypot(*(centres[:, None, :] - starts[None]).transpose(2, 0, 1))
        self.end_distance = np.where(
            self.fixed, np.hypot(*(centres[:, None, :] - ends[None]).transpose(2, 0, 1)), 0.0)

    def disk_radii(self, seconds: float) -> np.ndarray:
        """The plain radius solving sum_i w_i T f(R) = I_j (an upper end for R_j(T))."""
        with np.errstate(over="ignore", divide="ignore"):  # T -> 0: radii -> 0, honestly
            per_second = self.required / (seconds * (self.gain * self.speed).sum())
            if not self.shannon:
                return self.k / per_second**0.25
            return self.k / np.expm1(per_second) ** 0.25

    def radii(self, seconds: float) -> np.ndarray:
        """R_j(T) per target, rounded up (a larger radius asks less); nan where no fleet can
        satisfy the target by T at all (G_T(0) < I_j)."""
        return _radii(self.shannon, self.table, seconds, self.speed, self.start_distance,
                      self.end_distance, self.fixed, self.gain, self.k,
                      self.required, self.disk_radii(seconds))
    def reachable(self, seconds: float, radii: np.ndarray) -> np.ndarray:
        """Per target: whether some vehicle can come within radii[j] (and go on to its end)
        by T = seconds; False where the radius is nan."""
        radii = radii[:, None]
        with np.errstate(invalid="ignore"):
            needed = (np.maximum(0.0, self.start_distance - radii)
                      + np.where(self.fixed, np.maximum(0.0, self.end_distance - radii), 0.0))
            return (needed <= self.speed * seconds).any(axis=1)
