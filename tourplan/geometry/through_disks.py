"""The shortest route through disks in a fixed order: where a vehicle turns.

For a fixed order, the turning points are moved inside their disks to make the route as short
as possible: a convex problem (a sum of distances with each point constrained to a disk), solved
exactly as a second-order cone program (Clarabel, imported here only). Where a straight leg
crosses a disk the point lies on it (no turn: the target is served in passing).
"""

from __future__ import annotations

import logging

import clarabel
import numpy as np
from scipy import sparse

log = logging.getLogger("tourplan")

__all__ = ["shortest_through_disks"]


def shortest_through_disks(start: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                           end: np.ndarray | None = None) -> np.ndarray:
    """Turning points p_1..p_n, with |p_i - centres[i]| <= radii[i], minimising
    |start - p_1| + sum |p_i - p_(i+1)| (+ |p_n - end| when the end is fixed).

    A second-order cone program, solved by Clarabel's interior-point method. Where many
    placements are equally short (a straight leg across overlapping disks), an interior-point
    method lands in the middle of them, which keeps the passes well inside the disks.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.maximum(np.asarray(radii, dtype=float), 0.0)
    n = len(centres)
    if n == 0:
        return centres.copy()
    start = np.asarray(start, dtype=float)
    # Work relative to the start and in units of the route's extent, for a well-scaled problem.
    scale = max(float(np.abs(centres - start).max()), float(radii.max()), 1e-300)
    c = (centres - start) / scale
    r = radii / scale
    e = None if end is None else (np.asarray(end, dtype=float) - start) / scale
    legs = n + (e is not None)
    nvar = 2 * n + legs  # p (x, y per point), then one length per leg
    # One second-order cone (t, u) of three rows per leg (t its length, u = p_plus - p_minus
    # + const) and per disk (t = r_i, u = p_i - c_i), in the form s = b - A x.
    leg, point = np.arange(legs), np.arange(n)
    inner = np.arange(1, legs)  # legs that leave a turning point
    disk_rows = 3 * (legs + point)
    rows = np.concatenate([3 * leg, *(3 * point + 1 + axis for axis in (0, 1)),
                           *(3 * inner + 1 + axis for axis in (0, 1)),
                           *(disk_rows + 1 + axis for axis in (0, 1))])
    cols = np.concatenate([2 * n + leg, *(2 * point + axis for axis in (0, 1)),
                           *(2 * (inner - 1) + axis for axis in (0, 1)),
                           *(2 * point + axis for axis in (0, 1))])
    vals = np.concatenate([np.full(legs + 2 * n, -1.0), np.ones(2 * len(inner)),
                           np.full(2 * n, -1.0)])
    rhs = np.zeros(3 * (legs + n))
    rhs[disk_rows] = r
    rhs[disk_rows + 1] = -c[:, 0]
    rhs[disk_rows + 2] = -c[:, 1]
    if e is not None:
        rhs[3 * n + 1: 3 * n + 3] = e
    row = len(rhs)
    a_matrix = sparse.csc_matrix((vals, (rows, cols)), shape=(row, nvar))
    q = np.concatenate([np.zeros(2 * n), np.ones(legs)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sparse.csc_matrix((nvar, nvar)), q, a_matrix,
                                    rhs, [clarabel.SecondOrderConeT(3)] * (row // 3),
                                    settings)
    solution = solver.solve()
    if str(solution.status) not in ("Solved", "AlmostSolved"):
        log.warning("refinement: Clarabel status %s; keeping the disk centres", solution.status)
        return centres.copy()
    points = np.asarray(solution.x[: 2 * n]).reshape(n, 2)
    # Pull any point the solver left a rounding error outside its disk back onto it.
    offset = points - c
    norm = np.hypot(offset[:, 0], offset[:, 1])
    outside = norm > r
    points[outside] = c[outside] + offset[outside] * (r[outside] / norm[outside])[:, None]
    return start + scale * points
