"""Value iteration, blend-in tables and direction costs on graphs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.precompute.graph import (bellman_backup, bellman_residual, blend_in_values,
                              compass_directions, direction_cost, edges_from_arrays,
                              value_iteration)


def _random_graph(n=600, jumps=4, seed=0):
    """Runs of zero-cost original transitions plus random costly jumps."""
    rng = np.random.default_rng(seed)
    nir = rng.random(n) > 0.02
    nir[-1] = False
    src = [np.flatnonzero(nir)]
    tgt = [src[0] + 1]
    cst = [np.zeros(src[0].shape[0])]
    s = np.repeat(np.arange(n), jumps)
    src.append(s)
    tgt.append(rng.integers(0, n, size=s.shape[0]))
    cst.append(rng.uniform(0.05, 1.0, size=s.shape[0]))
    return edges_from_arrays(np.concatenate(src), np.concatenate(tgt), np.concatenate(cst), n)


def test_ring_has_the_closed_form_value():
    # One cycle 0 -> 1 -> ... -> L-1 -> 0 with costs c_k: V[0] = sum a^k c_k / (1 - a^L).
    length, alpha = 7, 0.9
    c = np.arange(1, length + 1, dtype=np.float64) / 10
    edges = edges_from_arrays(np.arange(length), (np.arange(length) + 1) % length, c, length)
    for method in ("policy", "gauss-seidel"):
        result = value_iteration(edges, alpha, tol=1e-12, method=method)
        want0 = np.sum(alpha ** np.arange(length) * np.float32(c)) / (1 - alpha ** length)
        assert result.value[0] == pytest.approx(want0, rel=1e-9)
        assert result.residual <= 1e-12


@pytest.mark.parametrize("seed", [0, 1])
def test_policy_iteration_agrees_with_gauss_seidel(seed):
    edges = _random_graph(seed=seed)
    node_cost = np.random.default_rng(seed + 10).uniform(0, 0.3, size=edges.n_nodes)
    alpha = 0.99
    pi = value_iteration(edges, alpha, node_cost=node_cost, tol=1e-10)
    gs = value_iteration(edges, alpha, node_cost=node_cost, tol=1e-10, method="gauss-seidel")
    assert pi.residual <= 1e-10 and gs.residual <= 1e-10
    np.testing.assert_allclose(pi.value, gs.value, atol=1e-10 / (1 - alpha) * 2)
    # The residual is a real measure: a perturbed table has a large one.
    assert bellman_residual(edges, pi.value * 1.01, alpha, node_cost) > 1e-3
    # F = C + node_cost + alpha min F holds edge by edge.
    backup = bellman_backup(edges, pi.value, alpha, node_cost)
    np.testing.assert_allclose(backup, pi.value, atol=1e-9)


def test_gauss_seidel_in_reverse_order_propagates_a_run_in_one_sweep():
    # A chain 0 -> 1 -> ... -> n-1 of free transitions ending in a costly loop.
    n = 500
    src = np.r_[np.arange(n - 1), n - 1]
    tgt = np.r_[np.arange(1, n), 0]
    cost = np.r_[np.zeros(n - 1), 1.0]
    edges = edges_from_arrays(src, tgt, cost, n)
    result = value_iteration(edges, 0.99, tol=1e-9, method="gauss-seidel")
    assert result.residual <= 1e-9
    # With Jacobi sweeps this would take thousands; reverse-order sweeps need few.
    assert result.iterations < 100


def test_blend_in_levels_are_single_backups_without_direction_term():
    edges = _random_graph(n=300, seed=4)
    alpha = 0.95
    node_cost = np.random.default_rng(5).uniform(0, 1, size=edges.n_nodes)
    v0 = value_iteration(edges, alpha, node_cost=node_cost, tol=1e-10).value
    levels = blend_in_values(edges, v0, alpha, 4)
    assert levels.shape == (5, edges.n_nodes)
    np.testing.assert_array_equal(levels[0], v0)
    for n in range(1, 5):
        np.testing.assert_allclose(levels[n], bellman_backup(edges, levels[n - 1], alpha))
    # Dropping the direction term for one step can only make things cheaper.
    assert (levels[1] <= v0 + 1e-12).all() and (levels[1] < v0 - 1e-6).any()


def test_direction_cost_and_stationary_sprites():
    directions = compass_directions(8)
    np.testing.assert_allclose(np.degrees(directions), np.arange(8) * 45.0)
    v = np.array([[2.0, 0.0],      # east, fast
                  [0.0, 2.0],      # north (y up)
                  [-2.0, 0.0],     # west
                  [0.0, 0.0],      # still
                  [0.05, 0.0]])    # creeping east, below the still speed
    cost = direction_cost(v, directions, delta=2.0, still_speed=0.5)
    east, north = 0, 2
    np.testing.assert_allclose(cost[east, :3], [0.0, 2 * np.pi / 2, 2 * np.pi], atol=1e-12)
    np.testing.assert_allclose(cost[north, 1], 0.0, atol=1e-12)
    # A still sprite is "neither towards nor away" from every goal.
    np.testing.assert_allclose(cost[:, 3], 2 * np.pi / 2)
    # Slow sprites blend towards that: 10% of the way from pi/2 to their angle error.
    want = 2 * (0.1 * 0.0 + 0.9 * np.pi / 2)
    assert cost[east, 4] == pytest.approx(want)


def test_value_iteration_rejects_dead_ends():
    edges = edges_from_arrays(np.array([0]), np.array([1]), np.array([1.0]), 2)
    with pytest.raises(ValueError, match="out-edge"):
        value_iteration(edges, 0.9)
