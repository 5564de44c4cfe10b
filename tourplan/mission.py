"""Mission data: targets, vehicles and the sensor model, immutable and validated once when built.

Units: metres, seconds, radians; information in nats (the information filter's zeta = 1/P).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property

import numpy as np

from .errors import InputError
from .geography import GeoFrame

__all__ = ["Sensor", "Target", "Vehicle", "Mission"]


class Sensor(StrEnum):
    """How information accrues with range r (the paper, eq. 12/37)."""

    LOW_SNR = "low-snr"  # Idot = w k^4 / r^4, the first-order expansion of Shannon's capacity
    SHANNON = "shannon"  # Idot = w ln(1 + k^4 / r^4), in nats


# Coordinates the files accept (larger ones are almost always unit mistakes, and k^4/r^4
# would leave float64's range): every input and every path the planner writes stays within.
MAX_COORDINATE = 1e12
# w / V outside this range makes the information rates (w k^4 / r^4 and what they integrate
# to) overflow or vanish in float64 for ordinary k and distances: almost always a unit mistake.
GAIN_RANGE = (1e-100, 1e100)
# A path's first point (and a fixed end's last) may miss its vehicle's start (end) by this
# much, relative to the mission's extent (`Mission.scale`): written numbers are exact, a
# user's own file may round.
PATH_END_TOLERANCE = 1e-6


def _finite(value: float, name: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}", column=name)
    return value


def _positive(value: float, name: str) -> float:
    value = _finite(value, name)
    if value <= 0:
        raise InputError(f"{name} must be > 0, got {value!r}", column=name)
    return value


def _non_negative(value: float, name: str) -> float:
    value = _finite(value, name)
    if value < 0:
        raise InputError(f"{name} must be >= 0, got {value!r}", column=name)
    return value


def _optional_finite(value: float | None, name: str) -> float | None:
    return None if value is None else _finite(value, name)


@dataclass(frozen=True)
class Target:
    """A target at (x, y) with visibility k that needs `info` nats of information.

    The requirement may be built from variances instead (`Target.from_variances`): the
    information filter gives info = 1/p_final - 1/p0 (the paper, Section III). `p0` is kept,
    when known, so that final variances can be reported.
    """

    id: str
    x: float
    y: float
    k: float
    info: float
    p0: float | None = None
    sigma_pos: float = 0.0
    sigma_k: float = 0.0
    q_k: float = 0.0
    true_x: float | None = None
    true_y: float | None = None
    true_k: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id.strip():
            raise InputError("id must be non-empty text", column="id")
        object.__setattr__(self, "x", _finite(self.x, "x"))
        object.__setattr__(self, "y", _finite(self.y, "y"))
        object.__setattr__(self, "k", _positive(self.k, "k"))
        object.__setattr__(self, "info", _positive(self.info, "info"))
        if self.p0 is not None:
            object.__setattr__(self, "p0", _positive(self.p0, "p0"))
        for name in ("sigma_pos", "sigma_k", "q_k"):
            object.__setattr__(self, name, _non_negative(getattr(self, name), name))
        for name in ("true_x", "true_y"):
            object.__setattr__(self, name, _optional_finite(getattr(self, name), name))
        if self.true_k is not None:
            object.__setattr__(self, "true_k", _positive(self.true_k, "true_k"))

    @classmethod
    def from_variances(cls, id: str, x: float, y: float, k: float, p0: float, p_final: float,
                       **extra: float | None) -> Target:
        """A target whose requirement is to bring its variance from p0 down to p_final."""
        p0 = _positive(p0, "p0")
        p_final = _positive(p_final, "p_final")
        if not p_final < p0:
            raise InputError(f"p_final must be < p0, got p_final={p_final!r} >= p0={p0!r}",
                             column="p_final")
        return cls(id, x, y, k, info=1.0 / p_final - 1.0 / p0, p0=p0, **extra)

    def final_variance(self, collected: float) -> float | None:
        """Variance after `collected` nats: P = 1 / (1/p0 + I); None when no prior is known."""
        return None if self.p0 is None else 1.0 / (1.0 / self.p0 + collected)


@dataclass(frozen=True)
class Vehicle:
    """A unicycle at constant speed with a sensor of bandwidth w, starting at (x, y)."""

    id: str
    x: float
    y: float
    speed: float
    bandwidth: float
    heading: float | None = None
    turn_radius: float = 0.0
    end: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id.strip():
            raise InputError("id must be non-empty text", column="id")
        object.__setattr__(self, "x", _finite(self.x, "x"))
        object.__setattr__(self, "y", _finite(self.y, "y"))
        object.__setattr__(self, "speed", _positive(self.speed, "speed"))
        object.__setattr__(self, "bandwidth", _positive(self.bandwidth, "bandwidth"))
        object.__setattr__(self, "heading", _optional_finite(self.heading, "heading"))
        object.__setattr__(self, "turn_radius", _non_negative(self.turn_radius, "turn_radius"))
        if self.end is not None:
            end_x, end_y = self.end
            object.__setattr__(self, "end", (_finite(end_x, "end_x"), _finite(end_y, "end_y")))
        gain = self.bandwidth / self.speed
        if not GAIN_RANGE[0] <= gain <= GAIN_RANGE[1]:
            raise InputError(
                f"bandwidth / speed = {gain:.3g} is outside {GAIN_RANGE[0]:g} to "
                f"{GAIN_RANGE[1]:g}: the information rates would leave float64's range "
                "(check the units)", column="bandwidth")

    @property
    def start(self) -> tuple[float, float]:
        return (self.x, self.y)

    @property
    def gain(self) -> float:
        """w / V: information per metre of path per unit of the sensing integrand."""
        return self.bandwidth / self.speed


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Mission:
    """Targets, vehicles and the sensor model; vectorised views are derived once, read-only."""

    targets: tuple[Target, ...]
    vehicles: tuple[Vehicle, ...]
    sensor: Sensor = Sensor.LOW_SNR
    name: str = field(default="mission", compare=False)
    # Where x, y lie on the Earth (None: a local frame with no known place).
    frame: GeoFrame | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", tuple(self.targets))
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        object.__setattr__(self, "sensor", Sensor(self.sensor))
        if not self.targets:
            raise InputError("a mission needs at least one target")
        if not self.vehicles:
            raise InputError("a mission needs at least one vehicle")
        for kind, items in (("target", self.targets), ("vehicle", self.vehicles)):
            seen: set[str] = set()
            for item in items:
                if item.id in seen:
                    raise InputError(f"duplicate {kind} id {item.id!r}", column="id")
                seen.add(item.id)

    def replace(self, **changes: object) -> Mission:
        """A new, re-validated mission with some fields changed."""
        fields = {"targets": self.targets, "vehicles": self.vehicles, "sensor": self.sensor,
                  "name": self.name, "frame": self.frame}
        unknown = set(changes) - set(fields)
        if unknown:
            raise TypeError(f"unknown Mission fields: {sorted(unknown)}")
        fields.update(changes)
        return Mission(**fields)  # type: ignore[arg-type]

    @cached_property
    def positions(self) -> np.ndarray:
        """(n, 2) target positions."""
        return _read_only(np.array([(t.x, t.y) for t in self.targets], dtype=float))

    @cached_property
    def visibility(self) -> np.ndarray:
        """(n,) target visibilities k."""
        return _read_only(np.array([t.k for t in self.targets], dtype=float))

    @cached_property
    def required(self) -> np.ndarray:
        """(n,) required information per target, nats."""
        return _read_only(np.array([t.info for t in self.targets], dtype=float))

    @cached_property
    def target_index(self) -> dict[str, int]:
        return {t.id: i for i, t in enumerate(self.targets)}

    @cached_property
    def vehicle_index(self) -> dict[str, int]:
        return {v.id: i for i, v in enumerate(self.vehicles)}

    @property
    def scale(self) -> float:
        """A length typical of the mission (for tolerances): the extent of all points, >= 1."""
        points = np.vstack([self.positions, [v.start for v in self.vehicles]])
        return float(max(1.0, np.ptp(points, axis=0).max(), np.abs(points).max() * 1e-9))
