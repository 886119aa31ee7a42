"""Future costs over a CSR graph: value iteration, direction tables, blend-in tables.

All tables are per-node values ``V[i] = min over i's edges e = i->j of F[e]`` with

    F[e] = cost[e] + node_cost[j] + alpha * V[j]

(``node_cost`` is the direction term ``delta * d(angle(v_j), theta)``, or zero for
free play). Storing ``V`` instead of ``F`` per edge is enough, since ``F`` is
recomputed from it at run time (``engine/bundle/FORMAT.md``).

Solving ``V = T V`` (the Bellman operator ``T``): plain Jacobi sweeps contract by
only ``alpha = 0.99`` per sweep. We use policy iteration instead, which is exact
for this deterministic problem: fix the greedy choice of every node, solve that
policy's values exactly (each node follows one successor, so the walk ends in a
cycle whose value is a geometric sum; then the trees hanging off the cycle), make
the choices greedy again, and repeat until no choice changes. Each round costs
``O(E)``; a few dozen rounds suffice on sprite graphs. Gauss-Seidel sweeps in
reverse node order (an original successor ``i+1`` is updated before ``i``, so a
whole run's zero-cost chain propagates in one sweep) are kept as a fallback and
as an independent check. The returned residual is ``max_i |V[i] - (T V)[i]|``,
evaluated by a separate Jacobi backup; the error of ``V`` is at most
``residual / (1 - alpha)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from vsprite.sim.policy import backup as _backup
from vsprite.sim.policy import policy_iteration as _policy_iteration

from ._edges import EdgeList


@dataclass
class ValueResult:
    """A solved value table.

    Attributes
    ----------
    value : ndarray, float64, shape (N,)
        ``V[i] = min_e F[e]``.
    residual : float
        Bellman residual ``max_i |V - T V|`` (float64).
    iterations : int
        Policy-iteration rounds plus Gauss-Seidel sweeps used.
    """

    value: np.ndarray
    residual: float
    iterations: int


def bellman_backup(edges: EdgeList, value: np.ndarray, alpha: float,
                   node_cost: np.ndarray | None = None) -> np.ndarray:
    """One Jacobi backup: ``(T V)[i] = min_e cost[e] + node_cost[j] + alpha V[j]``."""
    nc = _node_cost(edges, node_cost)
    out = np.empty(edges.n_nodes, dtype=np.float64)
    _backup(edges.offsets, edges.target, edges.cost, nc, float(alpha),
            np.asarray(value, dtype=np.float64), out)
    return out


def bellman_residual(edges: EdgeList, value: np.ndarray, alpha: float,
                     node_cost: np.ndarray | None = None) -> float:
    """``max_i |V[i] - (T V)[i]|``: zero exactly at the fixed point."""
    if edges.n_nodes == 0:
        return 0.0
    v = np.asarray(value, dtype=np.float64)
    return float(np.max(np.abs(bellman_backup(edges, v, alpha, node_cost) - v)))


def value_iteration(edges: EdgeList, alpha: float = 0.99, node_cost: np.ndarray | None = None,
                    tol: float = 1e-9, init: np.ndarray | None = None,
                    method: str = "policy", max_iterations: int = 100_000) -> ValueResult:
    """Solve ``V[i] = min_e cost[e] + node_cost[j] + alpha V[j]`` to tolerance ``tol``.

    Parameters
    ----------
    edges : EdgeList
        Every node needs at least one out-edge.
    alpha : float
        Discount in (0, 1).
    node_cost : ndarray, shape (N,), optional
        Cost charged on entering each node (the direction term); default 0.
    tol : float
        Absolute tolerance on the Bellman residual.
    init : ndarray, shape (N,), optional
        Starting values (Gauss-Seidel) or the values that pick the first policy.
    method : {"policy", "gauss-seidel"}
        Policy iteration (default; falls back to Gauss-Seidel sweeps if it has
        not settled after 200 rounds) or reverse-order Gauss-Seidel sweeps.
    max_iterations : int
        Cap on Gauss-Seidel sweeps.

    Returns
    -------
    ValueResult
    """
    if not (0.0 < alpha < 1.0):
        raise ValueError(f"alpha = {alpha} must be in (0, 1)")
    n = edges.n_nodes
    if n and (np.diff(edges.offsets) <= 0).any():
        raise ValueError("every node needs an out-edge")
    nc = _node_cost(edges, node_cost)
    v = np.zeros(n, dtype=np.float64) if init is None else np.array(init, dtype=np.float64)
    iterations = 0
    if method == "policy" and n:
        rounds, settled = _policy_iteration(edges.offsets, edges.target, edges.cost, nc,
                                            float(alpha), v, 200)
        iterations += rounds
        if settled and bellman_residual(edges, v, alpha, nc) <= tol:
            return ValueResult(v, bellman_residual(edges, v, alpha, nc), iterations)
    elif method not in ("policy", "gauss-seidel"):
        raise ValueError(f"unknown method {method!r}")
    if n:
        # Stop when a sweep moves no value by more than tol * (1 - alpha): then the
        # residual, checked below, is about tol.
        step = tol * (1.0 - alpha)
        while iterations < max_iterations:
            sweeps = _gauss_seidel(edges.offsets, edges.target, edges.cost, nc, float(alpha),
                                   v, step, min(1000, max_iterations - iterations))
            iterations += sweeps
            if bellman_residual(edges, v, alpha, nc) <= tol:
                break
    return ValueResult(v, bellman_residual(edges, v, alpha, nc), iterations)


def blend_in_values(edges: EdgeList, value0: np.ndarray, alpha: float, levels: int) -> np.ndarray:
    """Blend-in tables: ``V^n[i] = min_e cost[e] + alpha V^{n-1}[j]``, ``V^0 = value0``.

    Each level is one Bellman backup from the level below *without* the direction
    term: a creature that just changed goal takes ``n`` transitions judged only on
    smoothness before the direction term applies again.

    Returns
    -------
    ndarray, float64, shape (levels + 1, N)
        Row ``n`` is ``V^n``; row 0 is ``value0``.
    """
    n = edges.n_nodes
    out = np.empty((int(levels) + 1, n), dtype=np.float64)
    out[0] = value0
    zero = np.zeros(n, dtype=np.float64)
    for level in range(1, int(levels) + 1):
        _backup(edges.offsets, edges.target, edges.cost, zero, float(alpha), out[level - 1],
                out[level])
    return out


def direction_cost(velocity: np.ndarray, directions: np.ndarray, delta: float,
                   still_speed: float) -> np.ndarray:
    """The direction term ``delta * d(angle(v_j), theta)`` per direction and sprite.

    ``d`` is the absolute angle difference in ``[0, pi]``. A near-stationary
    sprite has no meaningful heading, so its ``d`` is blended towards ``pi/2``
    ("neither towards nor away"): ``d = s |angle(v) - theta| + (1 - s) pi/2`` with
    ``s = min(|v| / still_speed, 1)``. Standing still is thus cheaper than swimming
    away and dearer than swimming the right way.

    Parameters
    ----------
    velocity : ndarray, shape (N, 2)
        World units per frame, y up.
    directions : ndarray, shape (D,)
        Goal angles, radians, counter-clockwise from +x.
    delta : float
        Cost per radian.
    still_speed : float
        Speed at and above which the heading counts fully.

    Returns
    -------
    ndarray, float64, shape (D, N)
    """
    v = np.asarray(velocity, dtype=np.float64)
    theta = np.asarray(directions, dtype=np.float64)
    heading = np.arctan2(v[:, 1], v[:, 0])
    diff = np.abs(np.angle(np.exp(1j * (heading[None, :] - theta[:, None]))))
    speed = np.hypot(v[:, 0], v[:, 1])
    s = np.clip(speed / max(float(still_speed), 1e-12), 0.0, 1.0)[None, :]
    return float(delta) * (s * diff + (1.0 - s) * (np.pi / 2))


def compass_directions(count: int = 8) -> np.ndarray:
    """``count`` goal angles ``k 2 pi / count``, radians, counter-clockwise from east."""
    if count < 1:
        raise ValueError("need at least one direction")
    return np.arange(count, dtype=np.float64) * (2 * np.pi / count)


def _node_cost(edges: EdgeList, node_cost) -> np.ndarray:
    if node_cost is None:
        return np.zeros(edges.n_nodes, dtype=np.float64)
    nc = np.ascontiguousarray(node_cost, dtype=np.float64)
    if nc.shape != (edges.n_nodes,):
        raise ValueError("node_cost must have one entry per node")
    return nc


@njit(cache=True)
def _gauss_seidel(offsets, target, cost, node_cost, alpha, v, step, max_sweeps):
    """Reverse-order Gauss-Seidel sweeps in place until no value moves by > step."""
    n = offsets.shape[0] - 1
    sweeps = 0
    while sweeps < max_sweeps:
        sweeps += 1
        change = 0.0
        for i in range(n - 1, -1, -1):
            best = np.inf
            for e in range(offsets[i], offsets[i + 1]):
                j = target[e]
                f = cost[e] + node_cost[j] + alpha * v[j]
                if f < best:
                    best = f
            d = abs(best - v[i])
            if d > change:
                change = d
            v[i] = best
        if change <= step:
            break
    return sweeps
