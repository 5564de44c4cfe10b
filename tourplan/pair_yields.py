"""Leg-target yields of the regularised model, and their gradients in the leg's ends, compiled.

The polish's constraints sum, over every pair of a straight leg and a target near it, what
the leg collects about the target (`tourplan.nlp.straight_information`'s formulas: low-snr
in closed form, shannon by graded Gauss-Legendre). Its Jacobian needs each pair's gradient
in the leg's four end coordinates; here both come from one compiled loop over the pairs,
with the chain rule written out (reverse mode), where CasADi's interpreted functions mapped
over the pairs spent about 60 ms an IPOPT iteration on 200 targets (38,000 pairs).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .mission import Sensor

__all__ = ["GRADED_POINTS", "GRADED_NODES", "GRADED_WEIGHTS", "pair_yields"]

# Gauss-Legendre points per side of the closest point for the shannon rate along a straight
# leg (graded towards it; 8 a side are within 1e-3 of the exact integral): nodes t on [0, 1]
# and their weights, the angle from the closest point being t^2 of the side's.
GRADED_POINTS = 8
_X, _W = np.polynomial.legendre.leggauss(GRADED_POINTS)
GRADED_NODES, GRADED_WEIGHTS = 0.5 * (_X + 1.0), 0.5 * _W


def pair_yields(sensor: Sensor, ends: np.ndarray, table: np.ndarray, smoothing: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per pair p: what the leg ends[:, p] = (x0, y0, x1, y1) collects (per unit bandwidth,
    in metres flown) about the target table[:, p] = (x, y, k, eps^2), and its gradient in
    the four ends (4 x pairs). Legs are sqrt(dx^2 + dy^2 + smoothing^2) long."""
    ends = np.ascontiguousarray(ends, dtype=float)
    table = np.ascontiguousarray(table, dtype=float)
    if sensor is Sensor.LOW_SNR:
        return _low_snr_pairs(ends, table, float(smoothing))
    return _shannon_pairs(ends, table, float(smoothing), GRADED_NODES, GRADED_WEIGHTS)


@njit(cache=True)
def _geometry(ends: np.ndarray, table: np.ndarray, p: int, smoothing: float) -> tuple:
    """The leg's length L, direction (ux, uy), the target's offset (rx, ry) from its start,
    the distance s0 along it to the closest point's foot (negative: behind the start) and
    the signed distance c across it."""
    dx, dy = ends[2, p] - ends[0, p], ends[3, p] - ends[1, p]
    length = math.sqrt(dx * dx + dy * dy + smoothing * smoothing)
    ux, uy = dx / length, dy / length
    rx, ry = ends[0, p] - table[0, p], ends[1, p] - table[1, p]
    return length, ux, uy, rx, ry, rx * ux + ry * uy, rx * uy - ry * ux


@njit(cache=True)
def _to_ends(grad: np.ndarray, p: int, g_s0: float, g_length: float, g_c: float,
             length: float, ux: float, uy: float, rx: float, ry: float) -> None:
    """The chain rule from (s0, L, c) to the leg's ends: column p of `grad`."""
    g_ux, g_uy = g_s0 * rx - g_c * ry, g_s0 * ry + g_c * rx
    g_rx, g_ry = g_s0 * ux + g_c * uy, g_s0 * uy - g_c * ux
    g_dx = g_length * ux + (g_ux * (1.0 - ux * ux) - g_uy * ux * uy) / length
    g_dy = g_length * uy + (g_uy * (1.0 - uy * uy) - g_ux * ux * uy) / length
    grad[0, p], grad[1, p] = g_rx - g_dx, g_ry - g_dy
    grad[2, p], grad[3, p] = g_dx, g_dy


@njit(cache=True)
def _low_snr_antiderivative(s: float, dd: float, d: float) -> tuple:
    """A(s) with dA/ds = 1/(dd + s^2)^2, and its derivatives in s and dd."""
    q = dd + s * s
    turn = math.atan(s / d)
    value = s / (2.0 * dd * q) + turn / (2.0 * dd * d)
    by_dd = (-s * (2.0 * dd + s * s) / (2.0 * dd * dd * q * q) - s / (4.0 * dd * dd * q)
             - 0.75 * turn / (dd * dd * d))
    return value, 1.0 / (q * q), by_dd


