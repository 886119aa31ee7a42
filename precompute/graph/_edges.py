"""Transition graphs as CSR out-edge lists; pruning; the largest strongly connected component.

Generic over nodes (sprites or whole frames): a node ``i``'s out-edges are
``offsets[i]:offsets[i+1]`` into ``target`` and ``cost``, sorted by cost (ties by
target). No self-loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class EdgeList:
    """A transition graph in CSR form.

    Attributes
    ----------
    offsets : ndarray, int64, shape (N+1,)
    target : ndarray, int32, shape (E,)
    cost : ndarray, float32, shape (E,)
        Edge costs (``>= 0``).
    """

    offsets: np.ndarray
    target: np.ndarray
    cost: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.offsets.shape[0] - 1)

    @property
    def n_edges(self) -> int:
        return int(self.target.shape[0])

    def source(self) -> np.ndarray:
        """The source node of every edge (int32, shape (E,))."""
        return np.repeat(np.arange(self.n_nodes, dtype=np.int32), np.diff(self.offsets))

    def out_degree(self) -> np.ndarray:
        return np.diff(self.offsets)

    def successors(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.offsets[i], self.offsets[i + 1]
        return self.target[a:b], self.cost[a:b]

    def to_sparse(self):
        """A ``scipy.sparse.csr_array`` of edge presence (for csgraph)."""
        from scipy.sparse import csr_array

        n = self.n_nodes
        data = np.ones(self.n_edges, dtype=np.int8)
        return csr_array((data, self.target, self.offsets), shape=(n, n))


def edges_from_arrays(source: np.ndarray, target: np.ndarray, cost: np.ndarray,
                      n_nodes: int) -> EdgeList:
    """Build an :class:`EdgeList` from edge triples (duplicates keep the cheapest).

    Edges are sorted by source, then cost, then target, so the result does not
    depend on the input order.
    """
    source = np.asarray(source, dtype=np.int64)
    target = np.asarray(target, dtype=np.int64)
    cost = np.asarray(cost, dtype=np.float32)
    order = np.lexsort((target, cost, source))
    source, target, cost = source[order], target[order], cost[order]
    # Drop self-loops and repeated (source, target) pairs (keep the first = cheapest).
    pair = source * n_nodes + target
    _, first = np.unique(pair, return_index=True)
    keep = np.zeros(source.shape[0], dtype=bool)
    keep[first] = True
    keep &= source != target
    source, target, cost = source[keep], target[keep], cost[keep]
    order = np.lexsort((target, cost, source))
    source, target, cost = source[order], target[order], cost[order]
    offsets = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(source, minlength=n_nodes), out=offsets[1:])
    return EdgeList(offsets, target.astype(np.int32), cost)


def prune_candidates(target: np.ndarray, cost: np.ndarray, next_in_run: np.ndarray,
                     sigma: float, keep_ratio: float = 0.75,
                     reference: np.ndarray | None = None) -> EdgeList:
    """Keep the good transitions among candidate successors; add the original ones.

    A candidate ``j`` of node ``i`` is kept when its probability
    ``exp(-C[i->j] / sigma)`` is at least ``keep_ratio`` times that of ``i``'s
    original transition ``i -> i+1``, i.e. ``C[i->j] <= C_ref + sigma * ln(1/keep_ratio)``.
    With the window costs of :mod:`vsprite.precompute.costs` every original transition
    costs exactly 0, so ``C_ref = 0`` and the test is one threshold in units of
    sigma; a node at the end of a run (no original successor) is held to the same
    threshold, and keeps the jumps that pass it. The original successor is always
    an edge. (The local-minimum half of the pruning happens in the candidate
    selection, :func:`vsprite.precompute.costs.transition_topk`.)

    Parameters
    ----------
    target, cost : ndarray, shape (N, k)
        Candidates, ``-1`` / ``inf`` padded (:class:`vsprite.precompute.costs.Candidates`).
    next_in_run : ndarray of bool, shape (N,)
    sigma : float
        Temperature, in cost units.
    keep_ratio : float
        In (0, 1]; 0.75 is the thesis's value. Smaller keeps more jumps.
    reference : ndarray, shape (N,), optional
        ``C_ref`` per node, for costs whose original transition is not free
        (default 0).

    Returns
    -------
    EdgeList
    """
    target = np.asarray(target)
    cost = np.asarray(cost, dtype=np.float32)
    n = target.shape[0]
    if not (0.0 < keep_ratio <= 1.0):
        raise ValueError(f"keep_ratio = {keep_ratio} must be in (0, 1]")
    next_in_run = np.asarray(next_in_run, dtype=bool).copy()
    if n:
        next_in_run[-1] = False
    ref = np.zeros(n) if reference is None else np.asarray(reference, dtype=np.float64)
    margin = float(sigma) * math.log(1.0 / keep_ratio)
    valid = (target >= 0) & np.isfinite(cost)
    keep = valid & (cost <= (ref + margin)[:, None])
    rows = np.repeat(np.arange(n), target.shape[1]).reshape(target.shape)
    originals = np.flatnonzero(next_in_run)
    src = [rows[keep], originals]
    tgt = [target[keep], originals + 1]
    cst = [cost[keep], np.zeros(originals.shape[0], dtype=np.float32)]
    if reference is not None:
        cst[1] = ref[originals].astype(np.float32)
    return edges_from_arrays(np.concatenate(src), np.concatenate(tgt), np.concatenate(cst), n)


def largest_scc(edges: EdgeList) -> np.ndarray:
    """Boolean mask of the nodes in the largest strongly connected component.

    Ties between components of equal size go to the one holding the lowest node
    index. A component of one node has no cycle (there are no self-loops).
    """
    from scipy.sparse.csgraph import connected_components

    n = edges.n_nodes
    if n == 0:
        return np.zeros(0, dtype=bool)
    _, labels = connected_components(edges.to_sparse(), directed=True, connection="strong")
    sizes = np.bincount(labels)
    biggest = sizes.max()
    # Lowest node index among the components of the largest size.
    candidates = np.flatnonzero(sizes == biggest)
    first_node = np.array([np.argmax(labels == c) for c in candidates])
    label = candidates[np.argmin(first_node)]
    return labels == label


def subgraph(edges: EdgeList, keep: np.ndarray) -> tuple[EdgeList, np.ndarray]:
    """The graph restricted to ``keep`` (bool mask), nodes renumbered in order.

    Returns
    -------
    EdgeList
        Edges among the kept nodes.
    old_index : ndarray, int64
        ``old_index[new] = old`` node index.
    """
    keep = np.asarray(keep, dtype=bool)
    old_index = np.flatnonzero(keep)
    new_index = np.full(edges.n_nodes, -1, dtype=np.int64)
    new_index[old_index] = np.arange(old_index.shape[0])
    src = edges.source()
    ok = keep[src] & keep[edges.target]
    return (edges_from_arrays(new_index[src[ok]], new_index[edges.target[ok]],
                              edges.cost[ok], old_index.shape[0]), old_index)
