"""The compiled leg-target yields and gradients against CasADi's own derivatives of the same
formulas (`straight_information`), where the cases split: targets behind a leg's start,
beyond its end, abreast of it, on its line, and legs shorter than the smoothing. (Not at a
leg's end exactly: there the shannon quadrature's split point has one-sided derivatives, and
the two codes take different sides.)"""

from __future__ import annotations

import numpy as np
import pytest

from tourplan.mission import Sensor
from tourplan.nlp import ca, straight_information
from tourplan.pair_yields import pair_yields

SMOOTHING = 1e-3


def _casadi_pairs(sensor: Sensor, ends: np.ndarray, table: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    e, t = ca.SX.sym("e", 4), ca.SX.sym("t", 4)
    dx, dy = e[2] - e[0], e[3] - e[1]
    leg = ca.sqrt(dx * dx + dy * dy + SMOOTHING**2)
    value = straight_information(sensor, e[0], e[1], dx, dy, leg, t[:2].T, t[2], t[3])
    mapped = ca.Function("pairs", [e, t], [value, ca.gradient(value, e)]).map(ends.shape[1])
    values, gradients = mapped(ends, table)
    return np.asarray(values).ravel(), np.asarray(gradients)


@pytest.mark.parametrize("sensor", list(Sensor))
def test_pair_yields_and_gradients_equal_casadis(sensor):
    rng = np.random.default_rng(5)
    leg = np.array([0.0, 0.0, 10.0, 0.0])
    offsets = [(-4.0, 1.0), (14.0, -2.0), (5.0, 0.5), (5.0, 0.0), (0.05, 0.01), (-0.3, 3.0),
               (10.0, 1e-3), (30.0, 0.2)]
    ends = [leg] * len(offsets)
    targets = list(offsets)
    for _ in range(40):  # legs in every direction, targets anywhere near them
        a, b = rng.uniform(-20, 20, 2), rng.uniform(-20, 20, 2)
        ends.append(np.r_[a, b])
        targets.append(tuple(a + rng.uniform(-0.5, 1.5) * (b - a) + rng.normal(0, 3, 2)))
    ends.append(np.array([3.0, 3.0, 3.0 + 1e-5, 3.0]))  # a leg shorter than the smoothing
    targets.append((3.5, 3.2))
    ends = np.array(ends).T
    k = rng.uniform(1.0, 4.0, ends.shape[1])
    table = np.vstack([np.array(targets).T, k, (1e-2 * k) ** 2])
    values, gradients = pair_yields(sensor, ends, table, SMOOTHING)
    want_values, want_gradients = _casadi_pairs(sensor, ends, table)
    np.testing.assert_allclose(values, want_values, rtol=1e-9, atol=0)
    scale = np.abs(want_gradients).max(axis=0)
    # Far pairs lose digits in both codes alike (differences of nearly equal antiderivatives).
    np.testing.assert_allclose(gradients / scale, want_gradients / scale, rtol=0, atol=1e-6)
