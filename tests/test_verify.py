"""The integrator: information summed along whole paths, the covariance form, eq. 56."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from tourplan import InputError, Mission, Sensor, Target, Vehicle, verify
from tourplan.sensing import rate
from tourplan.verification import riccati_variance, steady_state_variance


def _quadrature(sensor, points, gain, target, k) -> float:
    """Independent check: adaptive scipy quadrature of w/V f(r) along each segment."""
    total = 0.0
    for p, q in zip(points[:-1], points[1:], strict=True):
        length = np.hypot(*(q - p))
        direction = (q - p) / length
        closest = float(np.clip(np.dot(target - p, direction), 0, length))

        def integrand(s, p=p, direction=direction):
            return float(rate(sensor, k, np.hypot(*(p + s * direction - target))))

        for lo, hi in ((0.0, closest), (closest, length)):
            if hi > lo:
                value, _ = quad(integrand, lo, hi, epsabs=0, epsrel=1e-13, limit=500)
                total += value
    return gain * total


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
def test_verify_agrees_with_independent_quadrature(sensor):
    """Random multi-vehicle paths: collected info matches scipy quadrature to 1e-9 relative."""
    rng = np.random.default_rng(5)
    targets = tuple(Target(f"t{i}", *rng.uniform(-50, 50, 2), k=rng.uniform(1, 8), info=1.0)
                    for i in range(6))
    vehicles = (Vehicle("a", 0, 0, speed=2.0, bandwidth=1.0),
                Vehicle("b", 10, -5, speed=1.0, bandwidth=0.5))
    mission = Mission(targets, vehicles, sensor)
    paths = {"a": np.vstack([[0, 0], rng.uniform(-60, 60, (8, 2))]),
             "b": np.vstack([[10, -5], rng.uniform(-60, 60, (5, 2))])}
    result = verify(mission, paths)
    for j, target in enumerate(targets):
        want = sum(_quadrature(sensor, paths[v.id], v.gain, np.array([target.x, target.y]),
                               target.k) for v in vehicles)
        assert_allclose(result.collected[j], want, rtol=1e-9)
    lengths = [np.hypot(*np.diff(paths[v], axis=0).T).sum() for v in ("a", "b")]
    assert_allclose(result.path_times, [lengths[0] / 2.0, lengths[1] / 1.0])
    assert result.mission_time == pytest.approx(max(lengths[0] / 2.0, lengths[1]))


def test_information_from_vehicles_adds(two_targets):
    """Two identical vehicles on the same path collect twice what one does."""
    path = np.array([[0.0, 0.0], [30.0, 0.0]])
    one = verify(two_targets, {"v": path}).collected
    twin = two_targets.replace(vehicles=two_targets.vehicles + (
        Vehicle("w", 0.0, 0.0, speed=2.0, bandwidth=1.5),))
    both = verify(twin, {"v": path, "w": path}).collected
    assert_allclose(both, 2 * one, rtol=1e-14)


def test_satisfaction_uses_the_spec_tolerance(two_targets):
    """collected >= required (1 - 1e-6) counts as satisfied, a hair less does not."""
    result = verify(two_targets, {"v": np.array([[0.0, 0.0], [30.0, 0.0]])})
    scaled = [Target(t.id, t.x, t.y, t.k, info=c / (1 - 0.99e-6))
              for t, c in zip(two_targets.targets, result.collected, strict=True)]
    assert verify(two_targets.replace(targets=tuple(scaled)),
                  {"v": np.array([[0.0, 0.0], [30.0, 0.0]])}).ok
    scaled = [Target(t.id, t.x, t.y, t.k, info=c / (1 - 1.01e-6))
              for t, c in zip(two_targets.targets, result.collected, strict=True)]
    assert not verify(two_targets.replace(targets=tuple(scaled)),
                      {"v": np.array([[0.0, 0.0], [30.0, 0.0]])}).ok


def test_path_must_start_at_the_vehicle(two_targets):
    """A path elsewhere than the vehicle's start is bad input."""
    with pytest.raises(InputError, match="starts at"):
        verify(two_targets, {"v": np.array([[1.0, 0.0], [30.0, 0.0]])})


def test_missed_end_point_is_reported(two_targets):
    """A vehicle with a required end that stops elsewhere makes the result not ok."""
    mission = two_targets.replace(vehicles=(Vehicle("v", 0, 0, 2.0, 1.5, end=(0.0, 0.0)),))
    result = verify(mission, {"v": np.array([[0.0, 0.0], [300.0, 0.0]])})
    assert result.satisfied.all() and not result.ok and "ends at" in result.end_errors[0]


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
def test_riccati_form_equals_information_form(sensor):
    """Section III: with R_w = 0, Pdot = -P^2 w f(r) integrates to 1/(1/p0 + I), to 1e-8."""
    points = np.array([[0.0, -3.0], [6.0, 1.0], [9.0, 8.0], [2.0, 12.0]])
    speed, bandwidth, k, p0, target = 1.5, 2.0, 2.5, 4.0, (4.0, 4.0)
    times, variance = riccati_variance(sensor, points, speed, bandwidth, target, k, p0)
    mission = Mission((Target("t", *target, k=k, info=1.0),),
                      (Vehicle("v", 0.0, -3.0, speed, bandwidth),), Sensor(sensor))
    for m in range(2, len(points) + 1):
        info = verify(mission, {"v": points[:m]}).collected[0]
        assert_allclose(variance[m - 1], 1 / (1 / p0 + info), rtol=1e-8)


def test_steady_state_with_process_noise():
    """eq. 56: at a fixed range, Pdot = -P^2 w k^4/r^4 + R_w settles at sqrt(R_w R_v / C^2)."""
    k, r, w, noise = 2.0, 3.0, 1.5, 40.0
    p_ss = steady_state_variance(noise, k, r, w)
    assert_allclose(p_ss, np.sqrt(noise * r**4 / (k**4 * w)))
    # A vehicle circling the target at radius r sees a constant range (fine polygon, ~r).
    angles = np.linspace(0, 40 * np.pi, 8001)
    circle = np.c_[r * np.cos(angles), r * np.sin(angles)]
    _, variance = riccati_variance("low-snr", circle, 1.0, w, (0.0, 0.0), k, p0=100.0,
                                   process_noise=noise)
    chord_range = r * np.cos(np.pi / 8000 * 20)  # the polygon's mid-chord range
    assert steady_state_variance(noise, k, chord_range, w) <= variance[-1] <= p_ss * 1.0001
