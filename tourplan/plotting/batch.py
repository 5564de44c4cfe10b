"""The picture of a batch (summary.png): every finished mission's t_f, and the missions per
status, so that a study's outliers and failures are seen at a glance. No pyplot, no backend
chosen: it draws on the Axes it is given or on a new `matplotlib.figure.Figure`."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from ..batch.results import STATUSES, BatchRow

__all__ = ["plot_summary", "save_summary"]

_KIND_COLOURS = {"plan": "tab:blue", "simulate": "tab:orange"}
_STATUS_COLOURS = ["tab:green", "tab:red", "tab:purple", "tab:gray", "black"]


def plot_summary(rows: Iterable[BatchRow], ax: Sequence[Axes] | None = None) -> list[Axes]:
    """Two panels, on the two Axes of `ax` or on a new figure's: mission time of every
    finished mission (one bar each, or a histogram beyond 40), and the count of missions
    per status."""
    if ax is None:
        ax = Figure(figsize=(11, 4.5)).subplots(1, 2, gridspec_kw={"width_ratios": [3, 1]})
    left, right = ax
    rows = list(rows)
    done = [r for r in rows if r.ok and r.mission_time is not None
            and math.isfinite(r.mission_time)]
    if not done:
        left.text(0.5, 0.5, "no mission finished", ha="center", va="center",
                  transform=left.transAxes)
    elif len(done) <= 40:
        left.barh(range(len(done)), [r.mission_time for r in done],
                  color=[_KIND_COLOURS[r.kind] for r in done])
        left.set_yticks(range(len(done)), [r.name for r in done], fontsize=8)
        left.invert_yaxis()
        left.set_xlabel("mission time t_f [s] (simulations: mean over runs)")
        kinds = sorted({r.kind for r in done})
        left.legend(handles=[Rectangle((0, 0), 1, 1, color=_KIND_COLOURS[k]) for k in kinds],
                    labels=kinds, loc="lower right")
    else:
        left.hist([r.mission_time for r in done], bins=min(50, max(10, len(done) // 10)),
                  color="tab:blue")
        left.set_xlabel("mission time t_f [s]")
        left.set_ylabel("missions")
        left.yaxis.set_major_locator(MaxNLocator(integer=True))
    left.set_title(f"{len(done)} of {len(rows)} missions finished")
    bars = right.bar(STATUSES, [sum(r.status == s for r in rows) for s in STATUSES],
                     color=_STATUS_COLOURS)
    right.bar_label(bars)
    right.set_ylabel("missions")
    right.yaxis.set_major_locator(MaxNLocator(integer=True))
    right.tick_params(axis="x", labelrotation=45)
    right.set_title("status")
    return [left, right]


def save_summary(rows: Iterable[BatchRow], path: str | Path) -> None:
    """plot_summary into a PNG file."""
    figure = Figure(figsize=(11, 4.5))
    plot_summary(rows, figure.subplots(1, 2, gridspec_kw={"width_ratios": [3, 1]}))
    figure.tight_layout()
    figure.savefig(path, dpi=110)
