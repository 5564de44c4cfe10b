"""Closed-loop simulation: truth-based verification, reproducibility, confidence, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan import Mission, Target, Vehicle, verify
from tourplan.cli import main
from tourplan.simulate import default_planner, simulate, simulate_run, true_mission

PLANNER = default_planner(iterations=30)


def _mission(sigma_pos: float = 3.0, sigma_k: float = 1.5) -> Mission:
    return Mission((Target("a", 100.0, 20.0, k=10.0, info=2.0, sigma_pos=sigma_pos,
                           sigma_k=sigma_k),
                    Target("b", 200.0, -30.0, k=12.0, info=3.0, p0=1.0, sigma_pos=sigma_pos,
                           sigma_k=sigma_k, q_k=0.01)),
                   (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0),))


def test_closed_loop_satisfies_the_true_targets_as_verify_says():
    """The closed loop ends with every TRUE target satisfied; its numbers are verify's on the
    flown polyline about the true targets, and the flown time is t_f."""
    mission = _mission()
    run = simulate_run(mission, rng=np.random.default_rng(1), planner=PLANNER)
    again = verify(true_mission(mission, run.truth), run.paths)
    assert run.ok
    assert_allclose(run.verification.collected, again.collected, rtol=1e-12)
    assert run.mission_time == pytest.approx(again.mission_time)
    assert (np.abs(run.estimate - run.truth)[:, 1:] < 4 * np.sqrt(run.variance[:, 1:])).all()


def test_same_seed_same_simulation():
    """A seed fixes truth, noise, plans and so every path and estimate."""
    first = simulate(_mission(), runs=2, seed=7, planner=PLANNER)
    second = simulate(_mission(), runs=2, seed=7, planner=PLANNER)
    for a, b in zip(first.runs, second.runs, strict=True):
        assert_allclose(a.paths["v"], b.paths["v"], rtol=0, atol=0)
        assert_allclose(a.history_mean, b.history_mean, rtol=0, atol=0)
    assert not np.allclose(first.runs[0].truth, first.runs[1].truth)


def test_confidence_holds_in_open_loop_monte_carlo():
    """Flying the plan made at confidence 0.9 without feedback satisfies the true targets in
    >= 90 % of 30 fixed seeds; the nominal plan does in far fewer; it costs t_f."""
    mission = _mission(sigma_pos=1.0, sigma_k=1.0)
    robust = simulate(mission, runs=30, seed=3, planner=PLANNER, closed_loop=False,
                      confidence=0.9)
    nominal = simulate(mission, runs=30, seed=3, planner=PLANNER, closed_loop=False)
    assert robust.success_rate >= 0.9
    assert nominal.success_rate < 0.6
    assert robust.mission_times.mean() > nominal.mission_times.mean()


def test_simulate_command_writes_the_spec_files(tmp_path, capsys):
    """tourplan simulate writes simulation.json (spec keys), estimates.csv and the plots."""
    (tmp_path / "t.csv").write_text(
        "id,x,y,k,info,sigma_pos,sigma_k,true_x,true_y,true_k\n"
        "a,100,20,10,2,3,1.5,102,18,9\nb,200,-30,12,3,,,,,\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1\n")
    out = tmp_path / "sim"
    code = main(["simulate", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(out), "--runs", "2", "--iterations", "20", "--quiet"])
    assert code == 0 and capsys.readouterr().out == ""
    result = json.loads((out / "simulation.json").read_text())
    assert result["runs"] == 2 and 0.0 <= result["success_rate"] <= 1.0
    assert set(result["mission_time"]) >= {"mean", "p95"}
    row = result["targets"][0]
    assert set(row) >= {"id", "k_true", "k_est", "k_var", "x_true", "y_true", "x_est", "y_est",
                        "pos_var", "collected", "required", "satisfied"}
    assert (row["x_true"], row["y_true"], row["k_true"]) == (102.0, 18.0, 9.0)
    header = (out / "estimates.csv").read_text().splitlines()[0]
    assert header == "run,vehicle,target,t,quantity,estimate,variance"
    for name in ("estimates.png", "paths.png", "mission_times.png"):
        assert (out / name).stat().st_size > 0


def test_simulate_rejects_bad_options(tmp_path, capsys):
    """--confidence outside (0, 1) is a usage error: exit 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(["simulate", "t.csv", "--vehicles", "v.csv", "--out", str(tmp_path),
              "--confidence", "1.5"])
    assert exit_info.value.code == 2
