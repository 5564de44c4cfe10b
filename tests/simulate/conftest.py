"""Shared by the simulation tests: one vehicle, two uncertain targets, a small planner."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from tourplan import Mission, Target, Vehicle
from tourplan.simulate import Planner, default_planner


@pytest.fixture(scope="session")
def planner() -> Planner:
    return default_planner(iterations=30)


@pytest.fixture(scope="session")
def uncertain_mission() -> Callable[..., Mission]:
    """Two targets with uncertain positions and visibilities (b also with process noise)."""
    def make(sigma_pos: float = 3.0, sigma_k: float = 1.5) -> Mission:
        return Mission((Target("a", 100.0, 20.0, k=10.0, info=2.0, sigma_pos=sigma_pos,
                               sigma_k=sigma_k),
                        Target("b", 200.0, -30.0, k=12.0, info=3.0, p0=1.0,
                               sigma_pos=sigma_pos, sigma_k=sigma_k, q_k=0.01)),
                       (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0),))

    return make
