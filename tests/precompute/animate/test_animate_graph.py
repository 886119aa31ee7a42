"""The animation graph, Dijkstra against scipy.sparse.csgraph, and the path tables."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from vsprite.precompute.animate import (body_length, build_graph, cost_unit, distances, path_tables,
                                shortest_path)


@pytest.fixture(scope="module", params=[False, True], ids=["forward", "with-backward"])
def graph(request, swim_bundle):
    return build_graph(swim_bundle, backward=request.param)


def _edge_cost(graph, a, b):
    row = slice(graph.offsets[a], graph.offsets[a + 1])
    hit = graph.target[row] == b
    assert hit.any(), f"no edge {a}->{b}"
    return graph.cost[row][hit].min()


def test_backward_graph_reverses_every_edge(swim_bundle):
    g = build_graph(swim_bundle, backward=True)
    n = swim_bundle.n_sprites
    assert g.n_nodes == 2 * n and g.n_edges == 4 * swim_bundle.n_edges
    src = g.sources()
    # Every bundle edge h->i appears as i'->h' with the same cost, and velocities flip.
    bsrc = np.repeat(np.arange(n), np.diff(swim_bundle.edge_offsets))
    for e in np.linspace(0, swim_bundle.n_edges - 1, 50).astype(int):
        h, i = bsrc[e], swim_bundle.edge_target[e]
        assert _edge_cost(g, i + n, h + n) == pytest.approx(swim_bundle.edge_cost[e])
    assert np.array_equal(g.velocity[n:], -g.velocity[:n])
    assert np.array_equal(g.reversal, g.backward[src] != g.backward[g.target])


def test_dijkstra_matches_scipy(graph):
    rng = np.random.default_rng(0)
    sources = rng.integers(0, graph.n_nodes, 6)
    matrix = graph.to_scipy()
    for s in sources:
        ours = distances(graph, s)
        ref = dijkstra(matrix, indices=int(s))
        assert np.array_equal(np.isfinite(ours), np.isfinite(ref))
        finite = np.isfinite(ref)
        np.testing.assert_allclose(ours[finite], ref[finite], rtol=1e-9, atol=1e-12)
    # Distances into a set: Dijkstra on the transposed graph, from several nodes.
    targets = sources[:3]
    ours = distances(graph, targets, reverse=True)
    ref = dijkstra(matrix.T.tocsr(), indices=targets, min_only=True)
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12)


def test_shortest_path_is_a_path_of_that_cost(graph):
    rng = np.random.default_rng(1)
    matrix = graph.to_scipy()
    for _ in range(5):
        a, b = (int(x) for x in rng.integers(0, graph.n_nodes, 2))
        ref = dijkstra(matrix, indices=a)[b]
        if not np.isfinite(ref):
            continue
        path, cost = shortest_path(graph, a, b)
        assert path[0] == a and path[-1] == b
        assert cost == pytest.approx(ref, rel=1e-9, abs=1e-12)
        walked = sum(_edge_cost(graph, x, y) for x, y in zip(path[:-1], path[1:]))
        assert walked == pytest.approx(cost, rel=1e-9, abs=1e-12)


def test_path_tables_hold_the_cheapest_paths(swim_bundle):
    g = build_graph(swim_bundle)
    hop = 0.1 * cost_unit(swim_bundle)
    tables = path_tables(g, size=32, hop_cost=hop)
    matrix_w = g.to_scipy(g.cost + hop)
    rng = np.random.default_rng(2)
    for s in rng.integers(0, g.n_nodes, 8):
        s = int(s)
        assert tables.fwd_nodes[s, 0] == s and tables.bwd_nodes[s, 0] == s
        ref_f = dijkstra(matrix_w, indices=s)
        ref_b = dijkstra(matrix_w.T.tocsr(), indices=s)
        for k in range(tables.size):
            t = int(tables.fwd_nodes[s, k])
            path = tables.forward_path(s, k)
            assert path[0] == s and path[-1] == t and len(path) == tables.fwd_hops[s, k] + 1
            cost = sum(_edge_cost(g, x, y) for x, y in zip(path[:-1], path[1:]))
            assert cost == pytest.approx(tables.fwd_cost[s, k], abs=1e-9)
            # Cheapest under cost + hop, as Dijkstra says.
            assert cost + hop * (len(path) - 1) == pytest.approx(ref_f[t], abs=1e-9)
            t = int(tables.bwd_nodes[s, k])
            path = tables.backward_path(s, k)
            assert path[0] == t and path[-1] == s
            cost = sum(_edge_cost(g, x, y) for x, y in zip(path[:-1], path[1:]))
            assert cost + hop * (len(path) - 1) == pytest.approx(ref_b[t], abs=1e-9)
        # The row holds the `size` nearest nodes: nothing outside is nearer.
        inside = np.zeros(g.n_nodes, bool)
        inside[tables.fwd_nodes[s]] = True
        assert ref_f[~inside].min() >= ref_f[tables.fwd_nodes[s]].max() - 1e-12


def test_body_length_of_the_synthetic_fish(swim_bundle):
    # swimming_sprites draws a body 0.6 T long plus a tail fin of 0.16 T (T = 32 px,
    # 1 world unit per tile px); the opaque extent lies between the two.
    length = body_length(swim_bundle)
    assert 0.6 * 32 <= length <= 0.8 * 32
