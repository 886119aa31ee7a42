"""`vsprite build` on a synthetic fish with known velocities: steering, safety, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from vsprite.bundle import load_bundle
from vsprite.precompute.graph import (BuildOptions, EdgeList, bellman_residual, build_bundle,
                              greedy_rollouts, value_iteration)

HEADING_GOAL_DEG = 20.0
STEPS = 100
STARTS = 20


def _graph(arrays) -> EdgeList:
    return EdgeList(arrays["edge_offsets"], arrays["edge_target"], arrays["edge_cost"])


def _successors(arrays, i):
    a, b = arrays["edge_offsets"][i], arrays["edge_offsets"][i + 1]
    return arrays["edge_target"][a:b], arrays["edge_cost"][a:b].astype(np.float64)


def _scores(arrays, alpha, i, d, level):
    """Successors of ``i`` and the score F the greedy choice minimises (FORMAT.md)."""
    j, c = _successors(arrays, i)
    v = arrays["value_direction"].astype(np.float64)
    if level == 0:
        f = c + arrays["direction_cost"][d, j] + alpha * v[d, 0, j]
    else:
        f = c + alpha * v[d, level - 1, j]
    return j, f


def _choose(arrays, alpha, i, d, level):
    """The greedy choice of FORMAT.md ("How the runtime uses the tables"), plainly."""
    j, f = _scores(arrays, alpha, i, d, level)
    return int(j[np.argmin(f)])


def _rollout(arrays, alpha, blend, start, d, steps):
    path = [int(start)]
    for step in range(steps):
        path.append(_choose(arrays, alpha, path[-1], d, max(blend - step, 0)))
    return np.array(path)


def _heading_error_deg(velocity, path, theta):
    v = velocity[path].astype(np.float64)
    heading = np.arctan2(v[:, 1], v[:, 0])
    return np.degrees(np.abs(np.angle(np.exp(1j * (heading - theta)))))


def test_greedy_rollouts_steer_in_every_covered_direction(fish_built):
    arrays, meta = fish_built.arrays, fish_built.meta
    alpha, blend = meta["alpha"], meta["blend_frames"]
    n = arrays["velocity"].shape[0]
    coverage = meta["stats"]["coverage"]
    rng = np.random.default_rng(7)
    starts = rng.integers(0, n, size=STARTS)
    tested = 0
    for d, theta in enumerate(arrays["directions"].astype(np.float64)):
        if coverage[d] < 0.03 * n:  # the footage does not cover this direction
            continue
        tested += 1
        errors = []
        for s in starts:
            path = _rollout(arrays, alpha, blend, s, d, blend + STEPS)
            errors.append(_heading_error_deg(arrays["velocity"], path[blend + 1:], theta))
        mean_error = float(np.mean(errors))
        assert mean_error <= HEADING_GOAL_DEG, (
            f"direction {np.degrees(theta):.0f} deg: mean heading error {mean_error:.1f} deg")
    assert tested == 8  # the synthetic fish swims every way


def test_diagnostic_rollouts_match_the_plain_choice(fish_built):
    # The kernel (numba, compiled for this CPU: FMA and fast-math may round
    # differently) and the plain float64 rule must make the same choice wherever
    # the choice is not a near-tie. A path may part at a near-tie; from there
    # on the two paths are different and stop being compared.
    arrays, meta = fish_built.arrays, fish_built.meta
    alpha, blend = meta["alpha"], meta["blend_frames"]
    starts = np.array([0, 77, 501, 1200]) % arrays["velocity"].shape[0]
    compared = 0
    for d in (0, 3, 6):
        fast = greedy_rollouts(arrays, alpha, blend, np.full(starts.shape, d), starts, 40)
        for row, s in zip(fast, starts):
            assert row[0] == s
            for step in range(40):
                i, got = int(row[step]), int(row[step + 1])
                j, f = _scores(arrays, alpha, i, d, max(blend - step, 0))
                assert got in j, f"step {step}: {got} is not a successor of {i}"
                best = f.min()
                chosen = f[list(j).index(got)]
                assert chosen - best <= 1e-5 * max(1.0, abs(best)), (
                    f"step {step} from {i}: chose F={chosen}, the best is F={best}")
                compared += 1
                if got != int(j[np.argmin(f)]):
                    break  # a near-tie went the other way: the paths part here
    assert compared >= 0.9 * 3 * len(starts) * 40


def test_random_walk_of_100000_steps_never_dead_ends(fish_built):
    arrays, meta = fish_built.arrays, fish_built.meta
    offsets, target = arrays["edge_offsets"], arrays["edge_target"]
    cost = arrays["edge_cost"].astype(np.float64)
    n = offsets.shape[0] - 1
    degree = np.diff(offsets)
    assert degree.min() >= 1
    # Free-play probabilities exp(-(F - min F) / sigma), per node, as cumulative sums.
    f = cost + meta["alpha"] * arrays["value_free"].astype(np.float64)[target]
    row = np.repeat(np.arange(n), degree)
    f_min = np.minimum.reduceat(f, offsets[:-1])
    weight = np.exp(-(f - f_min[row]) / meta["sigma"])
    cum = np.cumsum(weight)
    base = np.r_[0.0, cum][offsets[:-1]]
    total = cum[offsets[1:] - 1] - base
    rng = np.random.default_rng(11)
    u = rng.random(100_000)
    node = 0
    visited = np.zeros(n, dtype=bool)
    for step in range(u.shape[0]):
        a, b = offsets[node], offsets[node + 1]
        assert b > a, f"step {step}: sprite {node} has no successor"
        pick = a + np.searchsorted(cum[a:b] - base[node], u[step] * total[node], side="right")
        node = int(target[min(pick, b - 1)])
        visited[node] = True
    assert visited.mean() > 0.3  # the walk roams; it does not circle in one spot


def test_graph_is_one_strongly_connected_component(fish_built):
    graph = _graph(fish_built.arrays)
    count, _ = connected_components(graph.to_sparse(), directed=True, connection="strong")
    assert count == 1
    stats = fish_built.meta["stats"]
    assert stats["scc_fraction"] >= 0.9
    assert stats["mean_successors"] >= 3.0
    assert stats["edges"] == graph.n_edges


def test_value_tables_converge(fish_built):
    arrays, meta = fish_built.arrays, fish_built.meta
    graph = _graph(arrays)
    alpha = meta["alpha"]
    unit = float(graph.cost[graph.cost > 0].mean())
    tol = meta["options"]["tolerance"] * unit
    assert meta["stats"]["residual_free"] <= tol
    assert meta["stats"]["residual_direction_max"] <= tol
    # The stored float32 tables satisfy the equations to float32 precision.
    scale = float(arrays["value_direction"].max())
    assert bellman_residual(graph, arrays["value_free"], alpha) <= 1e-6 * scale
    for d in range(arrays["directions"].shape[0]):
        r = bellman_residual(graph, arrays["value_direction"][d, 0], alpha,
                             arrays["direction_cost"][d])
        assert r <= 1e-6 * scale
    # An independent solver (Gauss-Seidel sweeps from zero) finds the same values.
    gs = value_iteration(graph, alpha, node_cost=arrays["direction_cost"][2], tol=tol,
                         method="gauss-seidel")
    assert gs.residual <= tol
    np.testing.assert_allclose(gs.value, arrays["value_direction"][2, 0],
                               rtol=1e-5, atol=tol / (1 - alpha))


def test_blend_in_levels_ignore_the_direction_term(fish_built):
    arrays, meta = fish_built.arrays, fish_built.meta
    graph = _graph(arrays)
    alpha, blend = meta["alpha"], meta["blend_frames"]
    assert blend == 5
    v = arrays["value_direction"].astype(np.float64)
    # V^n = min_e C + alpha V^{n-1}: no direction term, one backup per level.
    for d in range(v.shape[0]):
        for level in range(1, blend + 1):
            f = graph.cost + alpha * v[d, level - 1, graph.target]
            want = np.minimum.reduceat(f, graph.offsets[:-1])
            np.testing.assert_allclose(v[d, level], want, rtol=1e-6)
    # After a switch the first `blend` choices are made on smoothness alone: they
    # cost less than choosing with the direction term at once, and they differ.
    n = v.shape[2]
    rng = np.random.default_rng(3)
    starts = rng.integers(0, n, size=STARTS)
    cost_blend, cost_direct, differ = [], [], 0
    for d in range(v.shape[0]):
        for s in starts:
            with_blend = _rollout(arrays, alpha, blend, s, d, blend)
            direct = _rollout(arrays, alpha, 0, s, d, blend)
            cost_blend.append(_path_cost(arrays, with_blend))
            cost_direct.append(_path_cost(arrays, direct))
            differ += not np.array_equal(with_blend, direct)
            # The blend choices are exactly the argmin of C + alpha V^{n-1}.
            for step, (i, j) in enumerate(zip(with_blend[:-1], with_blend[1:])):
                level = blend - step
                tj, tc = _successors(arrays, i)
                f = tc + alpha * v[d, level - 1, tj]
                assert j == tj[np.argmin(f)]
    assert np.mean(cost_blend) < np.mean(cost_direct)
    assert differ >= 0.05 * len(cost_blend)


def _path_cost(arrays, path):
    total = 0.0
    for i, j in zip(path[:-1], path[1:]):
        tj, tc = _successors(arrays, i)
        total += float(tc[list(tj).index(j)])
    return total


def test_build_is_deterministic(fish_sprites, fish_built, tmp_path):
    again = build_bundle(fish_sprites, BuildOptions(), source="fish.sprites", progress=False)
    assert again.meta == fish_built.meta
    for name, arr in fish_built.arrays.items():
        np.testing.assert_array_equal(again.arrays[name], arr, err_msg=name)
    a = fish_built.save(tmp_path / "a.vsb")
    b = again.save(tmp_path / "b.vsb")
    assert a.read_bytes() == b.read_bytes()


def test_bundle_records_follow_the_sprites(fish_sprites, fish_built, tmp_path):
    path = fish_built.save(tmp_path / "fish.vsb")
    bundle = load_bundle(path)
    src = bundle.source_index
    assert (np.diff(src) > 0).all()
    np.testing.assert_array_equal(bundle.tiles, fish_sprites.tiles[src])
    np.testing.assert_array_equal(bundle.velocity, fish_sprites.velocity[src])
    np.testing.assert_array_equal(bundle.frame, fish_sprites.frame[src])
    # run[k+1] == run[k] exactly when sprite k+1 followed sprite k in the footage.
    same_run = bundle.run[1:] == bundle.run[:-1]
    followed = (src[1:] == src[:-1] + 1) & fish_sprites.next_in_run()[src[:-1]]
    np.testing.assert_array_equal(same_run, followed)
    # ... and then k -> k+1 is an edge, with cost 0.
    for k in np.flatnonzero(same_run)[:200]:
        tj, tc = bundle.successors(k)
        assert k + 1 in tj and tc[list(tj).index(k + 1)] == 0
    # Opaque bounds.
    k = 123
    ys, xs = np.nonzero(bundle.tiles[k, ..., 3])
    assert tuple(bundle.tile_bounds[k]) == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    assert bundle.meta["blend_frames"] == 5 and bundle.directions.shape == (8,)
    np.testing.assert_allclose(bundle.directions, np.arange(8) * np.pi / 4, atol=1e-6)


@pytest.mark.parametrize("window", [2])
def test_binomial_window_builds_a_steerable_bundle(fish_sprites, window):
    built = build_bundle(fish_sprites, BuildOptions(window=window), progress=False)
    stats = built.meta["stats"]
    assert stats["scc_fraction"] > 0.5 and stats["mean_successors"] > 1.5
    assert built.meta["options"]["window"] == window
