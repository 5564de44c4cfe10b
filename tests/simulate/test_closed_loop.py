"""One closed-loop run: truth-based verification and the estimates it ends with."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan import verify
from tourplan.simulate import simulate_run, true_mission


def test_closed_loop_satisfies_the_true_targets_as_verify_says(planner, uncertain_mission):
    """The closed loop ends with every TRUE target satisfied; its numbers are verify's on the
    flown polyline about the true targets, and the flown time is t_f."""
    mission = uncertain_mission()
    run = simulate_run(mission, rng=np.random.default_rng(1), planner=planner)
    again = verify(true_mission(mission, run.truth), run.paths)
    assert run.ok
    assert_allclose(run.verification.collected, again.collected, rtol=1e-12)
    assert run.mission_time == pytest.approx(again.mission_time)
    assert (np.abs(run.estimate - run.truth)[:, 1:] < 4 * np.sqrt(run.variance[:, 1:])).all()
