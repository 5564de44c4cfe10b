"""Kalman estimation of each target's state, position and visibility (the paper, Section IV).

Per target the state is alpha = (Z, A, B, k): the quantity the mission is about (Z, whose
information is the requirement), the position (A, B) and the visibility k. Every vehicle
measures every target, Y = C alpha + v, with C = sqrt(w) I_4 and a white noise of intensity
R_v = r^4 / k^4 (R_v^-1 = f(r), the sensing rate, at the TRUE range and visibility: the
paper's eq. 41-49). The continuous filter is

    Pdot = -P C^T R_v^-1 C P + R_w,    alphadot = K (Y - C alpha),    K = P C^T R_v^-1,

with process noise R_w = diag(0, 0, 0, q_k) on k only (eq. 50-51; at a fixed range its
covariance settles at eq. 56, P_ss = sqrt(R_w R_v / C^2)).

Position model: the paper's linear one. A and B are measured directly, like Z and k, with the
same range-dependent noise; a real range-and-bearing sensor is nonlinear, and this model stands
for it linearised with the same information rate in both axes.

Discrete time. Over a step the vehicle's continuous record Y(t) is summarised by its optimally
weighted mean z = alpha + e, e ~ N(0, I / iota), where iota = w * integral of f(r) dt over the
step (the nats the step collects, computed exactly with `tourplan.sensing`): for a constant
state that summary loses nothing, so with R_w = 0 the discrete covariance equals the closed
form 1 / (1/p0 + I(t)) at every step, whatever the step. Process noise is added half before,
half after each update (Strang splitting), so the discrete filter converges to the continuous
Riccati equation with error O(dt^2).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import norm

from .errors import InputError
from .geometry.polyline import path_length, segment_lengths
from .mission import Mission, Sensor, Target
from .sensing import approach_radius, segment_integrals

__all__ = [
    "QUANTITIES",
    "DEFAULT_Z_PRIOR",
    "KalmanBank",
    "TrackResult",
    "prior_of",
    "draw_truth",
    "measure",
    "step_information",
    "track_along_path",
    "conservative_mission",
]

log = logging.getLogger("tourplan")

QUANTITIES = ("z", "x", "y", "k")  # the paper's alpha = (Z, A, B, k)
# Prior variance of Z when a target gives its requirement as info (no p0): the information
# filter's unit prior, so that the requirement still reads as 1/p_final - 1/p0.
DEFAULT_Z_PRIOR = 1.0
# Smallest visibility a drawn truth or a conservative k may take, as a fraction of the estimate.
_MIN_K_FRACTION = 0.05


class KalmanBank:
    """Kalman filters for n independent targets, each with the state alpha = (Z, A, B, k).

    Mutable on purpose: the closed loop updates it step by step. `mean` is (n, 4),
    `covariance` (n, 4, 4); `process_noise` (n,) is R_w of k.
    """

    def __init__(self, mean: np.ndarray, covariance: np.ndarray,
                 process_noise: np.ndarray | None = None) -> None:
        self.mean = np.array(mean, dtype=float).reshape(-1, 4)
        n = len(self.mean)
        covariance = np.array(covariance, dtype=float)
        if covariance.shape == (n, 4):
            covariance = covariance[:, :, None] * np.eye(4)
        if covariance.shape != (n, 4, 4):
            raise InputError(f"covariance must be (n, 4) or (n, 4, 4), got {covariance.shape}")
        self.covariance = covariance
        noise = np.zeros(n) if process_noise is None else np.asarray(process_noise, float)
        self.process_noise = np.broadcast_to(noise, (n,)).copy()
        self._prior_z_variance = self.covariance[:, 0, 0].copy()

    @classmethod
    def from_targets(cls, targets: Sequence[Target]) -> KalmanBank:
        """Filters started at each target's prior (`prior_of`)."""
        priors = [prior_of(t) for t in targets]
        return cls(np.array([m for m, _ in priors]), np.array([v for _, v in priors]),
                   np.array([t.q_k for t in targets]))

    def predict(self, dt: float) -> None:
        """Propagate over dt: alpha is constant, P grows by R_w dt on k."""
        self.covariance[:, 3, 3] += self.process_noise * dt

    def update(self, measurement: np.ndarray, information: np.ndarray) -> None:
        """Fuse z = alpha + e, e ~ N(0, I / iota) per target (iota = 0: nothing learnt).

        K = P iota (I + iota P)^-1 and P+ = (I + iota P)^-1 P: the same as P (P + R)^-1 with
        R = I / iota, written so that iota -> 0 is harmless.
        """
        iota = np.asarray(information, dtype=float)[:, None, None]
        eye = np.eye(4)
        system = eye + iota * self.covariance
        gain = np.linalg.solve(system, iota * self.covariance).transpose(0, 2, 1)
        innovation = np.asarray(measurement, dtype=float) - self.mean
        self.mean = self.mean + np.einsum("nij,nj->ni", gain, innovation)
        covariance = np.linalg.solve(system, self.covariance)
        self.covariance = 0.5 * (covariance + covariance.transpose(0, 2, 1))

    def step(self, dt: float, measurement: np.ndarray, information: np.ndarray) -> None:
        """One discrete step: half the process noise, the update, the other half."""
        self.predict(0.5 * dt)
        self.update(measurement, information)
        self.predict(0.5 * dt)

    @property
    def variance(self) -> np.ndarray:
        """(n, 4) marginal variances of (Z, A, B, k)."""
        return np.diagonal(self.covariance, axis1=1, axis2=2).copy()

    @property
    def z_information(self) -> np.ndarray:
        """(n,) nats learnt about Z so far by the filter's account: 1/P_Z - 1/P_Z(0)."""
        return 1.0 / self.covariance[:, 0, 0] - 1.0 / self._prior_z_variance

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) estimated positions (A, B)."""
        return self.mean[:, 1:3].copy()


def prior_of(target: Target) -> tuple[np.ndarray, np.ndarray]:
    """Prior mean and variances of (Z, A, B, k): Z ~ N(0, p0 or DEFAULT_Z_PRIOR), position
    N((x, y), sigma_pos^2), k N(k, sigma_k^2). A zero sigma is a known quantity."""
    p0 = target.p0 if target.p0 is not None else DEFAULT_Z_PRIOR
    mean = np.array([0.0, target.x, target.y, target.k])
    variance = np.array([p0, target.sigma_pos**2, target.sigma_pos**2, target.sigma_k**2])
    return mean, variance


def draw_truth(targets: Sequence[Target], rng: np.random.Generator) -> np.ndarray:
    """(n, 4) true (Z, A, B, k): the file's true_* columns where given, else drawn from the
    priors. k is drawn from its prior truncated at 5 % of the estimate (k must stay > 0)."""
    truth = np.empty((len(targets), 4))
    for j, target in enumerate(targets):
        mean, variance = prior_of(target)
        draw = mean + np.sqrt(variance) * rng.standard_normal(4)
        while draw[3] < _MIN_K_FRACTION * target.k:
            draw[3] = mean[3] + math.sqrt(variance[3]) * rng.standard_normal()
        if target.true_x is not None and target.true_y is not None:
            draw[1:3] = (target.true_x, target.true_y)
        if target.true_k is not None:
            draw[3] = target.true_k
        truth[j] = draw
    return truth


def measure(truth: np.ndarray, information: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
    """A step's measurement z = alpha + e, e ~ N(0, I / iota) (iota = 0 gives no measurement:
    the returned row is the truth, which the update weights by zero)."""
    iota = np.asarray(information, dtype=float)
    noise = rng.standard_normal(truth.shape)
    with np.errstate(divide="ignore"):
        scale = np.where(iota > 0, 1.0 / np.sqrt(np.where(iota > 0, iota, 1.0)), 0.0)
    return truth + noise * scale[:, None]


def step_information(sensor: Sensor | str, starts: np.ndarray, ends: np.ndarray,
                     gains: np.ndarray, targets: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(n,) nats a step collects about each target: the sum over vehicles of
    gain * integral of f along the vehicle's segment (starts, ends: (m, 2); gains: (m,))."""
    integrals = segment_integrals(sensor, starts, ends, targets, k)
    return (np.asarray(gains, dtype=float)[:, None] * integrals).sum(axis=0)


