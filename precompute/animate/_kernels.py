"""Numba kernels of the searches: path progress, sequence smoothness, candidate paths."""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)


# ------------------------------------------------------------------- path progress

@njit(cache=True, inline="always")
def _project(points, spacing, back, fwd, x, y, s):
    """Nearest point to ``(x, y)`` on the curve samples within ``[s - back, s + fwd]``.

    Returns ``(distance, arc length of the nearest point, segment index)``.
    """
    n_seg = points.shape[0] - 1
    lo = int((s - back) / spacing)
    if lo < 0:
        lo = 0
    hi = int((s + fwd) / spacing) + 1
    if hi > n_seg - 1:
        hi = n_seg - 1
    if lo > hi:
        lo = hi
    best = np.inf
    best_s = s
    best_k = lo
    for k in range(lo, hi + 1):
        ax = points[k, 0]
        ay = points[k, 1]
        dx = points[k + 1, 0] - ax
        dy = points[k + 1, 1] - ay
        dd = dx * dx + dy * dy
        px = x - ax
        py = y - ay
        u = (px * dx + py * dy) / dd if dd > 0.0 else 0.0
        if u < 0.0:
            u = 0.0
        elif u > 1.0:
            u = 1.0
        rx = px - u * dx
        ry = py - u * dy
        d2 = rx * rx + ry * ry
        if d2 < best:
            best = d2
            best_s = (k + u) * spacing
            best_k = k
    return np.sqrt(best), best_s, best_k


@njit(cache=True)
def path_step(points, spacing, back, fwd, pos, progress, dist, new_progress, segment):
    """One step of the untimed path constraint for ``M`` states (beam search).

    ``progress`` is each state's arc length so far; the new progress is the arc
    length of the nearest curve point near it, never less than before.
    """
    for m in range(pos.shape[0]):
        d, s_new, k = _project(points, spacing, back, fwd, pos[m, 0], pos[m, 1], progress[m])
        dist[m] = d
        new_progress[m] = s_new if s_new > progress[m] else progress[m]
        segment[m] = k


@njit(cache=True)
def path_scan(points, spacing, back, fwd, pos, t0, t1, dist, progress, segment):
    """The untimed path constraint along whole sequences ``pos (C, n, 2)``.

    Progress starts at 0 at step ``t0`` and is tracked through ``t1`` (inclusive);
    outputs are ``(C, n)`` and are left untouched outside ``t0..t1``.
    """
    for c in range(pos.shape[0]):
        s = 0.0
        for t in range(t0, t1 + 1):
            d, s_new, k = _project(points, spacing, back, fwd, pos[c, t, 0], pos[c, t, 1], s)
            if s_new > s:
                s = s_new
            dist[c, t] = d
            progress[c, t] = s
            segment[c, t] = k


# --------------------------------------------------------------- sequence smoothness

@njit(cache=True)
def edge_costs(offsets, target, cost, nodes, out):
    """Cost of each step ``nodes[c, t-1] -> nodes[c, t]`` into ``out[c, t]`` (inf if
    there is no such edge; ``out[c, 0] = 0``). Parallel edges: the cheapest."""
    for c in range(nodes.shape[0]):
        out[c, 0] = 0.0
        for t in range(1, nodes.shape[1]):
            a = nodes[c, t - 1]
            b = nodes[c, t]
            best = np.inf
            for k in range(offsets[a], offsets[a + 1]):
                if target[k] == b and cost[k] < best:
                    best = cost[k]
            out[c, t] = best


# ------------------------------------------------------------ hill-climbing candidates

@njit(cache=True)
def replacement_candidates(seq, k, l, mode, tables, next_node, marks, max_out):
    """Candidate sequences replacing part of ``seq`` through the path tables.

    ``mode`` 0: the inside of ``seq[k..l]`` through every middle node
    ``t in F(seq[k]) and B(seq[l])``; 1: the prefix ``seq[0..l]`` through every
    ``t in B(seq[l])`` (t becomes the first node); 2: the suffix ``seq[k..]``
    through every ``t in F(seq[k])`` (the sequence then continues from t by
    ``next_node``). Sequences that come out longer than ``seq`` are cut, shorter
    ones continue by ``next_node``. ``marks`` is scratch of one int per node, all
    -1, and is left so. Returns ``(C, n)`` candidates (at most ``max_out``; those
    identical to ``seq`` are skipped).
    """
    (fwd_nodes, fwd_parent, fwd_hops, bwd_nodes, bwd_parent, bwd_hops) = tables
    n = seq.shape[0]
    size = fwd_nodes.shape[1]
    out = np.empty((max_out, n), np.int64)
    count = 0
    buf = np.empty(2 * (n + size + 2), np.int64)
    a = seq[k]
    b = seq[l]
    if mode == 0:
        for q in range(size):
            node = fwd_nodes[a, q]
            if node < 0:
                break
            marks[node] = q
    for q in range(size):
        if count >= max_out:
            break
        if mode == 0:
            t = bwd_nodes[b, q]
            if t < 0:
                break
            fq = marks[t]
            if fq < 0:
                continue
            bq = q
        elif mode == 1:
            t = bwd_nodes[b, q]
            if t < 0:
                break
            fq = -1
            bq = q
        else:
            t = fwd_nodes[a, q]
            if t < 0:
                break
            fq = q
            bq = -1
        # Assemble: prefix, forward path a..t, backward path t..b (without t), suffix.
        m = 0
        if mode != 1:
            for i in range(k):
                buf[m] = seq[i]
                m += 1
            hops = fwd_hops[a, fq]
            start = m
            m += hops + 1
            pos = fq
            j = m - 1
            while pos >= 0:
                buf[j] = fwd_nodes[a, pos]
                pos = fwd_parent[a, pos]
                j -= 1
            if j != start - 1:  # corrupt table; skip
                continue
        if mode != 2:
            pos = bq
            if mode == 0:
                pos = bwd_parent[b, pos]  # t is already in place
            while pos >= 0:
                if m >= buf.shape[0]:
                    break
                buf[m] = bwd_nodes[b, pos]
                pos = bwd_parent[b, pos]
                m += 1
            for i in range(l + 1, n):
                if m >= buf.shape[0]:
                    break
                buf[m] = seq[i]
                m += 1
        # Cut or extend to n.
        same = True
        for i in range(n):
            if i < m:
                v = buf[i]
            else:
                v = next_node[out[count, i - 1]]
            out[count, i] = v
            if v != seq[i]:
                same = False
        if not same:
            count += 1
    if mode == 0:
        for q in range(size):
            node = fwd_nodes[a, q]
            if node < 0:
                break
            marks[node] = -1
    return out[:count]
