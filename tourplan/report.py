"""Plain-text tables for the terminal (readable in a pipe and a log as well as on a screen)."""

from __future__ import annotations

from collections.abc import Sequence

from .verify import Verification

__all__ = ["table", "verification_table"]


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
