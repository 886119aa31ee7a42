"""The greedy choice, decided ahead for every (level, sprite, direction).

Read by the step (``vsprite.sim._step``) instead of comparing every out-edge when
the temperature is 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

#: Segments of ``w`` per (level, sprite, direction) in the choice table.
CHOICE_SEGMENTS = 3
#: Columns of ``choice_e[n, i, a, :]``: the cheapest edge at ``w = 0`` exactly,
#: at ``w = 1`` exactly, then the first of ``CHOICE_SEGMENTS`` segments' edges,
#: then the number of segments (0: compare the edges instead).
CHOICE_AT_ZERO = 0
CHOICE_AT_ONE = 1
CHOICE_FIRST_SEGMENT = 2
CHOICE_COUNT = CHOICE_FIRST_SEGMENT + CHOICE_SEGMENTS


@njit(cache=True)
def max_out_degree(edge_offsets):
    """The largest out-degree of a CSR graph, at least 1. (A loop, not
    ``np.diff``: numba's ``np.diff`` and its error path took 2.4 s to compile,
    more than half of ``choice_tables``' own first compile.)"""
    most = 1
    for i in range(edge_offsets.shape[0] - 1):
        most = max(most, edge_offsets[i + 1] - edge_offsets[i])
    return most


@njit(cache=True)
def choice_tables(edge_offsets, edge_target, edge_cost, future, free_future):
    """The greedy choice, decided ahead for every (level, sprite, direction).

    With ``b = a + 1`` (cyclically), the future cost of out-edge ``e`` of sprite
    ``i`` at level ``n`` and weight ``w`` is ``F_e(w) = c_e + (1 - w) A_e + w B_e``
    (``A``, ``B``: ``future[n, target, a]`` and ``[.., b]``), a line in ``w``, so the
    cheapest edge as ``w`` runs from 0 to 1 is the lower envelope of a few lines:
    a few segments. Returns

    - ``choice_w[n, i, a, :]``: the weights at which the envelope's segments end
      (2.0 past the last);
    - ``choice_e[n, i, a, :]``: as offsets from the sprite's first edge, the
      cheapest edge at ``w = 0`` exactly, at ``w = 1`` exactly, then of each
      segment, then the number of segments (0: more than ``CHOICE_SEGMENTS``, or
      more than 255 edges; the step then compares the edges itself);
    - ``free_best[i]``: the cheapest edge in free play (an edge index).

    Equal costs go to the first edge, as in the step's own loop; only a weight
    within rounding of a segment's end may pick the other of two edges that are
    then equally cheap.
    """
    n_levels, n_sprites, n_dir = future.shape
    choice_w = np.full((n_levels, n_sprites, n_dir, CHOICE_SEGMENTS - 1), 2.0, np.float32)
    choice_e = np.zeros((n_levels, n_sprites, n_dir, CHOICE_COUNT + 1), np.uint8)
    free_best = np.empty(n_sprites, np.int64)
    alpha = np.empty(max_out_degree(edge_offsets), np.float64)
    beta = np.empty_like(alpha)
    at_one = np.empty_like(alpha)
    for i in range(n_sprites):
        e0 = edge_offsets[i]
        m = edge_offsets[i + 1] - e0
        best = e0
        best_f = np.inf
        for e in range(e0, e0 + m):
            f = edge_cost[e] + free_future[edge_target[e]]
            if f < best_f:
                best_f = f
                best = e
        free_best[i] = best
        if m > 255:
            continue  # (segment counts stay 0)
        for level in range(n_levels):
            for a in range(n_dir):
                b = a + 1 if a + 1 < n_dir else 0
                for q in range(m):
                    j = edge_target[e0 + q]
                    c = np.float64(edge_cost[e0 + q])
                    alpha[q] = c + np.float64(future[level, j, a])   # F at w = 0
                    at_one[q] = c + np.float64(future[level, j, b])  # F at w = 1
                    beta[q] = at_one[q] - alpha[q]
                # At w = 0 and w = 1 exactly: the first of the cheapest.
                q0 = 0
                q1 = 0
                for q in range(1, m):
                    if alpha[q] < alpha[q0]:
                        q0 = q
                    if at_one[q] < at_one[q1]:
                        q1 = q
                choice_e[level, i, a, CHOICE_AT_ZERO] = q0
                choice_e[level, i, a, CHOICE_AT_ONE] = q1
                # Just past w = 0: the lowest line, then the one falling fastest,
                # then the first.
                cur = 0
                for q in range(1, m):
                    if (alpha[q] < alpha[cur]
                            or (alpha[q] == alpha[cur] and beta[q] < beta[cur])):
                        cur = q
                choice_e[level, i, a, CHOICE_FIRST_SEGMENT] = cur
                n_seg = 1
                w_cur = 0.0
                while True:
                    # The next line to cross below the current one, before w = 1.
                    nxt = -1
                    w_next = 1.0
                    for q in range(m):
                        if beta[q] < beta[cur]:
                            wx = max((alpha[q] - alpha[cur]) / (beta[cur] - beta[q]), w_cur)
                            if wx < w_next or (nxt >= 0 and wx == w_next
                                               and beta[q] < beta[nxt]):
                                w_next = wx
                                nxt = q
                    if nxt < 0:
                        break
                    if n_seg == CHOICE_SEGMENTS:
                        n_seg = 0  # too many: the step compares the edges itself
                        break
                    choice_w[level, i, a, n_seg - 1] = w_next
                    choice_e[level, i, a, CHOICE_FIRST_SEGMENT + n_seg] = nxt
                    n_seg += 1
                    cur = nxt
                    w_cur = w_next
                choice_e[level, i, a, CHOICE_COUNT] = n_seg
    return choice_w, choice_e, free_best