@njit(cache=True)
def _low_snr_pairs(ends: np.ndarray, table: np.ndarray, smoothing: float) -> tuple:
    """k^4 (A(s0 + L) - A(s0)), dd = c^2 + eps^2."""
    pairs = ends.shape[1]
    values, grad = np.empty(pairs), np.empty((4, pairs))
    for p in range(pairs):
        length, ux, uy, rx, ry, s0, c = _geometry(ends, table, p, smoothing)
        dd = c * c + table[3, p]
        d = math.sqrt(dd)
        a0, slope0, by_dd0 = _low_snr_antiderivative(s0, dd, d)
        a1, slope1, by_dd1 = _low_snr_antiderivative(s0 + length, dd, d)
        k4 = table[2, p] ** 4
        values[p] = k4 * (a1 - a0)
        _to_ends(grad, p, k4 * (slope1 - slope0), k4 * slope1,
                 k4 * (by_dd1 - by_dd0) * 2.0 * c, length, ux, uy, rx, ry)
    return values, grad


@njit(cache=True)
def _shannon_pairs(ends: np.ndarray, table: np.ndarray, smoothing: float, nodes: np.ndarray,
                   weights: np.ndarray) -> tuple:
    """In s = C tan(phi), C^2 = dd + k^2, on each side of the closest point phi_c, the
    integral of ln(1 + k^4 / r2^2), r2 = dd + C^2 tan^2 phi, at the graded nodes
    phi = phi_c + span t^2 (span = phi_end - phi_c), ds = C (1 + tan^2 phi) dphi. Where the
    closest point is a leg's end exactly (phi_c = 0 = phi_0 or phi_1), its gradient is the
    one-sided one of a split point at 0."""
    pairs = ends.shape[1]
    values, grad = np.empty(pairs), np.empty((4, pairs))
    for p in range(pairs):
        length, ux, uy, rx, ry, s0, c = _geometry(ends, table, p, smoothing)
        k4 = table[2, p] ** 4
        dd = c * c + table[3, p]
        big_c = math.sqrt(dd + table[2, p] ** 2)
        phi0, phi1 = math.atan(s0 / big_c), math.atan((s0 + length) / big_c)
        closest = min(max(0.0, phi0), phi1)
        total = g_phi0 = g_phi1 = g_closest = g_c_big = g_dd = 0.0
        for side in range(2):
            end, sign = (phi1, 1.0) if side == 0 else (phi0, -1.0)
            span = end - closest
            g_span = 0.0
            for i in range(len(nodes)):
                t = nodes[i]
                factor = sign * weights[i] * 2.0 * t
                tangent = math.tan(closest + span * t * t)
                sec2 = 1.0 + tangent * tangent
                r2 = dd + big_c * big_c * tangent * tangent
                info = math.log1p(k4 / (r2 * r2))
                by_r2 = -2.0 * k4 / (r2 * (r2 * r2 + k4))
                total += factor * span * big_c * sec2 * info
                by_angle = factor * span * big_c * sec2 * (
                    2.0 * tangent * info + by_r2 * 2.0 * big_c * big_c * tangent * sec2)
                g_span += factor * big_c * sec2 * info + by_angle * t * t
                g_closest += by_angle
                g_c_big += factor * span * sec2 * (info + by_r2 * 2.0 * big_c * big_c
                                                   * tangent * tangent)
                g_dd += factor * span * big_c * sec2 * by_r2
            if side == 0:
                g_phi1 += g_span
            else:
                g_phi0 += g_span
            g_closest -= g_span
        if phi0 > 0.0:
            g_phi0 += g_closest
        elif phi1 < 0.0:
            g_phi1 += g_closest
        s1 = s0 + length
        q0, q1 = big_c * big_c + s0 * s0, big_c * big_c + s1 * s1
        g_s0, g_s1 = g_phi0 * big_c / q0, g_phi1 * big_c / q1
        g_c_big -= g_phi0 * s0 / q0 + g_phi1 * s1 / q1
        g_dd += g_c_big / (2.0 * big_c)
        values[p] = total
        _to_ends(grad, p, g_s0 + g_s1, g_s1, g_dd * 2.0 * c, length, ux, uy, rx, ry)
    return values, grad
