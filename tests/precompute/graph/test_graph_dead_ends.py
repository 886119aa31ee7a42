"""Reachability, closing a component and filling dead ends, on small graphs of known shape."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.errors import VspriteError
from vsprite.precompute.graph import (close_to_component, edges_from_arrays, fill_dead_ends,
                              largest_scc, reaching)


def _edge_set(edges):
    return set(zip(edges.source().tolist(), edges.target.tolist()))


def _chain_with_tail():
    """A 4-cycle 0-1-2-3, then a tail 3 -> 4 -> 5 -> 6 (6 is a sink), 7 on its own."""
    src = [0, 1, 2, 3, 3, 4, 5]
    tgt = [1, 2, 3, 0, 4, 5, 6]
    return edges_from_arrays(np.array(src), np.array(tgt), np.full(7, 0.5), 8)


def test_reaching_follows_paths_backwards():
    edges = _chain_with_tail()
    into = np.zeros(8, dtype=bool)
    into[5] = True
    # 5 is reached from the cycle and from 4, not from the sink 6 or from 7.
    assert np.flatnonzero(reaching(edges, into)).tolist() == [0, 1, 2, 3, 4, 5]
    into[:] = False
    into[0] = True
    assert np.flatnonzero(reaching(edges, into)).tolist() == [0, 1, 2, 3]
    with pytest.raises(ValueError, match="one entry per node"):
        reaching(edges, into[:3])


def _pad(rows, k=3):
    target = np.full((len(rows), k), -1, np.int32)
    cost = np.full((len(rows), k), np.inf, np.float32)
    for i, row in enumerate(rows):
        for p, (j, c) in enumerate(row):
            target[i, p], cost[i, p] = j, c
    return target, cost


def test_close_to_component_adds_the_cheapest_candidate_jumps_back():
    edges = _chain_with_tail()
    component = largest_scc(edges)
    assert np.flatnonzero(component).tolist() == [0, 1, 2, 3]
    # Candidates: 6 may go to 5 (no help: 5 is trapped too) or to 1 (into the cycle);
    # 5 -> 2 is dearer than 6 -> 1; 7 -> 4 helps once 4 reaches the cycle.
    target, cost = _pad([[(1, 0.0)], [(2, 0.0)], [(3, 0.0)], [(0, 0.2)], [(5, 0.0)],
                         [(6, 0.0), (2, 0.9)], [(5, 0.1), (1, 0.4)], [(4, 0.3)]])
    closed = close_to_component(edges, component, target, cost)
    got = _edge_set(closed)
    assert (3, 4) not in got                       # the edge leaving the cycle is gone
    assert (6, 1) in got and (7, 4) in got
    assert (5, 2) not in got                        # 5 reaches the cycle through 6 -> 1
    assert reaching(closed, component).all()
    assert (closed.out_degree() >= 1).all()
    src = closed.source()
    assert not (component[src] & ~component[closed.target]).any()
    # Costs come from the candidates.
    t, c = closed.successors(6)
    assert c[list(t).index(1)] == np.float32(0.4)


def test_close_to_component_falls_back_to_dense_costs_outside_the_local_window():
    # A clip: 0 -> 1 -> ... -> 9, with a jump 5 -> 2 making the cycle 2..5; 6..9 is the tail.
    n = 10
    src = list(range(n - 1)) + [5]
    tgt = list(range(1, n)) + [2]
    edges = edges_from_arrays(np.array(src), np.array(tgt), np.zeros(n), n)
    component = largest_scc(edges)
    assert np.flatnonzero(component).tolist() == [2, 3, 4, 5]
    target, cost = _pad([[] for _ in range(n)])           # no candidate helps
    dense = np.full((n, n), 1.0, np.float32)
    dense[9, 5] = 0.05                                     # cheapest, but |5 - 10| <= L = 5
    dense[9, 3] = 0.2                                      # the cheapest outside the window
    with pytest.raises(VspriteError, match="clip: frame 6 has no usable transition"):
        close_to_component(edges, component, target, cost, name="clip", label="frame")
    closed = close_to_component(edges, component, target, cost, dense, local_window=5)
    t, c = closed.successors(9)
    assert t.tolist() == [3] and c[0] == np.float32(0.2)
    assert reaching(closed, component).all()
    # The local window is the candidate selection's: within the node's run only.
    nir = np.ones(n, dtype=bool)
    nir[[5, 9]] = False                                    # runs 0..5 and 6..9
    edges2 = edges_from_arrays(np.array(src[:5] + src[6:]), np.array(tgt[:5] + tgt[6:]),
                               np.zeros(n - 1), n)
    closed2 = close_to_component(edges2, component, target, cost, dense, local_window=5,
                                 next_in_run=nir)
    assert closed2.successors(9)[0].tolist() == [5]        # 5 is another run: allowed
    assert reaching(closed2, component).all()


def test_fill_dead_ends_gives_the_best_candidate():
    edges = edges_from_arrays(np.array([0, 1]), np.array([1, 2]), np.zeros(2), 3)
    target, cost = _pad([[(1, 0.0)], [(2, 0.0)], [(1, 0.3), (0, 0.5)]])
    filled = fill_dead_ends(edges, target, cost)
    assert filled.successors(2)[0].tolist() == [1]
    assert filled.successors(2)[1][0] == np.float32(0.3)
    assert fill_dead_ends(filled, target, cost) is filled  # nothing left to fill
    target[2], cost[2] = -1, np.inf
    with pytest.raises(VspriteError, match="clip: frame 2 has no possible transition"):
        fill_dead_ends(edges, target, cost, name="clip", label="frame")
