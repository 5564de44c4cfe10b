"""`tourplan baseline` end to end, through main(argv) in a temporary folder."""

from __future__ import annotations

import json

import pytest

from tourplan.app.cli import main


def test_cli_baseline_writes_the_spec_files_and_they_verify(tmp_path, capsys):
    """`tourplan baseline --cold` writes the spec's outputs; `verify` accepts the waypoints."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,2,2,0.5\nb,20,-3,3,1\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1.5\n")
    out = tmp_path / "out"
    code = main(["baseline", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(out), "--cold", "--nodes", "20", "--starts", "1", "--no-refine",
                 "--no-picture"])
    assert code == 0
    assert {p.name for p in out.iterdir()} == {"waypoints.csv", "plan.json", "plan.geojson"}
    written = json.loads((out / "plan.json").read_text())
    assert written["solver"]["verified"] is True and written["solver"]["name"] == "baseline"
    capsys.readouterr()
    assert main(["verify", str(tmp_path / "t.csv"), str(out / "waypoints.csv"), "--vehicles",
                 str(tmp_path / "v.csv"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mission_time"] == pytest.approx(
        written["mission_time"], rel=1e-12)


def test_cli_bad_grid_is_exit_2(tmp_path, capsys):
    """--nodes below 4 is bad input: exit 2, one line."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,2,2,0.5\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1.5\n")
    code = main(["baseline", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(tmp_path / "o"), "--cold", "--nodes", "2"])
    assert code == 2 and capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "o").exists()
