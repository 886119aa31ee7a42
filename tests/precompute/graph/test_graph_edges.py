"""Pruning, CSR edge lists and the strongly connected component."""

from __future__ import annotations

import math

import numpy as np

from vsprite.precompute.graph import edges_from_arrays, largest_scc, prune_candidates, subgraph


def test_prune_keeps_jumps_within_the_threshold_and_every_original():
    sigma, ratio = 1.0, 0.75
    margin = sigma * math.log(1 / ratio)           # 0.2877
    target = np.array([[1, 3, 4, -1],               # 0: original 1 in the list
                       [0, 3, -1, -1],              # 1: original 2 missing from the list
                       [0, 1, 3, -1],               # 2: run end (no original)
                       [1, 2, 0, -1],
                       [0, 2, -1, -1]])
    cost = np.array([[0.0, 0.1, 0.29, np.inf],
                     [0.2, 0.5, np.inf, np.inf],
                     [0.05, 0.28, 0.30, np.inf],
                     [0.0, 0.4, 0.2, np.inf],
                     [0.1, 0.1, np.inf, np.inf]], dtype=np.float32)
    nir = np.array([True, True, False, True, False])
    edges = prune_candidates(target, cost, nir, sigma, ratio)
    got = {i: dict(zip(*map(list, edges.successors(i)))) for i in range(5)}
    assert set(got[0]) == {1, 3}                    # 4 at 0.29 > 0.2877 is dropped
    assert got[1] == {2: 0.0, 0: np.float32(0.2)}   # the original is always added
    assert set(got[2]) == {0, 1}                    # run end: same threshold, keeps jumps
    assert set(got[3]) == {4, 1, 0}                 # 3 -> 4 original; 3 -> 2 at 0.4 dropped
    assert set(got[4]) == {0, 2}
    assert margin > 0.28
    # Each node's edges are sorted by cost, then target.
    for i in range(5):
        t, c = edges.successors(i)
        order = np.lexsort((t, c))
        assert (order == np.arange(len(t))).all()


def test_edges_from_arrays_drops_self_loops_and_keeps_the_cheapest_duplicate():
    edges = edges_from_arrays(np.array([0, 0, 0, 1, 1]), np.array([1, 1, 0, 0, 2]),
                              np.array([0.5, 0.2, 0.0, 0.3, 0.1]), 3)
    assert edges.n_edges == 3
    t, c = edges.successors(0)
    assert list(t) == [1] and c[0] == np.float32(0.2)
    assert edges.out_degree().tolist() == [1, 2, 0]


def test_largest_scc_and_subgraph():
    # A 3-cycle (0,1,2) -> a 4-cycle (3,4,5,6) -> node 7 (dead end), plus 8 alone.
    src = np.array([0, 1, 2, 2, 3, 4, 5, 6, 6])
    tgt = np.array([1, 2, 0, 3, 4, 5, 6, 3, 7])
    edges = edges_from_arrays(src, tgt, np.ones(9), 9)
    keep = largest_scc(edges)
    assert np.flatnonzero(keep).tolist() == [3, 4, 5, 6]
    sub, old = subgraph(edges, keep)
    assert old.tolist() == [3, 4, 5, 6]
    assert sub.n_nodes == 4 and sub.n_edges == 4
    assert (sub.out_degree() >= 1).all()            # no dead end survives
    # Equal sizes: the component holding the lowest node wins.
    two = edges_from_arrays(np.array([0, 1, 2, 3]), np.array([1, 0, 3, 2]), np.ones(4), 4)
    assert np.flatnonzero(largest_scc(two)).tolist() == [0, 1]
