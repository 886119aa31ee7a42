"""Greedy rollouts over a bundle's tables, exactly as ``engine/bundle/FORMAT.md`` says.

For diagnostics (``vsprite inspect --plots``, build statistics); the runtime engine
has its own numba implementation (``vsprite.sim._step``, reading the tables in its
own layout and with its own additions: novelty, in-between tables, the trim).
``tests/engine/sim/test_sim_rollout_agreement.py`` pins that the two take the
same decisions under FORMAT.md's rule alone.
"""

from __future__ import annotations

import numpy as np


def padded_successors(offsets: np.ndarray, target: np.ndarray, cost: np.ndarray):
    """Out-edges as dense ``(N, max_degree)`` arrays: targets (-1 pad), costs (inf pad)."""
    degree = np.diff(offsets)
    n = degree.shape[0]
    width = int(degree.max()) if n else 0
    rows = np.repeat(np.arange(n), degree)
    cols = np.arange(target.shape[0]) - np.repeat(offsets[:-1], degree)
    tgt = np.full((n, width), -1, dtype=np.int64)
    cst = np.full((n, width), np.inf, dtype=np.float64)
    tgt[rows, cols] = target
    cst[rows, cols] = cost
    return tgt, cst


def greedy_rollouts(arrays: dict, alpha: float, blend_frames: int, direction: np.ndarray,
                    start: np.ndarray, steps: int) -> np.ndarray:
    """Walk the graph greedily from ``start`` under goal ``direction``, right after a switch.

    Parameters
    ----------
    arrays : dict
        Bundle arrays (``edge_offsets``, ``edge_target``, ``edge_cost``,
        ``direction_cost``, ``value_direction``, ``value_free``).
    alpha : float
        Discount.
    blend_frames : int
        The first ``blend_frames`` choices use the blend-in tables ``F^n``,
        ``n = blend_frames .. 1`` (no direction term), then ``F^0``.
    direction : ndarray of int, shape (W,)
        Direction index per walker; ``-1`` plays freely (``value_free``).
    start : ndarray of int, shape (W,)
        Start sprite per walker.
    steps : int
        Transitions to take.

    Returns
    -------
    ndarray, int64, shape (W, steps + 1)
        The sprites visited, starting with ``start``.
    """
    tgt, cst = padded_successors(arrays["edge_offsets"], arrays["edge_target"],
                                 arrays["edge_cost"])
    dcost = np.asarray(arrays["direction_cost"], dtype=np.float64)
    values = np.asarray(arrays["value_direction"], dtype=np.float64)
    free = np.asarray(arrays["value_free"], dtype=np.float64)
    direction = np.asarray(direction, dtype=np.int64)
    walkers = direction.shape[0]
    path = np.empty((walkers, steps + 1), dtype=np.int64)
    path[:, 0] = start
    current = np.asarray(start, dtype=np.int64).copy()
    is_free = direction < 0
    d = np.where(is_free, 0, direction)
    for step in range(steps):
        level = max(blend_frames - step, 0)
        succ = tgt[current]                         # (W, deg)
        valid = succ >= 0
        j = np.where(valid, succ, 0)
        if level > 0:
            future = values[d[:, None], level - 1, j]
            f = cst[current] + alpha * future
        else:
            f = cst[current] + dcost[d[:, None], j] + alpha * values[d[:, None], 0, j]
        f_free = cst[current] + alpha * free[j]
        f = np.where(is_free[:, None], f_free, f)
        f = np.where(valid, f, np.inf)
        current = succ[np.arange(walkers), np.argmin(f, axis=1)]
        path[:, step + 1] = current
    return path


def heading_error(velocity: np.ndarray, path: np.ndarray, theta: np.ndarray,
                  still_speed: float) -> np.ndarray:
    """Mean absolute heading error (radians) along each path, over moving sprites.

    Parameters
    ----------
    velocity : ndarray, shape (N, 2)
    path : ndarray of int, shape (W, S)
    theta : ndarray, shape (W,)
        Goal angle per path.
    still_speed : float
        Sprites slower than this are left out (no heading); a path with no moving
        sprite gets ``pi/2``.
    """
    v = np.asarray(velocity, dtype=np.float64)[path]          # (W, S, 2)
    heading = np.arctan2(v[..., 1], v[..., 0])
    err = np.abs(np.angle(np.exp(1j * (heading - np.asarray(theta)[:, None]))))
    moving = np.hypot(v[..., 0], v[..., 1]) >= still_speed
    total = np.where(moving, err, 0.0).sum(axis=1)
    count = moving.sum(axis=1)
    return np.where(count > 0, total / np.maximum(count, 1), np.pi / 2)
