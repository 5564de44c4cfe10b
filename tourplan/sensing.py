"""The sensing model: information rates, exact segment integrals, pass capacities and radii.

All integrals here are of the dimensionless rate f(r) (k^4/r^4 or ln(1 + k^4/r^4)) along a path,
in metres; a vehicle collects `gain * integral` nats, with gain = w / V.

A segment seen from a target is described by the miss distance d >= 0 of its supporting line
and the signed along-track coordinates s0 < s1 of its ends (s = 0 at the closest point of
the line). The formulas are arranged so that nothing cancels catastrophically: the segment is
split at s = 0 into one-sided pieces 0 <= a < b, on which every term is positive.

Accuracy (tests/test_sensing.py, tests/test_numerics.py, against 120-digit mpmath): about
1e-12 relative for given (d, s0, s1), from 1e-6 to 1e7 m and k from 1e-3 to 1e3 m, for
grazing lines (d -> 0) and segments 1e12 m long. From coordinates, d and s carry absolute
errors of a few eps times the coordinates' size (a line 1e7 m from the origin passing 1e-3 m
from a target has d to about 1e-6 relative): that conditioning belongs to float64 inputs,
not to these formulas.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, vectorize
from scipy.optimize import brentq

from .mission import Sensor

__all__ = [
    "rate",
    "segment_integrals",
    "paired_segment_integrals",
    "polyline_low_snr",
    "kernel_arrays",
    "pass_capacity",
    "pass_radius",
    "pass_through_capacity",
    "approach_radius",
]

# Far field: where k^4/r^4 < _FAR_FIELD everywhere on a piece, ln(1+x) is integrated by
# Gauss-Legendre quadrature in an angular variable (the closed form would cancel there).
_FAR_FIELD = 1.6e-3
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(16)


def _log1p_square(q: np.ndarray) -> np.ndarray:
    """ln(1 + q^2) for q >= 0, also where q^2 would overflow (inf at q = inf)."""
    with np.errstate(over="ignore", divide="ignore"):
        big = q > 1e8
        safe = np.where(big, q, 1.0)
        return np.where(big, 2.0 * np.log(safe) + np.log1p(1.0 / (safe * safe)),
                        np.log1p(np.where(big, 0.0, q) ** 2))


def rate(sensor: Sensor | str, k: np.ndarray | float, r: np.ndarray | float) -> np.ndarray:
    """The dimensionless information rate f(r) (multiply by w for nats per second).

    Finite wherever the model is: under shannon, ln(1 + (k/r)^4) stays exact where (k/r)^4
    overflows (it is 4 ln(k/r) there); at r = 0 both models give inf, without a warning."""
    k = np.asarray(k, dtype=float)
    r = np.asarray(r, dtype=float)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        q = k / r
        if Sensor(sensor) is not Sensor.SHANNON:
            return q**4
        # Where k/r itself overflows (r subnormal), ln(k) - ln(r) still has all its digits.
        log_q = np.where(np.isinf(q) & (r > 0), np.log(k) - np.log(np.where(r > 0, r, 1.0)),
                         np.log(q))
        big = q > 1e4
        small = np.where(big, 0.0, q)
        return np.where(big, 4.0 * log_q + np.log1p(1.0 / np.where(big, q, 1.0) ** 4),
                        np.log1p(small**4))


def _atan_over(x: np.ndarray) -> np.ndarray:
    """atan(x) / x, accurate near 0."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.abs(x) < 1e-8, 1.0 - x * x / 3.0, np.arctan(x) / x)


@njit(cache=True, error_model="numpy")
def _low_snr_piece(d: float, a: float, length: float) -> float:
    """Integral of 1/(d^2+s^2)^2 over 0 <= a <= s <= b = a + length, without cancellation.

    With psi the angle between the line and the direction to the target, the integral is
    (1/(2 d^3)) [(dphi - sin dphi) + 2 sin^2((psi_a + psi_b)/2) sin dphi], dphi = psi_a - psi_b;
    both brackets are written so that d^3 divides out exactly (it stays finite as d -> 0).
    Compiled: the verifier evaluates it for every segment-target pair.
    """
    if length <= 0.0:
        return 0.0
    if a == 0.0 and d == 0.0:
        return math.inf  # a segment that starts at (or runs through) the target
    b = a + length
    denom = d * d + a * b
    x = d * length / denom
    if x < 1e-2:  # atan(x)/x by its series (error below x^8/9 < 1e-17): far pairs, the most
        x2 = x * x
        atan_over = 1.0 - x2 * (1 / 3 - x2 * (1 / 5 - x2 / 7))
        dphi = x * atan_over
    else:
        dphi = math.atan(x)
        atan_over = dphi / x
    dphi_over_d = atan_over * length / denom
    t2 = dphi * dphi
    if dphi < 0.05:  # (t - sin t) / t^3 by its series where the direct form would cancel
        ratio = 1 / 6 - t2 * (1 / 120 - t2 * (1 / 5040 - t2 * (1 / 362880 - t2 / 39916800)))
    else:
        ratio = (dphi - math.sin(dphi)) / (t2 * dphi)
    rho_ab = math.hypot(d, a) * math.hypot(d, b)
    second = ((d * d + a * a + b * b) / (rho_ab + a * b) + 1.0) * length / (rho_ab * rho_ab)
    return 0.5 * (dphi_over_d**3 * ratio + second)


