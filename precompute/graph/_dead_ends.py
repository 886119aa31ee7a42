"""Dead ends in a transition graph: which nodes reach a set, and how to give every node a way on.

Two remedies for nodes that would trap a walk (the end of a clip after its last
good jump; a stretch with no way out), for graphs that keep all their nodes
(whole-frame video textures need every frame, for symmetric playback). Sprite
bundles instead drop the nodes outside the largest strongly connected
component (:func:`vsprite.precompute.graph.subgraph`).

- :func:`close_to_component`: make a node set (the largest strongly connected
  component) closed: no edge leaves it, and every other node reaches it,
  through added jumps where needed.
- :func:`fill_dead_ends`: give each node without out-edges its cheapest candidate.

:func:`reaching` is the reachability both rest on.
"""

from __future__ import annotations

import numpy as np

from vsprite.errors import VspriteError

from ._edges import EdgeList, edges_from_arrays


def _reaching(n: int, src: np.ndarray, tgt: np.ndarray, into: np.ndarray) -> np.ndarray:
    """Nodes from which some edge ``src -> tgt`` path leads into ``into`` (included)."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import breadth_first_order

    # Search the reversed graph from a virtual node n linked to every node of `into`.
    members = np.flatnonzero(into)
    rows = np.r_[tgt, np.full(members.shape[0], n)]
    cols = np.r_[src, members]
    reverse = csr_array((np.ones(rows.shape[0], dtype=np.int8), (rows, cols)),
                        shape=(n + 1, n + 1))
    reached = np.zeros(n + 1, dtype=bool)
    reached[breadth_first_order(reverse, n, directed=True, return_predecessors=False)] = True
    return reached[:n]


def reaching(edges: EdgeList, into: np.ndarray) -> np.ndarray:
    """Boolean mask of the nodes from which some path leads into ``into``.

    Parameters
    ----------
    edges : EdgeList
    into : ndarray of bool, shape (N,)
        The target set; its nodes count as reaching it.
    """
    into = np.asarray(into, dtype=bool)
    if into.shape != (edges.n_nodes,):
        raise ValueError("into must have one entry per node")
    return _reaching(edges.n_nodes, edges.source().astype(np.int64),
                     edges.target.astype(np.int64), into)


def close_to_component(edges: EdgeList, component: np.ndarray, target: np.ndarray,
                       cost: np.ndarray, dense_cost: np.ndarray | None = None,
                       local_window: int = 5, next_in_run: np.ndarray | None = None,
                       name: str = "graph", label: str = "node") -> EdgeList:
    """Make ``component`` closed: no edge leaves it, and every node reaches it.

    Edges leaving the component are dropped. Nodes that then reach no component
    node (a sink of their own, or the stretch before it) get one more jump each,
    cheapest first, until every node reaches the component: a candidate of theirs
    (a local minimum, as every jump) into a node that reaches it, else, from
    ``dense_cost``, the cheapest such node outside ``+-local_window`` of the
    original successor ``i+1`` in ``i``'s run (the candidate selection's rule,
    :func:`vsprite.precompute.costs.transition_topk`). Walks that start in the component
    never leave it; walks that start elsewhere enter it.

    Parameters
    ----------
    edges : EdgeList
    component : ndarray of bool, shape (N,)
        The set to close, e.g. :func:`largest_scc` of ``edges``.
    target, cost : ndarray, shape (N, k)
        Candidate successors, ``-1`` / ``inf`` padded
        (:class:`vsprite.precompute.costs.Candidates`), costs in the units of ``edges``.
    dense_cost : ndarray, shape (N, N), optional
        All transition costs, for nodes none of whose candidates helps; without
        it such a node is an error.
    local_window : int
        ``L`` of the candidate selection.
    next_in_run : ndarray of bool, shape (N,), optional
        Run structure; default one continuous run (a clip).
    name, label : str
        For error messages: the input and what a node is ("frame", "sprite").

    Returns
    -------
    EdgeList
        Every node has an out-edge and reaches ``component``; no edge leaves it.

    Raises
    ------
    VspriteError
        A node that can reach the component by no transition at all.
    """
    n = edges.n_nodes
    closed = np.asarray(component, dtype=bool)
    if closed.shape != (n,) or not closed.any():
        raise ValueError("component must be a non-empty mask with one entry per node")
    if next_in_run is None:
        run_start, run_end = np.zeros(n, np.int64), np.full(n, n, np.int64)
    else:
        from vsprite.precompute.costs import run_bounds

        run_start, run_end = run_bounds(next_in_run)
    src = edges.source().astype(np.int64)
    tgt = edges.target.astype(np.int64)
    keep = ~(closed[src] & ~closed[tgt])
    src, tgt, cst = src[keep], tgt[keep], edges.cost[keep]
    reach = _reaching(n, src, tgt, closed)
    nodes = np.arange(n)
    while not reach.all():
        trapped = np.flatnonzero(~reach)
        ct = target[trapped].astype(np.int64)
        cc = np.where((ct >= 0) & reach[np.maximum(ct, 0)], cost[trapped], np.inf)
        k = np.unravel_index(np.argmin(cc), cc.shape)
        if np.isfinite(cc[k]):
            i, j, c = trapped[k[0]], ct[k], cc[k]
        else:
            if dense_cost is None:
                raise VspriteError(f"{name}: {label} {int(trapped[0])} has no usable "
                                   f"transition")
            t = trapped[:, None]
            near = ((np.abs(nodes[None, :] - (t + 1)) <= local_window)
                    & (nodes[None, :] >= run_start[t]) & (nodes[None, :] < run_end[t]))
            row = np.where(reach[None, :] & ~near, dense_cost[trapped], np.inf)
            row[np.arange(trapped.size), trapped] = np.inf
            k = np.unravel_index(np.argmin(row), row.shape)
            if not np.isfinite(row[k]):
                raise VspriteError(f"{name}: {label} {int(trapped[0])} has no usable "
                                   f"transition")
            i, j, c = trapped[k[0]], k[1], row[k]
        src, tgt, cst = np.r_[src, i], np.r_[tgt, j], np.r_[cst, c]
        reach = _reaching(n, src, tgt, closed)
    return edges_from_arrays(src, tgt, cst, n)


def fill_dead_ends(edges: EdgeList, target: np.ndarray, cost: np.ndarray,
                   name: str = "graph", label: str = "node") -> EdgeList:
    """Give every node without an out-edge (e.g. the clip's end) its cheapest candidate.

    Keeps such a node playable without restricting the graph to a component; the
    jump is as costly as it is, and future cost steers walks away from it.

    Parameters
    ----------
    edges : EdgeList
    target, cost : ndarray, shape (N, k)
        Candidates, best first, ``-1`` / ``inf`` padded.
    name, label : str
        For error messages.

    Raises
    ------
    VspriteError
        A dead end without any candidate.
    """
    dead = np.flatnonzero(np.diff(edges.offsets) == 0)
    if dead.size == 0:
        return edges
    best_t = np.asarray(target)[dead, 0].astype(np.int64)
    best_c = np.asarray(cost)[dead, 0]
    ok = (best_t >= 0) & np.isfinite(best_c)
    if not ok.all():
        raise VspriteError(f"{name}: {label} {int(dead[~ok][0])} has no possible transition")
    return edges_from_arrays(np.r_[edges.source(), dead], np.r_[edges.target, best_t],
                             np.r_[edges.cost, best_c], edges.n_nodes)
