"""Monte Carlo over seeds: reproducibility, the confidence level's success rate, options."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan.app.cli import main
from tourplan.simulate import simulate


def test_same_seed_same_simulation(planner, uncertain_mission):
    """A seed fixes truth, noise, plans and so every path and estimate."""
    first = simulate(uncertain_mission(), runs=2, seed=7, planner=planner)
    second = simulate(uncertain_mission(), runs=2, seed=7, planner=planner)
    for a, b in zip(first.runs, second.runs, strict=True):
        assert_allclose(a.paths["v"], b.paths["v"], rtol=0, atol=0)
        assert_allclose(a.history_mean, b.history_mean, rtol=0, atol=0)
    assert not np.allclose(first.runs[0].truth, first.runs[1].truth)


def test_confidence_holds_in_open_loop_monte_carlo(planner, uncertain_mission):
    """Flying the plan made at confidence 0.9 without feedback satisfies the true targets in
    >= 90 % of 30 fixed seeds; the nominal plan does in far fewer; it costs t_f."""
    mission = uncertain_mission(sigma_pos=1.0, sigma_k=1.0)
    robust = simulate(mission, runs=30, seed=3, planner=planner, closed_loop=False,
                      confidence=0.9)
    nominal = simulate(mission, runs=30, seed=3, planner=planner, closed_loop=False)
    assert robust.success_rate >= 0.9
    assert nominal.success_rate < 0.6
    assert robust.mission_times.mean() > nominal.mission_times.mean()


def test_simulate_rejects_bad_options(tmp_path, capsys):
    """--confidence outside (0, 1) is a usage error: exit 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(["simulate", "t.csv", "--vehicles", "v.csv", "--out", str(tmp_path),
              "--confidence", "1.5"])
    assert exit_info.value.code == 2
