"""A simulation's files: the spec's simulation.json and estimates.csv, and the plots."""

from __future__ import annotations

import json

from tourplan.app.cli import main


def test_simulate_command_writes_the_spec_files(tmp_path, capsys):
    """tourplan simulate writes simulation.json (spec keys), estimates.csv and the plots."""
    (tmp_path / "t.csv").write_text(
        "id,x,y,k,info,sigma_pos,sigma_k,true_x,true_y,true_k\n"
        "a,100,20,10,2,3,1.5,102,18,9\nb,200,-30,12,3,,,,,\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1\n")
    out = tmp_path / "sim"
    code = main(["simulate", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(out), "--runs", "2", "--replan-iterations", "20", "--quiet"])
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
