"""Sensing model: rates, exact segment integrals, pass capacities and radii."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan.mission import Sensor
from tourplan.sensing import (
    _one_sided,
    approach_radius,
    pass_capacity,
    pass_radius,
    pass_through_capacity,
    rate,
    segment_integrals,
)

mp.mp.dps = 40


def _reference(sensor: str, p0, p1, target, k) -> float:
    """High-precision quadrature of f along the segment, split at the closest point."""
    p0, p1, target = ([mp.mpf(float(v)) for v in p] for p in (p0, p1, target))
    k = mp.mpf(float(k))
    length = mp.sqrt((p1[0] - p0[0]) ** 2 + (p1[1] - p0[1]) ** 2)

    def integrand(u):
        x = p0[0] + (p1[0] - p0[0]) * u - target[0]
        y = p0[1] + (p1[1] - p0[1]) * u - target[1]
        q = k**4 / (x * x + y * y) ** 2
        return (mp.log1p(q) if sensor == "shannon" else q) * length

    closest = -((p0[0] - target[0]) * (p1[0] - p0[0]) + (p0[1] - target[1]) * (p1[1] - p0[1]))
    closest /= length**2
    knots = [0, closest, 1] if 0 < closest < 1 else [0, 1]
    return float(mp.quad(integrand, knots, maxdegree=12))


def _random_geometries(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for trial in range(count):
        scale = 10 ** rng.uniform(-3, 3)
        p0 = rng.normal(size=2) * scale
        kind = trial % 4
        if kind == 0:  # ordinary
            p1 = p0 + rng.normal(size=2) * scale
        elif kind == 1:  # very short segment
            p1 = p0 + rng.normal(size=2) * scale * 1e-6
        else:  # long segment
            p1 = p0 + rng.normal(size=2) * scale * 10 ** rng.uniform(0, 4)
        target = rng.normal(size=2) * scale
        if kind == 3:  # target close to the line, somewhere along it or beyond its ends
            along = rng.uniform(-0.5, 1.5)
            normal = np.array([-(p1 - p0)[1], (p1 - p0)[0]])
            target = p0 + (p1 - p0) * along + normal * 10 ** rng.uniform(-6, -2)
        yield p0, p1, target, scale * 10 ** rng.uniform(-3, 1)


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
def test_segment_integral_matches_high_precision_quadrature(sensor):
    """Closed forms agree with 40-digit quadrature to 1e-9 over random, near-singular geometries."""
    worst = 0.0
    for p0, p1, target, k in _random_geometries(3 if sensor == "shannon" else 4, 120):
        got = segment_integrals(sensor, p0[None], p1[None], target[None], np.array([k]))[0, 0]
        want = _reference(sensor, p0, p1, target, k)
        worst = max(worst, abs(got - want) / want)
    assert worst < 1e-9


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
def test_one_sided_piece_is_stable_for_tiny_miss_distance(sensor):
    """A piece far along a line that passes within 1e-12 of the target loses no digits."""
    d, a, length, k = 1e-12, 3.0, 5.0, 2.0
    got = float(_one_sided(sensor, np.array(k), np.array(d), np.array(a), np.array(length)))
    f = (lambda s: mp.log1p(k**4 / (d * d + s * s) ** 2)) if sensor is Sensor.SHANNON else (
        lambda s: k**4 / (d * d + s * s) ** 2)
    want = float(mp.quad(f, [a, a + length]))
    assert_allclose(got, want, rtol=1e-12)


def test_segment_through_target_is_infinite_for_low_snr_and_finite_for_shannon():
    """Passing through a target: 1/r^4 is not integrable, ln(1 + 1/r^4) is."""
    starts, ends, target = np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([[0.0, 0.0]])
    assert np.isinf(segment_integrals("low-snr", starts, ends, target, np.array([1.0]))[0, 0])
    finite = segment_integrals("shannon", starts, ends, target, np.array([1.0]))[0, 0]
    assert_allclose(finite, float(mp.quad(lambda s: mp.log1p(1 / s**4), [-1, 0, 1])), rtol=1e-10)


def test_far_target_contributes_its_far_field_value():
    """A target 1e6 away from a unit segment gets about L k^4 / r^4 under both models."""
    for sensor in ("low-snr", "shannon"):
        got = segment_integrals(sensor, [[0, 0]], [[1, 0]], [[0.5, 1e6]], [3.0])[0, 0]
        assert_allclose(got, 81 / 1e24, rtol=1e-9)


def test_infinite_pass_closed_forms():
    """The spec's pi k^4/(2 d^3) and, under shannon, 2 pi sqrt(2) k at d = 0."""
    assert_allclose(pass_capacity("low-snr", 2.0, 3.0), np.pi * 16 / (2 * 27))
    assert_allclose(pass_capacity("shannon", 2.0, 0.0), pass_through_capacity(2.0))
    assert_allclose(pass_through_capacity(1.0), 2 * np.pi * np.sqrt(2))
    for d in (0.1, 1.0, 7.0, 300.0):
        want = float(mp.quad(lambda s, d=d: mp.log1p(16 / (d * d + s * s) ** 2),
                             [-mp.inf, 0, mp.inf]))
        assert_allclose(pass_capacity("shannon", 2.0, d), want, rtol=1e-12)
    long_segment = segment_integrals("low-snr", [[-1e7, 3.0]], [[1e7, 3.0]], [[0, 0]], [2.0])
    assert_allclose(long_segment[0, 0], pass_capacity("low-snr", 2.0, 3.0), rtol=1e-12)


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
@pytest.mark.parametrize("needed", [0.01, 1.0, 5.0, 100.0])
def test_pass_radius_inverts_pass_capacity(sensor, needed):
    """pass_capacity(pass_radius(I)) == I, or the radius is 0 when one pass is not enough."""
    k = 1.5
    d = pass_radius(sensor, k, needed)
    if sensor == "shannon" and needed >= pass_through_capacity(k):
        assert d == 0.0
    else:
        assert_allclose(pass_capacity(sensor, k, d), needed, rtol=1e-10)


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
def test_approach_radius_collects_the_requirement_head_on(sensor):
    """Flying straight at a target from far away collects `needed` by the approach radius."""
    k, needed = 2.0, 1.0
    r = approach_radius(sensor, k, needed)
    got = segment_integrals(sensor, [[-1e7, 0.0]], [[-r, 0.0]], [[0.0, 0.0]], [k])[0, 0]
    assert_allclose(got, needed, rtol=1e-9)


def test_rates():
    """low-snr is the first-order expansion of shannon."""
    assert_allclose(rate("low-snr", 2.0, 4.0), 1 / 16)
    assert_allclose(rate("shannon", 2.0, 4.0), np.log1p(1 / 16))
    assert_allclose(rate("shannon", 1.0, 1e3), rate("low-snr", 1.0, 1e3), rtol=1e-11)
