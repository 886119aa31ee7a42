"""Total cost of sequences: smoothness ``C_s`` plus the control cost ``C_c`` of the terms."""

from __future__ import annotations

import numpy as np

from . import _kernels as K
from ._terms import SequenceContext


class Evaluator:
    """Evaluates candidate sequences of one sprite against the others' current plans.

    Parameters
    ----------
    problem : Problem
    """

    def __init__(self, problem):
        self.problem = problem
        g = problem.graph
        self._graph = (g.offsets, g.target.astype(np.int64), g.cost)
        self.velocity = g.velocity

    def positions(self, i: int, nodes: np.ndarray) -> np.ndarray:
        """Motion-plane positions ``(C, n, 2)`` of sequences ``nodes (C, n)`` of sprite
        ``i``: the start position, then ``+= velocity`` of every node entered."""
        nodes = np.atleast_2d(nodes)
        steps = self.velocity[nodes[:, 1:]]
        pos = np.empty(nodes.shape + (2,))
        pos[:, 0] = self.problem.starts[i]
        np.cumsum(steps, axis=1, out=pos[:, 1:])
        pos[:, 1:] += self.problem.starts[i]
        return pos

    def smoothness(self, nodes: np.ndarray) -> np.ndarray:
        """Per-step transition costs ``(C, n)`` (inf where an edge does not exist)."""
        nodes = np.ascontiguousarray(np.atleast_2d(nodes), dtype=np.int64)
        out = np.empty(nodes.shape)
        K.edge_costs(*self._graph, nodes, out)
        return out

    def cost(self, i: int, nodes, others, planned, share: bool = False,
             breakdown: bool = False):
        """Cost of candidate sequences of sprite ``i``.

        Parameters
        ----------
        i : int
        nodes : ndarray (C, n)
        others : ndarray (S, n, 2)
            Current positions of every sprite (row ``i`` is ignored).
        planned : ndarray (S,) of bool
            Which sprites' rows in ``others`` are plans.
        share : bool
            Count only the share of pair terms that the report gives sprite ``i``;
            otherwise count every term involving ``i`` in full (what changing ``i``
            changes).
        breakdown : bool
            Also return ``{label: (C,) cost}`` by term, with ``"smoothness"``.

        Returns
        -------
        ndarray (C,) or (ndarray, dict)
        """
        nodes = np.atleast_2d(np.asarray(nodes, dtype=np.int64))
        pos = self.positions(i, nodes)
        vel = self.velocity[nodes]
        smooth = self.smoothness(nodes).sum(axis=1)
        total = smooth.copy()
        parts = {"smoothness": smooth} if breakdown else None
        ctx = SequenceContext(i, nodes, pos, vel, others, planned)
        for term in self.problem.terms_for(i, planned):
            c = term.sequence(ctx, share=share)
            total += c
            if breakdown:
                parts[term] = parts.get(term, 0.0) + c
        return (total, parts) if breakdown else total
