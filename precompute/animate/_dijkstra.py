"""Shortest paths on the animation graph (numba): pose-to-pose paths and path tables.

- :func:`shortest_path`: the lowest-smoothness-cost path between two given nodes
  (keyframing by pose).
- :func:`distances`: Dijkstra distances from a set of nodes (or, on the
  transposed graph, into a set), for tests against ``scipy.sparse.csgraph`` and
  for the look-ahead of the frame constraint.
- :class:`PathTables`: for every node ``s`` the ``N`` cheapest paths forward from
  it (``F(s)``) and backward into it (``B(s)``), the material of hill climbing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from vsprite.errors import VspriteError


# ------------------------------------------------------------------------------ heap

@njit(cache=True, inline="always")
def _push(hk, hn, hp, hh, hc, size, key, node, parent, hops, pure):
    i = size
    hk[i] = key
    hn[i] = node
    hp[i] = parent
    hh[i] = hops
    hc[i] = pure
    while i > 0:
        up = (i - 1) // 2
        # Ties break on the node id, so the order never depends on push order.
        if hk[up] < hk[i] or (hk[up] == hk[i] and hn[up] <= hn[i]):
            break
        hk[up], hk[i] = hk[i], hk[up]
        hn[up], hn[i] = hn[i], hn[up]
        hp[up], hp[i] = hp[i], hp[up]
        hh[up], hh[i] = hh[i], hh[up]
        hc[up], hc[i] = hc[i], hc[up]
        i = up
    return size + 1


@njit(cache=True, inline="always")
def _pop(hk, hn, hp, hh, hc, size):
    """Remove the top entry (read it before calling); return the new size."""
    size -= 1
    hk[0] = hk[size]
    hn[0] = hn[size]
    hp[0] = hp[size]
    hh[0] = hh[size]
    hc[0] = hc[size]
    i = 0
    while True:
        a = 2 * i + 1
        if a >= size:
            break
        b = a + 1
        m = a
        if b < size and (hk[b] < hk[a] or (hk[b] == hk[a] and hn[b] < hn[a])):
            m = b
        if hk[i] < hk[m] or (hk[i] == hk[m] and hn[i] <= hn[m]):
            break
        hk[m], hk[i] = hk[i], hk[m]
        hn[m], hn[i] = hn[i], hn[m]
        hp[m], hp[i] = hp[i], hp[m]
        hh[m], hh[i] = hh[i], hh[m]
        hc[m], hc[i] = hc[i], hc[m]
        i = m
    return size


# ------------------------------------------------------------------------- kernels

@njit(cache=True)
def _sssp(offsets, target, weight, sources, goal):
    """Dijkstra from ``sources`` (distance 0); stop once ``goal`` (>= 0) is settled.

    Returns ``(dist, pred)``: distance of every node (inf if unreached or not yet
    settled when stopping early) and its predecessor on a shortest path (-1).
    """
    v = offsets.shape[0] - 1
    e = target.shape[0]
    dist = np.full(v, np.inf)
    pred = np.full(v, -1, np.int64)
    done = np.zeros(v, np.bool_)
    cap = e + sources.shape[0] + 1
    hk = np.empty(cap)
    hn = np.empty(cap, np.int64)
    hp = np.empty(cap, np.int64)
    hh = np.empty(cap, np.int64)
    hc = np.empty(cap)
    size = 0
    for s in sources:
        if dist[s] > 0.0:
            dist[s] = 0.0
            size = _push(hk, hn, hp, hh, hc, size, 0.0, s, -1, 0, 0.0)
    while size > 0:
        key = hk[0]
        node = hn[0]
        parent = hp[0]
        size = _pop(hk, hn, hp, hh, hc, size)
        if done[node]:
            continue
        done[node] = True
        dist[node] = key
        pred[node] = parent
        if node == goal:
            break
        for k in range(offsets[node], offsets[node + 1]):
            j = target[k]
            nk = key + weight[k]
            if not done[j] and nk < dist[j]:
                dist[j] = nk
                size = _push(hk, hn, hp, hh, hc, size, nk, j, node, 0, 0.0)
    for i in range(v):
        if not done[i]:
            dist[i] = np.inf
    return dist, pred


@njit(cache=True)
def _tables(offsets, target, weight, cost, size, nodes, costs, parents, hops):
    """Rows of the ``size`` nearest nodes of every source under ``weight``.

    Row ``s``: ``nodes[s, k]`` in order of settling (``nodes[s, 0] = s``),
    ``costs`` the sum of ``cost`` along the tree path, ``parents`` the row position
    of the previous node (-1 at the source), ``hops`` its edge count; unfilled
    entries have node -1.
    """
    v = offsets.shape[0] - 1
    best = np.full(v, np.inf)
    done = np.zeros(v, np.bool_)
    touched = np.empty(v, np.int64)
    max_deg = 1
    for i in range(v):
        max_deg = max(max_deg, offsets[i + 1] - offsets[i])
    cap = size * max_deg + 2
    hk = np.empty(cap)
    hn = np.empty(cap, np.int64)
    hp = np.empty(cap, np.int64)
    hh = np.empty(cap, np.int64)
    hc = np.empty(cap)
    for s in range(v):
        n_touched = 0
        heap = _push(hk, hn, hp, hh, hc, 0, 0.0, s, -1, 0, 0.0)
        best[s] = 0.0
        touched[n_touched] = s
        n_touched += 1
        filled = 0
        while heap > 0 and filled < size:
            key = hk[0]
            node = hn[0]
            parent = hp[0]
            h = hh[0]
            pure = hc[0]
            heap = _pop(hk, hn, hp, hh, hc, heap)
            if done[node]:
                continue
            done[node] = True
            nodes[s, filled] = node
            costs[s, filled] = pure
            parents[s, filled] = parent
            hops[s, filled] = h
            here = filled
            filled += 1
            if filled == size:
                break
            for k in range(offsets[node], offsets[node + 1]):
                j = target[k]
                nk = key + weight[k]
                if not done[j] and nk < best[j]:
                    if best[j] == np.inf:
                        touched[n_touched] = j
                        n_touched += 1
                    best[j] = nk
                    heap = _push(hk, hn, hp, hh, hc, heap, nk, j, here, h + 1, pure + cost[k])
        for k in range(filled, size):
            nodes[s, k] = -1
            costs[s, k] = np.inf
            parents[s, k] = -1
            hops[s, k] = 0
        for k in range(n_touched):
            best[touched[k]] = np.inf
            done[touched[k]] = False


# --------------------------------------------------------------------------- public

def distances(graph, sources, weights=None, reverse: bool = False) -> np.ndarray:
    """Dijkstra distances from ``sources`` (``reverse``: into them) on ``graph``.

    Parameters
    ----------
    graph : AnimGraph
    sources : int or array_like of int
        Start nodes (all at distance 0).
    weights : ndarray (E,), optional
        Edge weights (default: the smoothness cost ``graph.cost``).
    reverse : bool
        Distances *to* the sources along edges (Dijkstra on the transposed graph).

    Returns
    -------
    ndarray (V,)
        ``inf`` for nodes that cannot be reached.
    """
    w = np.asarray(graph.cost if weights is None else weights, dtype=np.float64)
    src = np.atleast_1d(np.asarray(sources, dtype=np.int64))
    if reverse:
        offsets, source, edge = graph.transpose()
        dist, _ = _sssp(offsets, source.astype(np.int64), w[edge], src, -1)
    else:
        dist, _ = _sssp(graph.offsets, graph.target.astype(np.int64), w, src, -1)
    return dist


def shortest_path(graph, source: int, goal: int, weights=None) -> tuple[np.ndarray, float]:
    """The lowest-cost path from node ``source`` to node ``goal`` (pose to pose).

    Returns
    -------
    (path, cost)
        ``path`` holds the nodes from ``source`` to ``goal`` inclusive; ``cost`` is
        the sum of the smoothness costs of its edges.

    Raises
    ------
    VspriteError
        If ``goal`` cannot be reached from ``source``.
    """
    w = np.asarray(graph.cost if weights is None else weights, dtype=np.float64)
    dist, pred = _sssp(graph.offsets, graph.target.astype(np.int64), w,
                       np.array([source], np.int64), int(goal))
    if not np.isfinite(dist[goal]):
        raise VspriteError(f"no path from node {source} to node {goal} in the graph")
    path = [int(goal)]
    while path[-1] != source:
        path.append(int(pred[path[-1]]))
    path = np.array(path[::-1], dtype=np.int64)
    return path, float(dist[goal])


@dataclass
class PathTables:
    """The ``N`` cheapest paths forward from (``F``) and backward into (``B``) every node.

    ``fwd_nodes[s]`` lists nodes ``t`` reachable from ``s`` cheaply, with
    ``fwd_cost[s, k]`` the smoothness cost of the path ``s -> t``,
    ``fwd_parent[s, k]`` the row position of ``t``'s predecessor on it and
    ``fwd_hops`` its length. ``bwd_*`` are the same for paths ``t -> s``, read on
    the transposed graph (the "parent" of ``t`` is its successor toward ``s``).
    Paths are cheapest under ``cost + hop_cost`` per edge (plus ``extra``), so that
    among the many free original successors the nearer ones come first.
    """

    fwd_nodes: np.ndarray
    fwd_cost: np.ndarray
    fwd_parent: np.ndarray
    fwd_hops: np.ndarray
    bwd_nodes: np.ndarray
    bwd_cost: np.ndarray
    bwd_parent: np.ndarray
    bwd_hops: np.ndarray

    @property
    def size(self) -> int:
        return int(self.fwd_nodes.shape[1])

    def forward_path(self, s: int, k: int) -> np.ndarray:
        """Nodes of the ``k``-th forward path of ``s``: ``s ... fwd_nodes[s, k]``."""
        out = []
        while k >= 0:
            out.append(int(self.fwd_nodes[s, k]))
            k = int(self.fwd_parent[s, k])
        return np.array(out[::-1], dtype=np.int64)

    def backward_path(self, s: int, k: int) -> np.ndarray:
        """Nodes of the ``k``-th backward path into ``s``: ``bwd_nodes[s, k] ... s``."""
        out = []
        while k >= 0:
            out.append(int(self.bwd_nodes[s, k]))
            k = int(self.bwd_parent[s, k])
        return np.array(out, dtype=np.int64)

    def max_hops(self, percentile: float = 90.0) -> int:
        """A typical reach of the rows: the percentile of each row's longest path."""
        return int(np.percentile(np.maximum(self.fwd_hops.max(axis=1),
                                            self.bwd_hops.max(axis=1)), percentile))


def path_tables(graph, size: int = 64, hop_cost: float = 0.0, extra=None) -> PathTables:
    """Compute :class:`PathTables` with ``size`` entries per row.

    Parameters
    ----------
    graph : AnimGraph
    size : int
        ``N``: paths per node and direction (the node itself is entry 0).
    hop_cost : float
        Added to every edge's weight for ranking (not to the stored costs).
    extra : ndarray (E,), optional
        Further per-edge ranking weight (e.g. the cost of playing backward).
    """
    size = int(min(max(size, 2), graph.n_nodes))
    w = graph.cost + float(hop_cost)
    if extra is not None:
        w = w + extra
    v = graph.n_nodes
    shape = (v, size)
    f = (np.empty(shape, np.int32), np.empty(shape, np.float64), np.empty(shape, np.int32),
         np.empty(shape, np.int32))
    _tables(graph.offsets, graph.target.astype(np.int64), w, graph.cost, size, *f)
    offsets, source, edge = graph.transpose()
    b = (np.empty(shape, np.int32), np.empty(shape, np.float64), np.empty(shape, np.int32),
         np.empty(shape, np.int32))
    _tables(offsets, source.astype(np.int64), w[edge], graph.cost[edge], size, *b)
    return PathTables(*f, *b)
