"""Shared fixtures: tiny hand-checkable missions."""

from __future__ import annotations

from pathlib import Path

import pytest

from tourplan import Mission, Sensor, Target, Vehicle

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).parent.parent


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    return REPO


@pytest.fixture
def two_targets() -> Mission:
    """One vehicle at the origin, two targets ahead on either side of the x axis."""
    return Mission(
        (Target("a", 10.0, 2.0, k=2.0, info=1.0), Target("b", 20.0, -3.0, k=3.0, info=2.0)),
        (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.5),),
        Sensor.LOW_SNR,
    )
