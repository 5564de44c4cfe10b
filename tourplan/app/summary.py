"""Plain-text tables for the terminal (readable in a pipe and a log as well as on a screen)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..tours import Plan
    from ..verification import Verification

__all__ = ["table", "verification_table", "plan_summary"]


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """Columns padded to their widest cell; numbers right-aligned."""
    cells = [[str(c) for c in header]] + [[_cell(c) for c in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(header))]
    numeric = [all(isinstance(row[i], (int, float)) for row in rows) for i in range(len(header))]
    lines = []
    for j, row in enumerate(cells):
        parts = [c.rjust(w) if numeric[i] and j else c.ljust(w)
                 for i, (c, w) in enumerate(zip(row, widths, strict=True))]
        lines.append("  ".join(parts).rstrip())
        if j == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _cell(value: object) -> str:
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def verification_table(result: Verification) -> str:
    """Per target: required, collected, ratio, satisfied; then t_f."""
    rows = [(tid, float(req), float(col), float(col / req), bool(sat))
            for tid, req, col, sat in zip(result.target_ids, result.required, result.collected,
                                          result.satisfied, strict=True)]
    body = table(("target", "required", "collected", "ratio", "satisfied"), rows)
    unsatisfied = int((~result.satisfied).sum())
    summary = (f"mission time t_f = {result.mission_time:.6g} s; "
               f"{len(rows) - unsatisfied}/{len(rows)} targets satisfied")
    return f"{body}\n{summary}"


def plan_summary(plan: Plan) -> str:
    """t_f, each vehicle's length, time and targets, the clusters, the worst target's margin."""
    result = plan.verification
    tours = {t.vehicle_id: t for t in plan.tours}
    rows = [(vid, float(length), float(t), len(tours[vid].target_ids) if vid in tours else 0)
            for vid, length, t in zip(result.vehicle_ids, result.path_lengths, result.path_times,
                                      strict=True)]
    body = table(("vehicle", "length m", "time s", "targets"), rows)
    clusters = list(plan.clusters)
    multi = sum(1 for c in set(clusters) if clusters.count(c) > 1)
    worst = int(result.ratios.argmin())
    bound = ("" if plan.gap_bound is None else
             f" (lower bound {plan.lower_bound:.6g} s, within {100 * plan.gap_bound:.3g} %)")
    lines = [
        f"mission time t_f = {result.mission_time:.6g} s{bound}  ({plan.mission.sensor}, "
        f"{len(result.target_ids)} targets, {len(result.vehicle_ids)} vehicles)",
        body,
        f"clusters: {multi} with several targets, "
        f"{sum(1 for c in set(clusters) if clusters.count(c) == 1)} isolated targets",
        f"worst margin: target {result.target_ids[worst]} collects "
        f"{result.ratios[worst]:.6g} x its requirement; "
        f"{int(result.satisfied.sum())}/{len(result.target_ids)} satisfied",
    ]
    return "\n".join(lines)
