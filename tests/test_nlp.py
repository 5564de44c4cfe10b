"""The symbolic yields: summed over leg-target pairs, with a Jacobian written out by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse

from tourplan import Sensor
from tourplan.nlp import ca, straight_information, summed_yields


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
def test_summed_yields_and_their_jacobian_match_casadis_own(sensor):
    """Three free points and a fixed start, the legs start->p0->p1->p2, every leg paired with
    some of four targets at two gains: values and Jacobian equal those of the same sums built
    from `straight_information` and differentiated by CasADi."""
    rng = np.random.default_rng(3)
    targets = rng.uniform(0.0, 20.0, (4, 2))
    k = rng.uniform(2.0, 5.0, 4)
    eps2 = (1e-2 * k) ** 2
    start = np.array([-5.0, 1.0])
    anchors = rng.uniform(0.0, 20.0, (3, 2))
    scale, smoothing = 2.0, 1e-4
    legs = [(-1, 0), (0, 1), (1, 2)]
    paired = [[0, 1, 2], [1, 3], [0, 2, 3]]
    gains = [1.0, 2.0, 2.0]

    z = ca.SX.sym("z", 6)

    def point(slot: int) -> ca.SX:
        return ca.DM(start) if slot < 0 else ca.DM(anchors[slot]) + scale * z[2 * slot:2 * slot + 2]

    expected = ca.SX.zeros(4)
    offset, rows, cols, table, weights = [], [], [], [], []
    for (a, b), near, gain in zip(legs, paired, gains, strict=True):
        pa, pb = point(a), point(b)
        dx, dy = pb[0] - pa[0], pb[1] - pa[1]
        leg = ca.sqrt(dx * dx + dy * dy + smoothing**2)
        expected[near] += gain * straight_information(sensor, pa[0], pa[1], dx, dy, leg,
                                                      targets[near], k[near],
                                                      ca.DM(eps2[near]))
        for j in near:
            p = len(table)
            for side, slot in enumerate((a, b)):
                for axis in (0, 1):
                    at = 4 * p + 2 * side + axis
                    offset.append(start[axis] if slot < 0 else anchors[slot, axis])
                    if slot >= 0:
                        rows.append(at)
                        cols.append(2 * slot + axis)
            table.append([*targets[j], k[j], eps2[j]])
            weights.append((j, p, gain))
    matrix = sparse.csr_matrix((np.full(len(rows), scale), (rows, cols)),
                               shape=(4 * len(table), 6))
    summing = sparse.csr_matrix(([w[2] for w in weights], ([w[0] for w in weights],
                                                           [w[1] for w in weights])),
                                shape=(4, len(table)))
    yields = summed_yields(sensor, (np.asarray(offset), matrix), np.asarray(table), summing,
                           smoothing)

    reference = ca.Function("reference", [z], [expected, ca.jacobian(expected, z)])
    zm = ca.MX.sym("z", 6)
    ours = ca.Function("ours", [zm], [yields(zm), ca.jacobian(yields(zm), zm)])
    for trial in range(3):
        at = rng.uniform(-1.0, 1.0, 6) * (trial > 0)
        value, jacobian = (np.asarray(ca.densify(v)) for v in ours(at))
        want_value, want_jacobian = (np.asarray(ca.densify(v)) for v in reference(at))
        np.testing.assert_allclose(value, want_value, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(jacobian, want_jacobian, rtol=1e-8, atol=1e-12)
        assert np.abs(want_jacobian).max() > 0
