"""Beam search over (sprite, position, path progress) states, vectorised over the beam."""

from __future__ import annotations

import numpy as np

from ._terms import StepContext

_BITS = 21
_MASK = (1 << _BITS) - 1


def _select(rank, nodes, pos, quantum, width):
    """Indices of the best ``width`` candidates by ``rank``, one per (node, position cell).

    Candidates with the same node at nearly the same position have the same future;
    keeping only the best of them leaves room in the beam for different states.
    Ties in ``rank`` keep the earlier candidate (stable), so results are
    deterministic.
    """
    order = np.argsort(rank, kind="stable")
    cell = np.floor(pos[order] / quantum).astype(np.int64) & _MASK
    key = (nodes[order].astype(np.int64) << (2 * _BITS)) | (cell[:, 0] << _BITS) | cell[:, 1]
    _, first = np.unique(key, return_index=True)
    first.sort()
    return order[first[:width]]


def beam_search(problem, i: int, others: np.ndarray, planned: np.ndarray, width: int = 100,
                progress=None) -> np.ndarray:
    """Plan sprite ``i`` by beam search against the other sprites' current plans.

    Keeps the ``width`` cheapest partial sequences per step (with their positions
    and path progress), extends each by every out-edge, and keeps the best
    ``width`` again. Ranking adds each term's look-ahead (e.g. how many
    transitions the frame constraint's pose set is away); the stored cost does not.

    Parameters
    ----------
    problem : Problem
    i : int
        The sprite to plan.
    others : ndarray (S, n, 2)
        Current positions of all sprites.
    planned : ndarray (S,) of bool
        Sprites whose rows of ``others`` count (pair terms ignore the rest).
    width : int
        Beam width B.
    progress : callable, optional
        Called with the number of steps done after each step.

    Returns
    -------
    ndarray (n,) of int64
        The cheapest sequence of animation-graph nodes found.
    """
    g = problem.graph
    n = problem.n
    terms = problem.terms_for(i, planned)
    quantum = 0.1 * problem.body
    offsets, target, ecost, vel = g.offsets, g.target, g.cost, g.velocity

    # Step 0: the fixed start node, or every node.
    if problem.start_nodes[i] >= 0:
        nodes = np.array([problem.start_nodes[i]], dtype=np.int64)
    else:
        nodes = np.arange(g.n_nodes, dtype=np.int64)
    pos = np.broadcast_to(problem.starts[i], (nodes.shape[0], 2)).copy()
    ctx = StepContext(i, 0, nodes, None, pos, vel[nodes], {}, others, planned)
    cost = np.zeros(nodes.shape[0])
    for term in terms:
        cost = cost + term.step(ctx)
    rank = cost + _lookahead(terms, ctx)
    keep = _select(rank, nodes, pos, quantum, width)
    nodes, pos, cost = nodes[keep], pos[keep], cost[keep]
    prog = {k: v[keep] for k, v in ctx.new_progress.items()}
    history_nodes = [nodes]
    history_parent = [np.full(nodes.shape[0], -1, dtype=np.int64)]
    if progress is not None:
        progress(1)

    for t in range(1, n):
        deg = offsets[nodes + 1] - offsets[nodes]
        parent = np.repeat(np.arange(nodes.shape[0]), deg)
        first = np.repeat(offsets[nodes], deg)
        within = np.arange(parent.shape[0]) - np.repeat(np.cumsum(deg) - deg, deg)
        edge = first + within
        child = target[edge].astype(np.int64)
        cpos = pos[parent] + vel[child]
        cprog = {k: v[parent] for k, v in prog.items()}
        ctx = StepContext(i, t, child, nodes[parent], cpos, vel[child], cprog, others,
                          planned)
        ccost = cost[parent] + ecost[edge]
        for term in terms:
            ccost = ccost + term.step(ctx)
        rank = ccost + _lookahead(terms, ctx)
        keep = _select(rank, child, cpos, quantum, width)
        nodes, pos, cost = child[keep], cpos[keep], ccost[keep]
        prog = {k: v[keep] for k, v in ctx.new_progress.items()}
        history_nodes.append(nodes)
        history_parent.append(parent[keep])
        if progress is not None:
            progress(1)

    # Backtrack from the cheapest final state.
    best = int(np.argmin(cost))
    seq = np.empty(n, dtype=np.int64)
    for t in range(n - 1, -1, -1):
        seq[t] = history_nodes[t][best]
        best = int(history_parent[t][best])
    return seq


def _lookahead(terms, ctx):
    extra = 0.0
    for term in terms:
        h = term.lookahead(ctx)
        if h is not None:
            extra = extra + h
    return extra
