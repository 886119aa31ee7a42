"""Kernels of the future-cost equations, shared by the build and the runtime.

``vsprite build`` solves the direction and free-play tables with them
(``vsprite.precompute.graph``), and the engine solves the extra in-between direction
tables of a bundle at load with the same code (``vsprite.sim``), so the two can
never drift apart. Graphs are CSR edge lists: node ``i``'s edges are
``offsets[i]:offsets[i + 1]`` with ``target`` and ``cost`` per edge.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)


@njit(cache=True, parallel=True)
def backup(offsets, target, cost, node_cost, alpha, v_in, v_out):
    """One Bellman backup: ``v_out[i] = min_e cost[e] + node_cost[j] + alpha v_in[j]``."""
    n = offsets.shape[0] - 1
    for i in prange(n):
        best = np.inf
        for e in range(offsets[i], offsets[i + 1]):
            j = target[e]
            f = cost[e] + node_cost[j] + alpha * v_in[j]
            if f < best:
                best = f
        v_out[i] = best


@njit(cache=True)
def evaluate_policy(succ, step_cost, alpha, v, state, path):
    """Exact values of a deterministic policy: ``v[i] = step_cost[i] + alpha v[succ[i]]``."""
    n = succ.shape[0]
    state[:] = 0          # 0 new, 1 on the current walk, 2 done
    where = np.empty(n, dtype=np.int64)
    for s in range(n):
        if state[s] != 0:
            continue
        length = 0
        u = s
        while state[u] == 0:
            state[u] = 1
            where[u] = length
            path[length] = u
            length += 1
            u = succ[u]
        if state[u] == 1:
            # The walk closed a cycle path[p:length]; its first node's value is a
            # geometric sum around the cycle.
            p = where[u]
            acc = 0.0
            power = 1.0
            for t in range(p, length):
                acc += power * step_cost[path[t]]
                power *= alpha
            v[u] = acc / (1.0 - power)
            state[u] = 2
            for t in range(length - 1, p, -1):
                x = path[t]
                v[x] = step_cost[x] + alpha * v[succ[x]]
                state[x] = 2
            length = p
        for t in range(length - 1, -1, -1):
            x = path[t]
            v[x] = step_cost[x] + alpha * v[succ[x]]
            state[x] = 2


@njit(cache=True)
def policy_iteration(offsets, target, cost, node_cost, alpha, v, max_rounds):
    """Policy iteration in place on ``v``; returns (rounds, settled)."""
    n = offsets.shape[0] - 1
    choice = np.empty(n, dtype=np.int64)      # chosen edge per node
    succ = np.empty(n, dtype=np.int64)
    step_cost = np.empty(n, dtype=np.float64)
    state = np.zeros(n, dtype=np.int8)
    path = np.empty(n, dtype=np.int64)
    # First policy: greedy with respect to the starting values.
    for i in range(n):
        best = np.inf
        arg = offsets[i]
        for e in range(offsets[i], offsets[i + 1]):
            f = cost[e] + node_cost[target[e]] + alpha * v[target[e]]
            if f < best:
                best = f
                arg = e
        choice[i] = arg
    rounds = 0
    while rounds < max_rounds:
        rounds += 1
        for i in range(n):
            e = choice[i]
            succ[i] = target[e]
            step_cost[i] = cost[e] + node_cost[target[e]]
        evaluate_policy(succ, step_cost, alpha, v, state, path)
        changed = 0
        for i in range(n):
            e0 = choice[i]
            current = cost[e0] + node_cost[target[e0]] + alpha * v[target[e0]]
            best = current
            arg = e0
            for e in range(offsets[i], offsets[i + 1]):
                f = cost[e] + node_cost[target[e]] + alpha * v[target[e]]
                if f < best:
                    best = f
                    arg = e
            # Switch only on a real improvement, so rounding cannot make it cycle.
            if arg != e0 and best < current - 1e-12 * (abs(current) + 1e-300):
                choice[i] = arg
                changed += 1
        if changed == 0:
            return rounds, True
    return rounds, False


def solve_table(offsets, target, cost, node_cost, alpha: float, v, levels: int) -> np.ndarray:
    """One direction's table and its blend-in levels, ``(levels, N)`` float64.

    Level 0 solves ``V = min_e cost[e] + node_cost[j] + alpha V[j]`` by policy
    iteration from ``v`` (a good start makes it quick); Jacobi backups finish it on
    the rare graph where 200 rounds did not settle. Level ``n`` is one backup of
    level ``n - 1`` with no node cost (FORMAT.md: ``value_direction``).
    """
    v = np.array(v, np.float64)
    _, settled = policy_iteration(offsets, target, cost, node_cost, alpha, v, 200)
    if not settled:
        out = np.empty_like(v)
        for _ in range(10_000):
            backup(offsets, target, cost, node_cost, alpha, v, out)
            if np.max(np.abs(out - v)) <= 1e-9 * (1.0 + np.max(np.abs(v))):
                v[:] = out
                break
            v[:] = out
    table = np.empty((levels, len(v)))
    table[0] = v
    no_node_cost = np.zeros(len(v))
    for level in range(1, levels):
        backup(offsets, target, cost, no_node_cost, alpha, table[level - 1], table[level])
    return table