@dataclass(frozen=True)
class TrackResult:
    """A filter's history along one path: at each step end, the estimates and variances."""

    times: np.ndarray  # (T,)
    mean: np.ndarray  # (T, 4)
    variance: np.ndarray  # (T, 4)
    truth: np.ndarray  # (4,)
    points: np.ndarray  # (T, 2) vehicle positions


def _sample_polyline(points: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Break points of the polyline (its vertices and points every `spacing` of arc length),
    and for each the index of the step (of length `spacing`) that it ends."""
    seg = segment_lengths(points)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    samples = np.arange(spacing, arc[-1], spacing)
    merged = np.unique(np.concatenate([arc, samples]))
    xy = np.column_stack([np.interp(merged, arc, points[:, 0]),
                          np.interp(merged, arc, points[:, 1])])
    step_of = np.ceil(merged[1:] / spacing - 1e-9).astype(int) - 1
    return xy, np.maximum(step_of, 0)


def track_along_path(sensor: Sensor | str, points: np.ndarray, *, speed: float,
                     bandwidth: float, truth: np.ndarray, prior_mean: np.ndarray,
                     prior_variance: np.ndarray, process_noise: float = 0.0, dt: float,
                     rng: np.random.Generator) -> TrackResult:
    """Run one target's filter while a vehicle flies a given polyline at `speed`.

    The measurement noise is that of the TRUE target (position and k in `truth`); each step of
    dt seconds fuses one summarised measurement (see the module docstring).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    truth = np.asarray(truth, dtype=float)
    xy, step_of = _sample_polyline(points, speed * dt)
    pieces = segment_integrals(sensor, xy[:-1], xy[1:], truth[None, 1:3], truth[3:4])[:, 0]
    steps = int(step_of.max()) + 1 if len(step_of) else 0
    information = bandwidth / speed * np.bincount(step_of, weights=pieces, minlength=steps)
    bank = KalmanBank(np.asarray(prior_mean, float)[None], np.asarray(prior_variance,
                                                                      float)[None],
                      np.array([process_noise]))
    total = path_length(points)
    ends = np.minimum(np.arange(1, steps + 1) * speed * dt, total)
    times = np.concatenate([[0.0], ends / speed])
    means, variances = [bank.mean[0].copy()], [bank.variance[0]]
    for i in range(steps):
        step_dt = times[i + 1] - times[i]
        bank.step(step_dt, measure(truth[None], information[i:i + 1], rng), information[i:i + 1])
        means.append(bank.mean[0].copy())
        variances.append(bank.variance[0])
    arc = np.concatenate([[0.0], np.cumsum(segment_lengths(points))])
    where = times * speed
    positions = np.column_stack([np.interp(where, arc, points[:, 0]),
                                 np.interp(where, arc, points[:, 1])])
    return TrackResult(times, np.array(means), np.array(variances), truth, positions)


def _approach_information(sensor: Sensor, k: float, radius: float) -> float:
    """Integral of f on a straight approach from far away to `radius` from the target."""
    far = 1e6 * max(k, radius)
    return float(segment_integrals(sensor, np.array([[far, 0.0]]), np.array([[radius, 0.0]]),
                                   np.zeros((1, 2)), np.array([k]))[0, 0])


def conservative_mission(mission: Mission, confidence: float) -> Mission:
    """The mission with a conservative visibility and requirement per uncertain target, so that
    a plan that satisfies it still satisfies the TRUE targets with about `confidence`.

    The level is split over the m uncertain quantities (a sigma_k or a sigma_pos > 0 each;
    they are independent, so each gets c^(1/m), the Sidak split). Then, per target:
      - k' = k - z sigma_k with z the normal quantile of that level (one-sided: only a
        smaller k hurts), at least 5 % of k;
      - a position error up to rho = sigma_pos sqrt(-2 ln(1 - level)) (the quantile of its
        Rayleigh-distributed size) moves the target up to rho farther from the path: the
        requirement is raised to what a straight approach collects at a radius rho closer
        than the one that just meets the requirement (for low-snr: info (R / (R - rho))^3,
        R the approach radius for the fleet's smallest gain w/V). The approach radius is the
        smaller of the approach and pass radii, so this covers passes too. If R <= rho the
        radius is kept at R / 5 at least, and a warning says that the level is not assured.
    """
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must be in (0, 1), got {confidence!r}", column="confidence")
    uncertain = sum((t.sigma_k > 0) + (t.sigma_pos > 0) for t in mission.targets)
    if uncertain == 0:
        return mission
    level = confidence ** (1.0 / uncertain)
    z = float(norm.ppf(level))
    rho_factor = math.sqrt(-2.0 * math.log1p(-level))
    gain = min(v.gain for v in mission.vehicles)
    targets = []
    for target in mission.targets:
        k = target.k
        if target.sigma_k > 0:
            k = max(k - z * target.sigma_k, _MIN_K_FRACTION * target.k)
            if k == _MIN_K_FRACTION * target.k:
                log.warning("target %s: k - %.2f sigma_k is below %.0f %% of k; kept there",
                            target.id, z, 100 * _MIN_K_FRACTION)
        info = target.info
        if target.sigma_pos > 0:
            rho = rho_factor * target.sigma_pos
            radius = approach_radius(mission.sensor, k, info / gain)
            closer = radius - rho
            if closer < 0.2 * radius:
                log.warning("target %s: its position error (%.3g m at this level) is not small "
                            "against its approach radius (%.3g m); the confidence is not assured",
                            target.id, rho, radius)
                closer = 0.2 * radius
            if closer > 0:
                info = gain * _approach_information(mission.sensor, k, closer)
        targets.append(replace(target, k=k, info=max(info, target.info)))
    log.info("conservative mission at confidence %.3g: %d uncertain quantities, each at %.4g",
             confidence, uncertain, level)
    return mission.replace(targets=tuple(targets))
