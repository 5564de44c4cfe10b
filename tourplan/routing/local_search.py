"""Single-route search: 2-opt and Or-opt to a local optimum, and iterated local search
that kicks the route with a local double bridge and searches again (compiled with numba).

A route is a path over local indices 0..L-1 whose first and last entries stay put (start and
end; a closed tour's depot appears as two local nodes at distance 0). 2-opt and Or-opt moves
are looked up through K-nearest-neighbour lists, with a work stack of "dirty" nodes
(don't-look bits). The random numbers come from an explicit xorshift state, so a seed gives
one result. On a dense matrix, routes too long for a dense local matrix get dense numpy passes
instead; on `PointCosts` the compiled search computes each cost from the coordinates, its
neighbour lists come from a KD-tree, and a route of any length is searched in O(L) memory.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ..stop import Stop
from .point_costs import PointCosts
from .problem import NodePaths

__all__ = ["seed_state", "random_below", "route_search", "optimise_route", "improve_route"]

_MAX_COMPILED_ROUTE = 5000  # longer routes use the numpy fallback (a dense L x L local matrix)
_SEED_MIX = 0x9E3779B97F4A7C15
_NEIGHBOURS = 10
_KICK_WINDOW = 30
_KICK_BATCH = 1000  # kicks per compiled call (one `stop.grant`)
_STALL_BASE, _STALL_PER_NODE = 20_000, 500  # kicks without a shorter route


def seed_state(seed: int) -> np.ndarray:
    """The xorshift state for a seed (never 0, which xorshift cannot leave)."""
    return np.array([(_SEED_MIX ^ (seed * 0x2545F4914F6CDD1D)) % 2**64 or 1], dtype=np.uint64)


def _two_opt_pass(d: np.ndarray, path: np.ndarray) -> bool:
    """Apply the best 2-opt reversal of path[i..j] (ends fixed) in place; True if one helped."""
    k = len(path)
    if k < 4:
        return False
    i = np.arange(1, k - 2)[:, None]
    j = np.arange(2, k - 1)[None, :]
    valid = j > i
    ii, jj = np.broadcast_arrays(i, j)
    delta = (d[path[ii - 1], path[jj]] + d[path[ii], path[jj + 1]]
             - d[path[ii - 1], path[ii]] - d[path[jj], path[jj + 1]])
    delta = np.where(valid, delta, np.inf)
    flat = int(np.argmin(delta))
    if delta.flat[flat] >= -1e-9 * (1.0 + d[path[:-1], path[1:]].sum()):
        return False
    a, b = int(ii.flat[flat]), int(jj.flat[flat])
    path[a:b + 1] = path[a:b + 1][::-1].copy()
    return True


def _or_opt_pass(d: np.ndarray, path: np.ndarray) -> np.ndarray | None:
    """The best move of a run of 1-3 interior nodes (either way round) to another edge."""
    k = len(path)
    best_gain, best_path = 1e-9 * (1.0 + d[path[:-1], path[1:]].sum()), None
    for run in (1, 2, 3):
        for i in range(1, k - run):
            first, last = path[i], path[i + run - 1]
            before, after = path[i - 1], path[i + run]
            removal = d[before, first] + d[last, after] - d[before, after]
            rest = np.concatenate([path[:i], path[i + run:]])
            a, b = rest[:-1], rest[1:]
            forward = d[a, first] + d[last, b] - d[a, b]
            backward = d[a, last] + d[first, b] - d[a, b]
            insertion = np.minimum(forward, backward)
            insertion[i - 1] = np.inf  # putting it back where it was
            e = int(np.argmin(insertion))
            gain = removal - insertion[e]
            if gain > best_gain:
                segment = path[i:i + run] if forward[e] <= backward[e] else path[i:i + run][::-1]
                best_gain = gain
                best_path = np.concatenate([rest[:e + 1], segment, rest[e + 1:]])
    return best_path


def _optimise_route_numpy(paths: NodePaths, v: int, order: Sequence[int], *,
                         max_passes: int = 10_000) -> list[int]:
    """2-opt and Or-opt on one route by dense numpy passes: the fallback for routes too long
    for a dense local matrix in the compiled search."""
    path = paths.nodes(v, order)
    for _ in range(max_passes):
        if _two_opt_pass(paths.d, path):
            continue
        moved = _or_opt_pass(paths.d, path)
        if moved is None:
            break
        path = moved
    return [int(x) for x in path[1:-1]]



@njit(cache=True)
def _xorshift(state: np.ndarray) -> int:
    x = state[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    state[0] = x
    return int(x >> np.uint64(1))


@njit(cache=True)
def _reverse(path: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:
    while i < j:
        a, b = path[i], path[j]
        path[i], path[j] = b, a
        pos[b], pos[a] = i, j
        i += 1
        j -= 1


@njit(cache=True)
def _push(stack: np.ndarray, flags: np.ndarray, top: int, node: int) -> int:
    if not flags[node]:
        flags[node] = True
        stack[top] = node
        top += 1
    return top


@njit(cache=True)
def _move_segment(path: np.ndarray, pos: np.ndarray, i: int, s: int, e: int,
                  reverse: bool, buffer: np.ndarray) -> None:
    """Move path[i:i+s] between positions e and e+1 (e outside [i-1, i+s-1])."""
    for t in range(s):
        buffer[t] = path[i + s - 1 - t] if reverse else path[i + t]
    if e < i:
        for t in range(i - 1, e, -1):  # shift path[e+1 .. i-1] right by s
            path[t + s] = path[t]
            pos[path[t + s]] = t + s
        for t in range(s):
            path[e + 1 + t] = buffer[t]
            pos[buffer[t]] = e + 1 + t
    else:
        for t in range(i + s, e + 1):  # shift path[i+s .. e] left by s
            path[t - s] = path[t]
            pos[path[t - s]] = t - s
        for t in range(s):
            path[e - s + 1 + t] = buffer[t]
            pos[buffer[t]] = e - s + 1 + t


@njit(cache=True)
def _cost(costs: tuple, a: int, b: int) -> float:
    """Entry (a, b) of the route's costs (d, xy, off): the dense matrix d, or where d is
    empty, max(0, |xy_a - xy_b| - off_a - off_b) (an infinite offset: the virtual free end,
    at distance 0 from everything)."""
    d, xy, off = costs
    if d.shape[0] > 0:
        return d[a, b]
    if a == b:
        return 0.0
    dx, dy = xy[a, 0] - xy[b, 0], xy[a, 1] - xy[b, 1]
    gap = math.sqrt(dx * dx + dy * dy)
    return max(0.0, gap - off[a] - off[b])


@njit(cache=True)
def _local_search(costs: tuple, neigh: np.ndarray, path: np.ndarray, pos: np.ndarray,
                  stack: np.ndarray, flags: np.ndarray, top: int) -> None:
    """2-opt (both directions) and Or-opt (runs of 1-3, either way round) until no move
    on a dirty node shortens the path; a moved edge's ends become dirty again."""
    size = path.shape[0]
    width = neigh.shape[1]
    eps = 1e-10
    buffer = np.empty(3, dtype=np.int64)
    while top > 0:
        top -= 1
        a = stack[top]
        flags[a] = False
        i = pos[a]
        moved = False
        # 2-opt with a's successor edge: new edges (a, c) and (b, succ c).
        if i < size - 1:
            b = path[i + 1]
            dab = _cost(costs, a, b)
            for k in range(width):
                c = neigh[a, k]
                dac = _cost(costs, a, c)
                if dac >= dab - eps:
                    break
                j = pos[c]
                if j >= size - 1 or j == i or j == i + 1 or j + 1 == i:
                    continue
                cn = path[j + 1]
                if dac + _cost(costs, b, cn) - dab - _cost(costs, c, cn) < -eps:
                    if i < j:
                        _reverse(path, pos, i + 1, j)
                    else:
                        _reverse(path, pos, j + 1, i)
                    for x in (a, b, c, cn):
                        top = _push(stack, flags, top, x)
                    moved = True
                    break
        # 2-opt with a's predecessor edge: new edges (a, c) and (b, pred c).
        if not moved and i > 0:
            b = path[i - 1]
            dab = _cost(costs, a, b)
            for k in range(width):
                c = neigh[a, k]
                dac = _cost(costs, a, c)
                if dac >= dab - eps:
                    break
                j = pos[c]
                if j <= 0 or j == i or j == i - 1 or j - 1 == i:
                    continue
                cp = path[j - 1]
                if dac + _cost(costs, b, cp) - dab - _cost(costs, c, cp) < -eps:
                    if j > i:
                        _reverse(path, pos, i, j - 1)
                    else:
                        _reverse(path, pos, j, i - 1)
                    for x in (a, b, c, cp):
                        top = _push(stack, flags, top, x)
                    moved = True
                    break
        # Or-opt: the run path[i : i+s] moved (maybe reversed) onto an edge near its ends.
        if not moved and 0 < i:
            for s in range(1, 4):
                if i + s > size - 1:
                    break
                first, last = path[i], path[i + s - 1]
                prev, nxt = path[i - 1], path[i + s]
                removal = (_cost(costs, prev, first) + _cost(costs, last, nxt)
                           - _cost(costs, prev, nxt))
                if removal <= eps:
                    continue
                best, best_e, best_rev = eps, -1, False
                for side in range(2):
                    end = first if side == 0 else last
                    for k in range(width):
                        c = neigh[end, k]
                        if _cost(costs, end, c) >= removal:
                            break
                        j = pos[c]
                        if i <= j <= i + s - 1:
                            continue
                        for e in (j - 1, j):  # edges (path[e], path[e+1]) at c
                            if e < 0 or e >= size - 1 or (i - 1 <= e <= i + s - 1):
                                continue
                            u, v = path[e], path[e + 1]
                            base = _cost(costs, u, v)
                            forward = _cost(costs, u, first) + _cost(costs, last, v) - base
                            backward = _cost(costs, u, last) + _cost(costs, first, v) - base
                            if removal - forward > best:
                                best, best_e, best_rev = removal - forward, e, False
                            if removal - backward > best:
                                best, best_e, best_rev = removal - backward, e, True
                if best_e >= 0:
                    u, v = path[best_e], path[best_e + 1]
                    _move_segment(path, pos, i, s, best_e, best_rev, buffer)
                    for x in (prev, nxt, first, last, u, v):
                        top = _push(stack, flags, top, x)
                    moved = True
                    break
        if moved:
            top = _push(stack, flags, top, a)