@vectorize(["float64(float64, float64, float64)"], cache=True)
def _one_sided_low_snr(d: float, a: float, length: float) -> float:
    """_low_snr_piece as a ufunc, for arrays."""
    return _low_snr_piece(d, a, length)


@njit(cache=True, error_model="numpy")
def _split(sx: float, sy: float, ex: float, ey: float, tx: float,
           ty: float) -> tuple[float, float, float, float, float]:
    """The segment (sx, sy) -> (ex, ey) seen from the target (tx, ty), split at the closest
    point of its line: (d, behind_start, behind_length, ahead_start, ahead_length), each piece
    one-sided (0 <= start). Each end's coordinate comes from its own offset (not s0 + length)
    and piece lengths from the segment length (not differences of coordinates), so a short
    segment far from the closest point keeps all its digits. A zero-length segment gives
    empty pieces."""
    dx, dy = ex - sx, ey - sy
    length = math.hypot(dx, dy)
    if length == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    ux, uy = dx / length, dy / length
    rx, ry = sx - tx, sy - ty
    s0 = rx * ux + ry * uy
    s1 = (ex - tx) * ux + (ey - ty) * uy
    d = abs(rx * uy - ry * ux)
    behind = length if s1 <= 0.0 else max(0.0, -s0)
    ahead = length if s0 >= 0.0 else max(0.0, s1)
    return d, max(0.0, -s1), behind, max(0.0, s0), ahead


@njit(cache=True, error_model="numpy")
def _split_matrix(starts: np.ndarray, ends: np.ndarray,
                  targets: np.ndarray) -> np.ndarray:
    """`_split` for every segment and target: shape (5, m, n)."""
    out = np.empty((5, starts.shape[0], targets.shape[0]))
    for i in range(starts.shape[0]):
        for j in range(targets.shape[0]):
            out[:, i, j] = _split(starts[i, 0], starts[i, 1], ends[i, 0], ends[i, 1],
                                  targets[j, 0], targets[j, 1])
    return out


@njit(cache=True, error_model="numpy")
def _low_snr_segment(sx: float, sy: float, ex: float, ey: float, tx: float, ty: float,
                     k: float) -> float:
    """Integral of k^4/r^4 along the segment (sx, sy) -> (ex, ey) about the target (tx, ty)."""
    d, behind_start, behind, ahead_start, ahead = _split(sx, sy, ex, ey, tx, ty)
    k2 = k * k
    return k2 * k2 * (_low_snr_piece(d, behind_start, behind)
                      + _low_snr_piece(d, ahead_start, ahead))


@njit(cache=True, error_model="numpy")
def _low_snr_matrix(starts: np.ndarray, ends: np.ndarray, targets: np.ndarray,
                    k: np.ndarray) -> np.ndarray:
    out = np.empty((starts.shape[0], targets.shape[0]))
    for i in range(starts.shape[0]):
        for j in range(targets.shape[0]):
            out[i, j] = _low_snr_segment(starts[i, 0], starts[i, 1], ends[i, 0], ends[i, 1],
                                         targets[j, 0], targets[j, 1], k[j])
    return out


