"""The Kalman estimators: closed forms, the continuous limit, eq. 56, consistency, confidence."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import chi2

from tourplan import InputError, Mission, Sensor, Target, Vehicle, verify
from tourplan.estimation import (
    KalmanBank,
    conservative_mission,
    draw_truth,
    prior_of,
    track_along_path,
)
from tourplan.sensing import pass_radius
from tourplan.verification import riccati_variance, steady_state_variance

PATH = np.array([[0.0, 0.0], [40.0, 6.0], [55.0, -10.0], [20.0, -30.0]])
TRUTH = np.array([0.3, 30.0, -4.0, 9.0])  # Z, A, B, k


def _track(dt, *, q=0.0, seed=0, sensor=Sensor.LOW_SNR, truth=TRUTH, path=PATH,
           variance=(1.0, 4.0, 4.0, 4.0)):
    mean = np.array([0.0, truth[1] + 1.0, truth[2] - 1.0, truth[3] + 1.5])
    return track_along_path(sensor, path, speed=2.0, bandwidth=1.5, truth=truth,
                            prior_mean=mean, prior_variance=np.array(variance),
                            process_noise=q, dt=dt, rng=np.random.default_rng(seed))


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
@pytest.mark.parametrize("dt", [0.05, 3.0])
def test_covariance_is_the_closed_form_information(sensor, dt):
    """R_w = 0: every variance ends at 1/(1/p0 + I), I integrated by verify on the same path."""
    result = _track(dt, sensor=sensor)
    mission = Mission((Target("t", TRUTH[1], TRUTH[2], k=TRUTH[3], info=1.0),),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.5),), sensor)
    collected = verify(mission, {"v": PATH}).collected[0]
    assert_allclose(result.variance[-1], 1.0 / (1.0 / np.array([1, 4, 4, 4]) + collected),
                    rtol=1e-9)
    assert result.times[-1] == pytest.approx(verify(mission, {"v": PATH}).mission_time)


def test_discrete_filter_converges_to_the_riccati_equation():
    """With process noise the discrete P(t_f) of k tends to the continuous one as O(dt^2)."""
    q = 0.05
    _, exact = riccati_variance(Sensor.LOW_SNR, PATH, 2.0, 1.5, tuple(TRUTH[1:3]), TRUTH[3],
                                4.0, process_noise=q)
    errors = [abs(_track(dt, q=q).variance[-1, 3] - exact[-1]) for dt in (2.0, 1.0, 0.5, 0.25)]
    assert errors[-1] < 1e-3 * exact[-1]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert (ratios > 2.5).all(), errors  # second order: towards 4 per halving


def test_steady_state_of_eq_56_is_reached_with_process_noise():
    """Loitering at a fixed range r with R_w = 40, P_k settles at sqrt(R_w R_v / C^2)."""
    k, r, q = 10.0, 15.0, 40.0  # R_w = 40 as in the paper's Fig. 2; time constant 0.15 s
    angles = np.linspace(0.0, 2 * np.pi, 721)
    circle = np.column_stack([r * np.cos(angles), r * np.sin(angles)])
    truth = np.array([0.0, 0.0, 0.0, k])
    start_circle = np.vstack([[r, 0.0], circle])
    result = _track(0.05, q=q, truth=truth, path=start_circle)
    assert_allclose(result.variance[-1, 3], steady_state_variance(q, k, r, 1.5), rtol=5e-3)


def test_estimates_are_consistent_over_seeds():
    """Normalised estimation errors over 200 seeds fall within 99.9 % chi-square bounds."""
    runs = 200
    nees = []
    for seed in range(runs):
        rng = np.random.default_rng(seed)
        target = Target("t", 30.0, -4.0, k=9.0, info=1.0, p0=1.0, sigma_pos=2.0, sigma_k=2.0)
        truth = draw_truth([target], rng)[0]
        mean, variance = prior_of(target)
        result = track_along_path(Sensor.LOW_SNR, PATH, speed=2.0, bandwidth=1.5, truth=truth,
                                  prior_mean=mean, prior_variance=variance, dt=1.0, rng=rng)
        error = result.mean[-1] - truth
        nees.append(float((error**2 / result.variance[-1]).sum()))
    total = sum(nees)
    low, high = chi2.ppf([0.0005, 0.9995], 4 * runs)
    assert low < total < high, total / runs


def test_estimates_converge_and_are_reproducible():
    """The error shrinks from the prior's; the same seed gives the same history."""
    first, again = _track(0.5, seed=3), _track(0.5, seed=3)
    assert_allclose(first.mean, again.mean, rtol=0, atol=0)
    assert (first.variance[-1] < 0.1 * first.variance[0]).all()
    final, prior = (np.abs(first.mean[i, 1:] - TRUTH[1:]).max() for i in (-1, 0))
    assert final < prior


def test_bank_update_with_zero_information_changes_nothing():
    """iota = 0 (a step that learns nothing) leaves means and covariances alone."""
    bank = KalmanBank(np.ones((2, 4)), np.full((2, 4), 2.0), np.array([0.0, 1.0]))
    bank.update(np.zeros((2, 4)), np.zeros(2))
    assert_allclose(bank.mean, 1.0)
    assert_allclose(bank.variance, 2.0)
    bank.predict(3.0)
    assert_allclose(bank.variance[:, 3], [2.0, 5.0])


def _uncertain_mission():
    return Mission((Target("t", 0.0, 0.0, k=10.0, info=2.0, sigma_k=1.5, sigma_pos=2.0),
                    Target("u", 50.0, 0.0, k=8.0, info=1.0)),
                   (Vehicle("v", -500.0, 0.0, speed=2.0, bandwidth=1.0),))


def test_conservative_mission_lowers_k_and_raises_requirements():
    """Uncertain targets get a smaller k and a larger requirement, growing with confidence;
    a target known exactly is left alone."""
    mission = _uncertain_mission()
    low, high = conservative_mission(mission, 0.8), conservative_mission(mission, 0.99)
    assert high.targets[1] == mission.targets[1] == low.targets[1]
    assert high.targets[0].k < low.targets[0].k < mission.targets[0].k
    assert high.targets[0].info > low.targets[0].info > mission.targets[0].info
    with pytest.raises(InputError):
        conservative_mission(mission, 1.0)


def test_confidence_holds_in_monte_carlo_on_a_straight_pass():
    """A pass at the conservative pass radius satisfies the TRUE target in >= 95 % of 400
    seeds; the nominal pass (radius from the estimates) fails in a good share of them."""
    mission = Mission((Target("t", 0.0, 0.0, k=10.0, info=2.0, sigma_k=1.5, sigma_pos=2.0),),
                      (Vehicle("v", -5000.0, 0.0, speed=2.0, bandwidth=1.0),))
    gain = mission.vehicles[0].gain

    def success_rate(planned: Mission) -> float:
        target = planned.targets[0]
        d = pass_radius(planned.sensor, target.k, target.info / gain)
        path = np.array([[-5000.0, 0.0], [-5000.0, d], [5000.0, d]])
        hits = 0
        for seed in range(400):
            truth = draw_truth(mission.targets, np.random.default_rng(seed))[0]
            true = mission.replace(targets=(Target("t", truth[1], truth[2], k=truth[3],
                                                   info=2.0),))
            hits += bool(verify(true, {"v": path}).ok)
        return hits / 400

    assert success_rate(conservative_mission(mission, 0.95)) >= 0.95
    assert success_rate(mission) < 0.7
