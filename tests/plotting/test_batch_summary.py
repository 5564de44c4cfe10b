"""The batch's summary picture: mission times and missions per status, in whole counts."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from tourplan.batch import BatchRow
from tourplan.plotting.batch import plot_summary, save_summary

ROWS = [BatchRow("a", "ok", 10.0), BatchRow("b", "ok", 12.5, kind="simulate"),
        BatchRow("c", "input_error", error="t.csv, line 2: ..."), BatchRow("d", "lost")]


def test_summary_draws_one_bar_per_finished_mission_and_counts_statuses():
    """Left: a bar per finished mission; right: the missions per status, with integer ticks."""
    left, right = plot_summary(ROWS, Figure().subplots(1, 2))
    assert len(left.patches) == 2
    assert [int(p.get_height()) for p in right.patches] == [2, 1, 0, 0, 1]
    ticks = right.yaxis.get_major_locator().tick_values(*right.get_ylim())
    assert np.array_equal(ticks, np.round(ticks))


def test_summary_png_is_written(tmp_path):
    """save_summary writes a PNG."""
    save_summary(ROWS, tmp_path / "summary.png")
    assert (tmp_path / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