@njit(cache=True)
def _path_length(costs: tuple, path: np.ndarray) -> float:
    total = 0.0
    for t in range(path.shape[0] - 1):
        total += _cost(costs, path[t], path[t + 1])
    return total




@njit(cache=True)
def _double_bridge(path: np.ndarray, pos: np.ndarray, state: np.ndarray, window: int,
                   segment: np.ndarray) -> tuple[int, int, int]:
    """The kick: cut after p1 < p2 < p3 (p3 at most `window` past p1 and before the fixed
    last entry) and swap the two runs between, A B C D -> A C B D, keeping `pos` the
    inverse of `path`. Returns the cuts, or (-1, -1, -1) where the window is too short."""
    size = path.shape[0]
    p1 = _xorshift(state) % (size - 4)
    span = min(size - 2 - p1, window)
    if span < 2:
        return -1, -1, -1
    p2 = p1 + 1 + _xorshift(state) % (span - 1)
    p3 = p2 + 1 + _xorshift(state) % (p1 + span - p2)
    count = 0
    for t in range(p2 + 1, p3 + 1):
        segment[count] = path[t]
        count += 1
    for t in range(p1 + 1, p2 + 1):
        segment[count] = path[t]
        count += 1
    for t in range(count):
        path[p1 + 1 + t] = segment[t]
        pos[segment[t]] = p1 + 1 + t
    return p1, p2, p3


