"""Random play: Monte Carlo walks over the transition graph, and the free-play policy."""

from __future__ import annotations

import numpy as np


def free_play_values(problem) -> np.ndarray:
    """Future cost of free play per animation node, ``V[sprite]`` from the bundle.

    Backward nodes get their sprite's value plus a large margin, so free play
    (and the continuation of shortened sequences) returns to forward playback.
    """
    g = problem.graph
    value = np.asarray(problem.bundle.value_free, dtype=np.float64)[g.sprite]
    return value + np.where(g.backward, 1e6 * problem.unit, 0.0)


def continuation(problem) -> np.ndarray:
    """The greedy free-play successor of every node: ``argmin_j C[i->j] + alpha V[j]``."""
    g = problem.graph
    f = g.cost + problem.bundle.alpha * free_play_values(problem)[g.target]
    src = g.sources()
    order = np.lexsort((np.arange(f.shape[0]), f, src))
    first = np.ones(order.shape[0], dtype=bool)
    first[1:] = src[order][1:] != src[order][:-1]
    nxt = np.empty(g.n_nodes, dtype=np.int64)
    nxt[src[order][first]] = g.target[order][first]
    return nxt


def random_walks(problem, i: int, samples: int, rng, temperature: float = 1.0) -> np.ndarray:
    """``samples`` random sequences of sprite ``i``, ``(samples, n)`` nodes.

    Each step draws edge ``i -> j`` with probability ``∝ exp(-F / (sigma T))``,
    ``F = C[i->j] + alpha V[j]`` (the runtime's free play, forward only), all
    samples at once (Gumbel-max over each sample's out-edges). A free start draws
    a forward node uniformly.
    """
    g = problem.graph
    n = problem.n
    sigma = max(float(problem.bundle.sigma) * float(temperature), 1e-12)
    value = free_play_values(problem)
    f = g.cost + problem.bundle.alpha * value[g.target]
    f = np.where(g.backward[g.target] | g.backward[g.sources()], np.inf, f)
    offsets, target = g.offsets, g.target
    out = np.empty((samples, n), dtype=np.int64)
    if problem.start_nodes[i] >= 0:
        out[:, 0] = problem.start_nodes[i]
    else:
        out[:, 0] = rng.integers(0, g.n_sprites, size=samples)
    for t in range(1, n):
        cur = out[:, t - 1]
        deg = offsets[cur + 1] - offsets[cur]
        owner = np.repeat(np.arange(samples), deg)
        within = np.arange(owner.shape[0]) - np.repeat(np.cumsum(deg) - deg, deg)
        edge = np.repeat(offsets[cur], deg) + within
        fe = f[edge]
        # Subtract each sample's minimum before scaling, as the runtime does.
        starts = np.cumsum(deg) - deg
        fmin = np.minimum.reduceat(fe, starts)
        score = -(fe - fmin[owner]) / sigma + rng.gumbel(size=fe.shape[0])
        score = np.where(np.isfinite(fe), score, -np.inf)
        best = np.maximum.reduceat(score, starts)
        hit = score == best[owner]
        # The first maximal edge of each sample.
        idx = np.flatnonzero(hit)
        first = np.ones(idx.shape[0], dtype=bool)
        first[1:] = owner[idx][1:] != owner[idx][:-1]
        out[owner[idx[first]], t] = target[edge[idx[first]]]
    return out


def random_play(problem, evaluator, i, others, planned, samples: int, rng,
                temperature: float = 1.0):
    """The cheapest of ``samples`` random walks of sprite ``i``: ``(sequence, cost)``."""
    walks = random_walks(problem, i, samples, rng, temperature)
    costs = evaluator.cost(i, walks, others, planned)
    best = int(np.argmin(costs))
    return walks[best], float(costs[best])