def kernel_arrays(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Contiguous float64 read-only views, as every compiled kernel here takes them: a kernel
    sees one argument type whatever its caller holds (a writable array where the warm-up
    passed a read-only one would compile again, inside a run's clock)."""
    views = []
    for array in arrays:
        view = np.ascontiguousarray(array, dtype=float).view()
        view.flags.writeable = False
        views.append(view)
    return tuple(views)


@njit(cache=True, error_model="numpy", parallel=True)
def polyline_low_snr(points: np.ndarray, targets: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Integral of k^4/r^4 along a whole polyline about each target, shape (n,): the sums of
    `segment_integrals` over its segments, without forming the (segments x targets) matrix."""
    out = np.zeros(targets.shape[0])
    for j in prange(targets.shape[0]):
        total = 0.0
        for i in range(points.shape[0] - 1):
            total += _low_snr_segment(points[i, 0], points[i, 1], points[i + 1, 0],
                                      points[i + 1, 1], targets[j, 0], targets[j, 1], k[j])
        out[j] = total
    return out


@njit(cache=True, error_model="numpy", parallel=True)
def _low_snr_pairs(starts: np.ndarray, ends: np.ndarray, targets: np.ndarray,
                   k: np.ndarray) -> np.ndarray:
    out = np.empty(starts.shape[0])
    for p in prange(starts.shape[0]):
        out[p] = _low_snr_segment(starts[p, 0], starts[p, 1], ends[p, 0], ends[p, 1],
                                  targets[p, 0], targets[p, 1], k[p])
    return out


@njit(cache=True, error_model="numpy")
def _split_pairs(starts: np.ndarray, ends: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """`_split` for each row's segment and target: shape (5, p)."""
    out = np.empty((5, starts.shape[0]))
    for p in range(starts.shape[0]):
        out[:, p] = _split(starts[p, 0], starts[p, 1], ends[p, 0], ends[p, 1],
                           targets[p, 0], targets[p, 1])
    return out


def _inverse_angle(d: np.ndarray, s: np.ndarray) -> np.ndarray:
    """v = atan2(d, s) / d for s >= 0 (tends to 1/s as d -> 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        positive = _atan_over(d / np.where(s > 0, s, 1.0)) / np.where(s > 0, s, 1.0)
        at_zero = (np.pi / 2) / d
    return np.where(s > 0, positive, at_zero)


def _one_sided_shannon_far(k: np.ndarray, d: np.ndarray, a: np.ndarray,
                           length: np.ndarray) -> np.ndarray:
    """Integral of ln(1 + k^4/(d^2+s^2)^2) over 0 <= a <= s <= a + length in the far field.

    Substituting v = atan2(d, s)/d gives ds = -dv / sigma^2 with sigma = sin(d v)/d = 1/r, so
    the integral is that of k^4 sigma^2 * log1p(x)/x, x = (k sigma)^4 <= _FAR_FIELD: a smooth,
    nearly polynomial integrand on which 16-point Gauss-Legendre is exact to rounding.
    """
    v_lo = _inverse_angle(d, a + length)[..., None]
    v_hi = _inverse_angle(d, a)[..., None]
    half = 0.5 * (v_hi - v_lo)
    v = v_lo + half * (_GAUSS_NODES + 1.0)
    dv = d[..., None] * v
    sigma = np.where(dv > 1e-8, np.sin(dv) / np.where(dv > 0, d[..., None], 1.0), v)
    x = (k[..., None] * sigma) ** 4
    log_ratio = np.where(x < 1e-12, 1.0 - 0.5 * x, np.log1p(x) / np.where(x > 0, x, 1.0))
    return (half * (_GAUSS_WEIGHTS * (k[..., None] * sigma) ** 2 * k[..., None] ** 2
                     * log_ratio)).sum(axis=-1)


def _shannon_antiderivative(k: np.ndarray, d: np.ndarray, s: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """G(s) with G' = ln(1 + k^4/(d^2+s^2)^2), from the factorisation r^4 + k^4 = |r^2 + i k^2|^2,
    and the size of its terms (G is rounded to a few ulps of that size, not of G itself).

    G(s) = s ln(1 + k^4/r^4) + 4 Re[alpha atan(s/alpha)] - 4 d atan(s/d), alpha = sqrt(d^2 + i k^2).
    """
    alpha = np.sqrt(d * d + 1j * k * k)
    r2 = d * d + s * s
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        log_term = np.where(r2 > 0, s * _log1p_square(k * k / r2), 0.0)
        alpha_term = 4.0 * alpha * np.arctan(s / alpha)
    d_term = 4.0 * d * np.arctan2(s, d)
    size = np.abs(log_term) + np.abs(alpha_term) + np.abs(d_term)
    return log_term + alpha_term.real - d_term, size


def _gauss_in_s(k: np.ndarray, d: np.ndarray, a: np.ndarray, length: np.ndarray) -> np.ndarray:
    """16-point Gauss-Legendre in s: for pieces short against their distance to the target,
    where the integrand is smooth (its nearest complex singularity lies farther than the piece
    is long) and both the closed form and the angular substitution would cancel."""
    half = 0.5 * length[..., None]
    s = a[..., None] + half * (_GAUSS_NODES + 1.0)
    r2 = d[..., None] ** 2 + s * s
    with np.errstate(divide="ignore", over="ignore"):
        return (half * _GAUSS_WEIGHTS * _log1p_square(k[..., None] ** 2 / r2)).sum(axis=-1)


def _one_sided_shannon_near(k: np.ndarray, d: np.ndarray, a: np.ndarray,
                            length: np.ndarray) -> np.ndarray:
    """Closed form on a near-field piece, unless G(b) - G(a) would lose more than four digits
    to rounding: then Gauss-Legendre in s, which is exact to rounding there because such a
    piece is shorter than its distance to the integrand's complex singularities (s = +-i d
    and s^2 = -d^2 +- i k^2, at least min(hypot(d, a), max(d, k/sqrt 2)) away). Longer pieces
    lose at most about 1e-12 relative to cancellation (checked against mpmath)."""
    g_b, size_b = _shannon_antiderivative(k, d, a + length)
    g_a, size_a = _shannon_antiderivative(k, d, a)
    closed = g_b - g_a
    clearance = np.minimum(np.hypot(d, a), np.maximum(d, k / np.sqrt(2.0)))
    cancels = (closed < 1e-4 * (size_a + size_b)) & (length < clearance)
    return np.where(cancels, _gauss_in_s(k, d, a, length), closed)


def _one_sided(sensor: Sensor, k: np.ndarray, d: np.ndarray, a: np.ndarray,
               length: np.ndarray) -> np.ndarray:
    """Integral of f over the piece 0 <= a <= s <= a + length of a line at miss distance d."""
    if sensor is Sensor.LOW_SNR:
        return k**4 * _one_sided_low_snr(d, a, length)
    out = np.zeros(np.broadcast(k, d, a, length).shape)
    k, d, a, length = np.broadcast_arrays(k, d, a, length)
    nonempty = length > 0
    rho_min = np.hypot(d, a)
    with np.errstate(divide="ignore", over="ignore"):
        far = nonempty & ((k / np.where(rho_min > 0, rho_min, 1e-300)) ** 4 < _FAR_FIELD)
    short = far & (length < rho_min)
    far &= ~short
    near = nonempty & ~far & ~short
    if short.any():
        out[short] = _gauss_in_s(k[short], d[short], a[short], length[short])
    if far.any():
        out[far] = _one_sided_shannon_far(k[far], d[far], a[far], length[far])
    if near.any():
        out[near] = _one_sided_shannon_near(k[near], d[near], a[near], length[near])
    return out


def segment_integrals(sensor: Sensor | str, starts: np.ndarray, ends: np.ndarray,
                      targets: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Integral of f(r) along each straight segment about each target, shape (m, n).

    starts, ends: (m, 2) segment end points; targets: (n, 2); k: (n,). Exact (closed form,
    or Gauss-Legendre where the closed form would cancel) to about 1e-12 relative; a
    low-snr segment through a target gives inf.
    """
    sensor = Sensor(sensor)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    k = np.broadcast_to(np.asarray(k, dtype=float), (targets.shape[0],))
    starts, ends, targets = kernel_arrays(starts, ends, targets)
    if sensor is Sensor.LOW_SNR:
        return _low_snr_matrix(starts, ends, targets, *kernel_arrays(k))
    d, behind_start, behind, ahead_start, ahead = _split_matrix(starts, ends, targets)
    kk = np.broadcast_to(k[None, :], d.shape)
    return (_one_sided(sensor, kk, d, behind_start, behind)
            + _one_sided(sensor, kk, d, ahead_start, ahead))


def paired_segment_integrals(sensor: Sensor | str, starts: np.ndarray, ends: np.ndarray,
                             targets: np.ndarray, k: np.ndarray) -> np.ndarray:
    """`segment_integrals` for chosen (segment, target) pairs, row by row, shape (p,):
    starts, ends, targets (p, 2) and k (p,) are aligned, so that a sparse verifier integrates
    only the pairs it needs, with the same formulas and accuracy."""
    sensor = Sensor(sensor)
    starts, ends, targets = kernel_arrays(*(np.asarray(a, dtype=float).reshape(-1, 2)
                                            for a in (starts, ends, targets)))
    k, = kernel_arrays(np.broadcast_to(np.asarray(k, dtype=float), (targets.shape[0],)))
    if sensor is Sensor.LOW_SNR:
        return _low_snr_pairs(starts, ends, targets, k)
    d, behind_start, behind, ahead_start, ahead = _split_pairs(starts, ends, targets)
    return (_one_sided(sensor, k, d, behind_start, behind)
            + _one_sided(sensor, k, d, ahead_start, ahead))


def pass_capacity(sensor: Sensor | str, k: np.ndarray | float,
                  d: np.ndarray | float) -> np.ndarray:
    """Integral of f along an infinite straight line at miss distance d.

    low-snr: pi k^4 / (2 d^3); shannon: 4 pi (Re sqrt(d^2 + i k^2) - d), written without
    cancellation as 2 pi k^4 / ((sqrt(d^4+k^4) + d^2) (Re sqrt(d^2 + i k^2) + d)). Both are
    evaluated in u = d / k (k times a function of u), so that k^4 and d^3 cannot overflow
    where the result does not.
    """
    k = np.asarray(k, dtype=float)
    d = np.asarray(d, dtype=float)
    with np.errstate(divide="ignore", over="ignore"):
        u = d / k
        if Sensor(sensor) is Sensor.LOW_SNR:
            return (0.5 * np.pi) * k / u**3
        u2 = u * u
        modulus = np.hypot(u2, 1.0)
        re_alpha = np.sqrt(0.5 * (modulus + u2))
        return 2.0 * np.pi * k / ((modulus + u2) * (re_alpha + u))


def pass_through_capacity(k: np.ndarray | float) -> np.ndarray:
    """The most one straight pass can collect under shannon (d = 0): 2 pi sqrt(2) k."""
    return 2.0 * np.pi * np.sqrt(2.0) * np.asarray(k, dtype=float)


def _cube_root_ratio(k: float, c: float, needed: float) -> float:
    """k (c k / needed)^(1/3), the low-snr radii, as a product of cube roots: neither k^4 nor
    k / needed is formed, so it overflows only where the radius itself does."""
    return float(k * np.cbrt(c * k) / np.cbrt(needed))


# Beyond this many k the shannon radii equal the low-snr ones to rounding: ln(1 + x) = x (1 -
# x/2 + ...) with x = (k/r)^4 < 1e-16 changes the collected integral by less than 1e-16.
_FAR_RADIUS = 1e4


def pass_radius(sensor: Sensor | str, k: float, needed: float) -> float:
    """Largest miss distance d at which an infinite straight pass collects `needed`
    (an integral of f, i.e. required nats / gain). 0 when even d = 0 is not enough (shannon)."""
    sensor = Sensor(sensor)
    low_snr = _cube_root_ratio(k, 0.5 * np.pi, needed)
    if sensor is Sensor.LOW_SNR:
        return low_snr
    if needed >= float(pass_through_capacity(k)):
        return 0.0
    if not low_snr < _FAR_RADIUS * k:
        return low_snr
    # In u = d / k: the shannon pass collects less than the low-snr one at every d, so the
    # root lies in [0, low_snr / k].
    target = needed / k
    upper = low_snr / k

    def excess(u: float) -> float:
        return float(pass_capacity(Sensor.SHANNON, 1.0, u)) - target

    if excess(upper) >= 0.0:
        return low_snr
    return k * float(brentq(excess, 0.0, upper, xtol=1e-300, rtol=1e-15))


def _head_on_tail(rho: float) -> float:
    """Integral of ln(1 + t^-4) over t >= rho (k = 1), by the closed form on [rho, R] and the
    series 1/(3 R^3) - 1/(14 R^7) beyond R = 1e6 max(1, rho)."""
    far = 1e6 * max(1.0, rho)
    piece = _one_sided(Sensor.SHANNON, np.array([1.0]), np.array([0.0]), np.array([rho]),
                       np.array([far - rho]))[0]
    return float(piece) + 1.0 / (3.0 * far**3) - 1.0 / (14.0 * far**7)


def approach_radius(sensor: Sensor | str, k: float, needed: float) -> float:
    """Distance at which a vehicle flying straight at the target from afar has collected
    `needed` (an integral of f): the radius where a free-end tour may stop. low-snr:
    (k^4 / (3 needed))^(1/3). 0 when even reaching the target is not enough."""
    sensor = Sensor(sensor)
    low_snr = _cube_root_ratio(k, 1.0 / 3.0, needed)
    if sensor is Sensor.LOW_SNR:
        return low_snr
    target = needed / k  # in t = r / k: the head-on tail collects k * _head_on_tail(r / k)
    if target >= _head_on_tail(0.0):
        return 0.0
    if not low_snr < _FAR_RADIUS * k:
        return low_snr
    upper = low_snr / k  # shannon collects less than low-snr: the root lies in [0, upper]

    def excess(t: float) -> float:
        return _head_on_tail(t) - target

    if excess(upper) >= 0.0:
        return low_snr
    return k * float(brentq(excess, 0.0, upper, xtol=1e-300, rtol=1e-15))