@njit(cache=True)
def _iterated_local_search(costs: tuple, neigh: np.ndarray, path: np.ndarray,
                           kicks: int, stall_limit: int, state: np.ndarray) -> tuple[float, int]:
    """Local search, then `kicks` rounds of: a double bridge, local search from the dirty
    ends, keep the result unless it is longer. Stops early after `stall_limit` rounds
    without a strict improvement. Returns (length, rounds)."""
    size = path.shape[0]
    pos = np.empty(size, dtype=np.int64)
    for t in range(size):
        pos[path[t]] = t
    stack = np.empty(size, dtype=np.int64)
    flags = np.zeros(size, dtype=np.bool_)
    top = 0
    for t in range(size):
        top = _push(stack, flags, top, path[t])
    _local_search(costs, neigh, path, pos, stack, flags, top)
    current = _path_length(costs, path)
    if size < 8:
        return current, 0
    backup = path.copy()
    segment = np.empty(size, dtype=np.int64)
    stall = 0
    rounds = 0
    while rounds < kicks:
        rounds += 1
        backup[:] = path
        p1, p2, p3 = _double_bridge(path, pos, state, _KICK_WINDOW, segment)
        if p1 < 0:
            continue
        top = 0
        for t in (p1, p1 + 1, p2, p2 + 1, p3, p3 + 1, p1 + p3 - p2, p1 + p3 - p2 + 1):
            top = _push(stack, flags, top, path[t])
        _local_search(costs, neigh, path, pos, stack, flags, top)
        length = _path_length(costs, path)
        if length < current - 1e-9 * (1.0 + current):
            current = length
            stall = 0
        else:
            stall += 1
            if length <= current:
                current = length
            else:
                path[:] = backup
                for t in range(size):
                    pos[path[t]] = t
            if stall >= stall_limit:
                break
    return current, rounds


