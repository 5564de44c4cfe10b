"""The sparse verifier (issue 18) against the dense integrator: collected values differ by at
most the reported far bound, the bound really bounds the left-out part, and verdicts agree."""

from __future__ import annotations

from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tourplan import Mission, Sensor, Target, Vehicle, verification, verify
from tourplan.verification import SATISFACTION_TOLERANCE, collected_information


def _dense(mission: Mission, paths: dict[str, np.ndarray]) -> np.ndarray:
    """Every segment against every target, vehicle by vehicle (the reference)."""
    return sum(collected_information(mission.sensor, paths[v.id], v.gain, mission.positions,
                                     mission.visibility) for v in mission.vehicles)


def _random_mission(seed: int, sensor: Sensor, clustered: bool, far_vehicle: bool,
                    count: int) -> tuple[Mission, dict[str, np.ndarray]]:
    """Targets spread over 1 km or in a few tight clusters; 2-3 vehicles flying random
    polylines among them, optionally one more circling 5-20 km away."""
    rng = np.random.default_rng(seed)
    if clustered:
        centres = rng.uniform(0.0, 1000.0, (3, 2))
        xy = centres[rng.integers(0, 3, count)] + rng.normal(0.0, 20.0, (count, 2))
    else:
        xy = rng.uniform(0.0, 1000.0, (count, 2))
    targets = tuple(Target(f"t{j}", float(x), float(y), k=float(rng.uniform(1.0, 6.0)),
                           info=float(rng.uniform(0.01, 2.0)))
                    for j, (x, y) in enumerate(xy))
    vehicles, paths = [], {}
    for i in range(int(rng.integers(2, 4))):
        start = rng.uniform(0.0, 1000.0, 2)
        stops = xy[rng.choice(count, size=int(rng.integers(3, 30)))]
        vehicles.append(Vehicle(f"v{i}", *start, speed=float(rng.uniform(0.5, 3.0)),
                                bandwidth=float(rng.uniform(0.5, 2.0))))
        paths[f"v{i}"] = np.vstack([start, stops + rng.normal(0.0, 4.0, stops.shape)])
    if far_vehicle:
        centre = rng.uniform(5000.0, 20000.0, 2)
        angles = np.linspace(0.0, 2.0 * np.pi, 12)
        ring = centre + 300.0 * np.c_[np.cos(angles), np.sin(angles)]
        vehicles.append(Vehicle("far", *ring[0], speed=1.0, bandwidth=2.0))
        paths["far"] = ring
    return Mission(targets, tuple(vehicles), sensor), paths


def _sparse(mission: Mission, paths: dict[str, np.ndarray]) -> verification.Verification:
    """verify with the dense rule off and a first cut-off of 3 k: the far field is cut."""
    with (mock.patch.object(verification, "DENSE_PAIRS", 0),
          mock.patch.object(verification, "_FIRST_CUTOFF_IN_K", 3.0)):
        return verify(mission, paths)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sensor=st.sampled_from(list(Sensor)),
       clustered=st.booleans(), far_vehicle=st.booleans(), count=st.integers(5, 120))
def test_sparse_collected_is_within_the_far_bound_of_dense(seed, sensor, clustered,
                                                           far_vehicle, count):
    """0 <= dense - collected <= far_bound (the left-out part is what dense - collected is),
    and the verdicts are the dense ones."""
    mission, paths = _random_mission(seed, sensor, clustered, far_vehicle, count)
    result = _sparse(mission, paths)
    dense = _dense(mission, paths)
    rounding = 1e-11 * np.abs(dense)
    left_out = dense - result.collected
    assert (left_out >= -rounding).all()
    assert (left_out <= result.far_bound + rounding).all()
    threshold = mission.required * (1.0 - SATISFACTION_TOLERANCE)
    clear = np.abs(dense - threshold) > 1e-9 * threshold  # not decided by rounding alone
    assert ((dense >= threshold) == result.satisfied)[clear].all()


@pytest.mark.parametrize("sensor", list(Sensor))
def test_far_bound_is_reported_and_tight_enough(sensor):
    """Spread targets: the cut really leaves segments out (bound > 0), the left-out part is
    below the bound and the bound within a few hundred times of it where it matters."""
    mission, paths = _random_mission(7, sensor, clustered=False, far_vehicle=True, count=150)
    result = _sparse(mission, paths)
    left_out = _dense(mission, paths) - result.collected
    assert (result.far_bound > 0).any()
    assert (left_out <= result.far_bound * (1 + 1e-12)).all()
    cut = result.far_bound > 0
    assert np.median(result.far_bound[cut] / np.maximum(left_out[cut], 1e-300)) < 300
    assert result.to_dict()["far_bound"] == pytest.approx(result.far_bound.max())


def _open_at_first_cutoff(mission: Mission, paths: dict[str, np.ndarray]) -> np.ndarray:
    """Targets whose verdict the first cut-off (3 k) leaves open."""
    segments = verification._Segments.of([(paths[v.id], v.gain) for v in mission.vehicles])
    chosen = np.arange(len(mission.targets))
    targets, near, bound, _ = verification._near_and_far(
        mission, segments, chosen, 3.0 * float(np.median(mission.visibility)))
    part = verification._integrate(mission, segments, chosen, targets, near)
    threshold = mission.required * (1 - SATISFACTION_TOLERANCE)
    return (part < threshold) & (part + bound >= threshold)


@pytest.mark.parametrize("sensor", list(Sensor))
@pytest.mark.parametrize("side", [+1, -1])
def test_tight_targets_get_the_dense_verdict(sensor, side):
    """Requirements a hair (1e-7 relative) above or below the dense value: the first cut-off
    cannot decide some of them, the grown one does, as the dense integrator would."""
    mission, paths = _random_mission(11, sensor, clustered=True, far_vehicle=True, count=80)
    dense = _dense(mission, paths)
    tight = tuple(Target(t.id, t.x, t.y, t.k,
                         info=float(c * (1 - side * 1e-7) / (1 - SATISFACTION_TOLERANCE)))
                  for t, c in zip(mission.targets, dense, strict=True))
    mission = mission.replace(targets=tight)
    if side > 0:  # satisfied by 1e-7: the near part alone is short of it at first
        assert _open_at_first_cutoff(mission, paths).any()
    result = _sparse(mission, paths)
    assert result.satisfied.all() if side > 0 else not result.satisfied.any()


def test_small_missions_integrate_every_pair(two_targets):
    """Below DENSE_PAIRS pairs nothing is cut: the bound is 0 and the values are dense."""
    path = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 30.0]])
    result = verify(two_targets, {"v": path})
    assert (result.far_bound == 0).all() and result.to_dict()["far_bound"] == 0.0
    np.testing.assert_allclose(result.collected, _dense(two_targets, {"v": path}), rtol=1e-13)
