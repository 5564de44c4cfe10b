"""A mission too large for the machine's memory is refused before any work (exit 3), with
what would help, instead of dying of MemoryError minutes into the run."""

from __future__ import annotations

import pytest

from tourplan import Mission, Target, Vehicle
from tourplan.app.cli import EXIT_INFEASIBLE, main
from tourplan.errors import InfeasibleError
from tourplan.planner import memory, pipeline, plan


def _mission(n: int) -> Mission:
    return Mission(tuple(Target(f"t{i}", 10.0 * i, 0.0, k=2.0, info=1.0) for i in range(n)),
                   (Vehicle("v", 0.0, 0.0, 1.0, 1.0),))


def test_the_estimate_grows_with_the_mission_and_is_dense_only_when_small():
    """Dense cost matrices below SPARSE_ABOVE targets (quadratic), linear above."""
    small, dense_top = memory.estimated_bytes(_mission(100)), memory.estimated_bytes(
        _mission(memory.SPARSE_ABOVE))
    sparse = [memory.estimated_bytes(_mission(n)) for n in (memory.SPARSE_ABOVE + 1, 20_000,
                                                             40_000)]
    assert small < dense_top and sparse[0] < dense_top
    assert sparse[2] - sparse[1] == 20_000 * memory.BYTES_PER_TARGET  # linear there
    assert memory.available_bytes() is None or memory.available_bytes() > 0


def test_a_mission_that_cannot_fit_is_refused_before_any_work(monkeypatch):
    monkeypatch.setattr(memory, "available_bytes", lambda: 64 * 2**20)

    def no_work():
        raise AssertionError("the planner started working")

    monkeypatch.setattr(pipeline, "load_kernels", no_work)
    with pytest.raises(InfeasibleError, match=r"would need about .* GiB .* split the area"):
        plan(_mission(50), iterations=2)


def test_the_command_line_says_so_in_one_line_and_exits_3(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(memory, "available_bytes", lambda: 64 * 2**20)
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,0,2,1\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,1,1\n")
    code = main(["plan", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(tmp_path / "out"), "--iterations", "2", "-q"])
    err = capsys.readouterr().err
    assert code == EXIT_INFEASIBLE and err.count("\n") == 1 and "GiB" in err
    assert not (tmp_path / "out").exists()