@njit(cache=True)
def random_below(state: np.ndarray, n: int) -> int:
    """A random integer in [0, n) from the xorshift state (0 when n < 1); compiled, so that
    compiled searches draw from it too."""
    return _xorshift(state) % max(1, n)


def route_search(paths: NodePaths, v: int, order: Sequence[int], *, kicks: int, stall: int,
                 state: np.ndarray) -> list[int]:
    """Vehicle v's route re-ordered by iterated local search of `kicks` rounds, stopping after
    `stall` without improvement (its start and end stay put)."""
    nodes = paths.nodes(v, order)
    if len(nodes) <= 3:
        return list(order)
    width = min(_NEIGHBOURS, len(nodes) - 1)
    if isinstance(paths.d, PointCosts):  # costs from coordinates: any length, nothing L x L
        costs = (np.zeros((0, 0)), paths.d.points[nodes], paths.d.offsets[nodes])
        neigh = paths.d.neighbours(nodes, width)
    elif len(nodes) > _MAX_COMPILED_ROUTE:
        return _optimise_route_numpy(paths, v, order)
    else:
        d = paths.d[np.ix_(nodes, nodes)]
        masked = d + np.diag(np.full(len(nodes), np.inf))
        neigh = np.argsort(masked, axis=1, kind="stable")[:, :width].astype(np.int64)
        costs = (d, np.zeros((0, 2)), np.zeros(0))
    path = np.arange(len(nodes), dtype=np.int64)
    _iterated_local_search(costs, neigh, path, kicks, stall, state)
    return [int(x) for x in nodes[path[1:-1]]]


def optimise_route(paths: NodePaths, v: int, order: Sequence[int]) -> list[int]:
    """2-opt and Or-opt on one route until neither shortens it (start and end stay put)."""
    return route_search(paths, v, order, kicks=0, stall=1, state=seed_state(0))


def improve_route(paths: NodePaths, v: int, order: Sequence[int], *, stop: Stop,
                  state: np.ndarray) -> tuple[list[int], int]:
    """Iterated local search on vehicle v's route alone, for as long as `stop` grants kicks
    (one iteration = one kick: a double bridge and the local search that follows), asked
    for in compiled batches of up to 1,000; ends early after 20,000 + 500 per node kicks
    without a shorter route. Returns the route and the kicks run."""
    order = list(order)
    stall = _STALL_BASE + _STALL_PER_NODE * (len(order) + 2)
    best, idle, kicks = paths.time(v, order), 0, 0
    while idle < stall:
        batch = stop.grant(_KICK_BATCH)
        if batch == 0:
            break
        candidate = route_search(paths, v, order, kicks=batch, stall=batch, state=state)
        kicks += batch
        value = paths.time(v, candidate)
        if value < best * (1 - 1e-12):
            order, best, idle = candidate, value, 0
        else:
            order, idle = candidate, idle + batch  # equal length: a plateau move
    return order, kicks
