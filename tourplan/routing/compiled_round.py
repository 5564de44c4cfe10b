"""One ruin-and-recreate round on a dense matrix, compiled with numba.

The same step as `ruin_recreate._RuinRecreate.round` (remove a visit and its nearest
neighbours, re-insert each where it least raises the makespan, 2-opt/Or-opt on the changed
routes), on routes held as rows of one array. In Python the step spent most of its time on
the overhead of small numpy calls (on kroA200 with 3 vehicles: about 1.4 ms a round, 46 % of it
in cheapest insertion); compiled it costs tens of microseconds, so a time limit buys many more
rounds. Costs from coordinates (`PointCosts`) keep the Python step, whose route searches use
KD-tree neighbour lists instead of the dense local matrix built here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .local_search import _NEIGHBOURS, _iterated_local_search, random_below

__all__ = ["compiled_round"]


@njit(cache=True)
def _route_seconds(d: np.ndarray, service: np.ndarray, speed: float, path: np.ndarray) -> float:
    """The time of one node path (start, visits, end): its legs and the visits' service."""
    metres = 0.0
    for t in range(path.shape[0] - 1):
        metres += d[path[t], path[t + 1]]
    for t in range(1, path.shape[0] - 1):
        metres += service[path[t]]
    return metres / speed


@njit(cache=True)
def _insert(d: np.ndarray, service: np.ndarray, speeds: np.ndarray, paths: np.ndarray,
            sizes: np.ndarray, times: np.ndarray, node: int) -> int:
    """Cheapest insertion for the makespan (as `insertion.insert_cheapest`: the least
    (max(route time after, makespan), time added), ties to the first vehicle and edge)."""
    makespan = times.max()
    best_v, best_e = -1, -1
    best_score, best_added = np.inf, np.inf
    for v in range(paths.shape[0]):
        extra_min, e_min = np.inf, -1
        for e in range(sizes[v] - 1):
            a, b = paths[v, e], paths[v, e + 1]
            extra = d[a, node] + d[node, b] - d[a, b] + service[node]
            if extra < extra_min:
                extra_min, e_min = extra, e
        added = extra_min / speeds[v]
        score = max(times[v] + added, makespan)
        if score < best_score or (score == best_score and added < best_added):
            best_score, best_added, best_v, best_e = score, added, v, e_min
    size = sizes[best_v]
    for t in range(size, best_e + 1, -1):
        paths[best_v, t] = paths[best_v, t - 1]
    paths[best_v, best_e + 1] = node
    sizes[best_v] = size + 1
    times[best_v] += best_added
    return best_v


@njit(cache=True)
def _search_route(d: np.ndarray, path: np.ndarray, state: np.ndarray) -> None:
    """2-opt and Or-opt on one node path in place (its ends stay), on its local matrix and
    nearest-neighbour lists, as `local_search.route_search(kicks=0)` builds them."""
    size = path.shape[0]
    if size <= 3:
        return
    local = np.empty((size, size))
    for i in range(size):
        for j in range(size):
            local[i, j] = d[path[i], path[j]]
    width = min(_NEIGHBOURS, size - 1)
    neigh = np.empty((size, width), dtype=np.int64)
    nearest = np.empty(width)
    for i in range(size):  # the `width` nearest, ties to the lower index (a stable sort's)
        found = 0
        for j in range(size):
            if j == i or (found == width and local[i, j] >= nearest[width - 1]):
                continue
            k = min(found, width - 1)
            while k > 0 and nearest[k - 1] > local[i, j]:
                nearest[k], neigh[i, k] = nearest[k - 1], neigh[i, k - 1]
                k -= 1
            nearest[k], neigh[i, k] = local[i, j], j
            found = min(found + 1, width)
    order = np.arange(size)
    _iterated_local_search((local, np.zeros((0, 2)), np.zeros(0)), neigh, order, 0, 1, state)
    nodes = path.copy()
    for t in range(size):
        path[t] = nodes[order[t]]


@njit(cache=True)
def compiled_round(d: np.ndarray, service: np.ndarray, speeds: np.ndarray,
                   paths: np.ndarray, sizes: np.ndarray, times: np.ndarray,
                   visits: np.ndarray, near: np.ndarray, row_of: np.ndarray,
                   state: np.ndarray) -> None:
    """One round on the solution (paths[v, :sizes[v]] the node path of vehicle v, times its
    route times), changed in place: the caller keeps a copy to go back to. `near[row_of[x]]`:
    visit x and its nearest visits, nearest first."""
    n = visits.shape[0]
    longest = np.argmax(times)
    if sizes[longest] > 2 and random_below(state, 2) == 0:
        seed = paths[longest, 1 + random_below(state, sizes[longest] - 2)]
    else:
        seed = visits[random_below(state, n)]
    count = 1 + random_below(state, max(2, min(n // 8, 12)))
    removed = near[row_of[seed], :count].copy()
    gone = np.zeros(d.shape[0], dtype=np.bool_)
    gone[removed] = True
    touched = np.zeros(paths.shape[0], dtype=np.bool_)
    for v in range(paths.shape[0]):
        kept = 1
        for t in range(1, sizes[v] - 1):
            if not gone[paths[v, t]]:
                paths[v, kept] = paths[v, t]
                kept += 1
        if kept != sizes[v] - 1:
            paths[v, kept] = paths[v, sizes[v] - 1]
            sizes[v] = kept + 1
            times[v] = _route_seconds(d, service, speeds[v], paths[v, :sizes[v]])
            touched[v] = True
    for t in range(count - 1, 0, -1):  # random insertion order
        j = random_below(state, t + 1)
        removed[t], removed[j] = removed[j], removed[t]
    for node in removed:
        touched[_insert(d, service, speeds, paths, sizes, times, node)] = True
    for v in range(paths.shape[0]):
        if touched[v]:
            _search_route(d, paths[v, :sizes[v]], state)
            times[v] = _route_seconds(d, service, speeds[v], paths[v, :sizes[v]])
