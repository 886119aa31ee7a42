"""Video loops: a fixed-length sequence that plays seamlessly in any video player.

A backward jump ``s -> t`` (``t <= s``) is a *primitive loop*: play ``t .. s``
and jump back; its length is ``s - t + 1`` and its cost ``C[s->t]``. Primitive
loops whose ranges overlap combine into a *compound loop* (a multiset of them;
length and cost add). The best compound loop of every length up to ``L`` comes
from a dynamic programme over an ``L x P`` table (``P`` primitive loops):

    best[l, p] = min( cost_p                                  if l = len_p,
                      min_{l1 < l} best[l1, p] + g_p[l - l1] )
    g_p[m]     = min_{q overlapping p} best[m, q]

``best[l, p]`` is the cheapest loop of length ``l`` that contains ``p``; it
joins a loop holding ``p`` with a loop holding some ``q`` that overlaps ``p``
(which may be ``p`` again), so every entry is a connected set of ranges. This is
the table of Schödl et al. (``O(L^2 P^2)`` when written as a double minimum);
keeping ``g`` per row makes it ``O(L^2 P + L P^2)``.

Scheduling (SPEC section 8): start with the jump from the end of the range
(the latest source); removing a jump splits the rest into groups of overlapping
ranges; go on in the first (earliest) group with its latest-starting jump, which
starts after the current target; when a group is used up move to the next;
repeat. Every group touches the jump that split it, so its latest jump is
always reachable by playing forward, and groups lie left to right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from vsprite.errors import VspriteError


@dataclass
class PrimitiveLoops:
    """Backward jumps ``source -> target`` with their lengths and costs."""

    source: np.ndarray
    target: np.ndarray
    cost: np.ndarray

    @property
    def length(self) -> np.ndarray:
        return self.source - self.target + 1

    def __len__(self):
        return int(self.source.shape[0])


@dataclass
class VideoLoop:
    """A compound loop, scheduled.

    Attributes
    ----------
    jumps : ndarray, int64, shape (J, 2)
        The backward jumps ``(source, target)`` in playing order.
    jump_cost : ndarray, float64, shape (J,)
        Their costs ``C^p``.
    frames : ndarray, int64, shape (length,)
        One cycle: the frames in the order they are shown; after the last comes
        the first (through the last jump).
    step_cost : ndarray, float64, shape (length,)
        Cost of the step out of each position (0 for an original successor).
    """

    jumps: np.ndarray
    jump_cost: np.ndarray
    frames: np.ndarray
    step_cost: np.ndarray

    @property
    def length(self) -> int:
        return int(self.frames.shape[0])

    @property
    def cost(self) -> float:
        """Total cost of the loop's jumps."""
        return float(self.jump_cost.sum())


def primitive_loops(target: np.ndarray, cost: np.ndarray, max_length: int, limit: int
                    ) -> PrimitiveLoops:
    """The cheapest ``limit`` backward jumps of length ``<= max_length`` among candidates.

    Parameters
    ----------
    target, cost : ndarray, shape (N, k)
        Candidate successors (``vsprite.precompute.costs.Candidates``, ``-1``/``inf`` padded),
        costs already raised to ``p``.
    """
    n, k = target.shape
    source = np.repeat(np.arange(n, dtype=np.int64), k).reshape(n, k)
    ok = (target >= 0) & np.isfinite(cost) & (target <= source)
    ok &= (source - target + 1) <= max_length
    s, t, c = source[ok], target[ok].astype(np.int64), cost[ok].astype(np.float64)
    order = np.lexsort((t, s, c))[:limit]
    order = order[np.lexsort((t[order], s[order]))]   # stable, readable order: by range
    return PrimitiveLoops(s[order], t[order], c[order])


@njit(cache=True, parallel=True)
def _overlaps(start, end):
    p = start.shape[0]
    out = np.zeros((p, p), dtype=np.bool_)
    for a in prange(p):
        for b in range(p):
            out[a, b] = start[b] <= end[a] and start[a] <= end[b]
    return out


@njit(cache=True, parallel=True)
def _row(l, lengths, costs, best, g, g_arg, split, partner):
    p_count = lengths.shape[0]
    for p in prange(p_count):
        value = np.inf
        s = -1
        q = -1
        if lengths[p] == l:
            value = costs[p]
            s = 0
        for l1 in range(1, l):
            a = best[l1, p]
            if a == np.inf:
                continue
            c = a + g[l - l1, p]
            if c < value:
                value = c
                s = l1
                q = g_arg[l - l1, p]
        best[l, p] = value
        split[l, p] = s
        partner[l, p] = q


@njit(cache=True, parallel=True)
def _neighbour_min(l, best, overlap, g, g_arg):
    p_count = best.shape[1]
    for p in prange(p_count):
        value = np.inf
        arg = -1
        for q in range(p_count):
            if overlap[p, q] and best[l, q] < value:
                value = best[l, q]
                arg = q
        g[l, p] = value
        g_arg[l, p] = arg


def compound_loop_table(loops: PrimitiveLoops, max_length: int):
    """The ``(L+1) x P`` dynamic-programming table of best compound loops.

    Returns
    -------
    best : ndarray, float64, shape (L+1, P)
        ``best[l, p]``: least cost of a loop of length ``l`` containing ``p``
        (``inf`` if none).
    split, partner : ndarray, int64, shape (L+1, P)
        Back-pointers: ``split = 0`` means the primitive loop alone; otherwise the
        loop is ``(split, p)`` joined with ``(l - split, partner)``.
    """
    p_count = len(loops)
    size = int(max_length) + 1
    lengths = np.ascontiguousarray(loops.length, dtype=np.int64)
    costs = np.ascontiguousarray(loops.cost, dtype=np.float64)
    best = np.full((size, p_count), np.inf)
    g = np.full((size, p_count), np.inf)
    g_arg = np.full((size, p_count), -1, dtype=np.int64)
    split = np.full((size, p_count), -1, dtype=np.int64)
    partner = np.full((size, p_count), -1, dtype=np.int64)
    overlap = _overlaps(np.ascontiguousarray(loops.target), np.ascontiguousarray(loops.source))
    for l in range(1, size):
        _row(l, lengths, costs, best, g, g_arg, split, partner)
        _neighbour_min(l, best, overlap, g, g_arg)
    return best, split, partner


def loop_members(split: np.ndarray, partner: np.ndarray, length: int, column: int) -> list[int]:
    """The primitive loops (with repeats) of table entry ``(length, column)``."""
    out = []
    stack = [(int(length), int(column))]
    while stack:
        l, p = stack.pop()
        s = int(split[l, p])
        if s == 0:
            out.append(p)
        elif s < 0:
            raise ValueError(f"table entry ({l}, {p}) holds no loop")
        else:
            stack.append((l - s, int(partner[l, p])))
            stack.append((s, p))
    return sorted(out)


def _groups(ranges: list[tuple[int, int]]) -> list[list[int]]:
    """Indices of ``ranges`` (``(target, source)``) grouped by overlap, left to right."""
    order = sorted(range(len(ranges)), key=lambda k: (ranges[k][0], ranges[k][1]))
    groups: list[list[int]] = []
    reach = None
    for k in order:
        t, s = ranges[k]
        if groups and t <= reach:
            groups[-1].append(k)
            reach = max(reach, s)
        else:
            groups.append([k])
            reach = s
    return groups


def schedule_jumps(jumps: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Order backward jumps ``(source, target)`` into a playable cycle (module notes).

    Raises
    ------
    ValueError
        If the ranges do not overlap into one connected loop.
    """
    ranges = [(int(t), int(s)) for s, t in jumps]
    if len(_groups(ranges)) != 1:
        raise ValueError("the jumps' ranges do not overlap into one loop")
    out: list[tuple[int, int]] = []
    # Each task: a list of range indices still to schedule, processed in order.
    stack: list[list[int]] = [list(range(len(ranges)))]
    while stack:
        group = stack.pop()
        if not group:
            continue
        # The latest-starting jump of the group (ties: the longest, then the index).
        first = max(group, key=lambda k: (ranges[k][1], -ranges[k][0], -k))
        t, s = ranges[first]
        out.append((s, t))
        rest = [k for k in group if k != first]
        sub = _groups([ranges[k] for k in rest])
        # Groups left to right: push in reverse so the first group is done first.
        for members in reversed(sub):
            stack.append([rest[m] for m in members])
    return out


def loop_sequence(ordered: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """One cycle of frames: from the last jump's target forward to each source in turn.

    Returns
    -------
    frames : ndarray, int64
    jump_at : ndarray, int64
        Position in ``frames`` after which each jump of ``ordered`` is taken.
    """
    frames = []
    jump_at = []
    position = ordered[-1][1]
    count = 0
    for s, t in ordered:
        if s < position:
            raise ValueError(f"jump {s}->{t} cannot be reached from frame {position}")
        frames.append(np.arange(position, s + 1))
        count += s + 1 - position
        jump_at.append(count - 1)
        position = t
    return np.concatenate(frames), np.array(jump_at, dtype=np.int64)


def find_loop(loops: PrimitiveLoops, max_length: int, cost_of=None) -> VideoLoop:
    """The best compound loop of length at most ``max_length``, scheduled.

    "Best" is the least cost per frame of the cycle (total jump cost / length):
    of two loops with equally good jumps, the longer repeats less often, and a
    loop with more jumps must have better ones to win.

    Parameters
    ----------
    loops : PrimitiveLoops
    max_length : int
    cost_of : callable, optional
        ``cost_of(source, target) -> cost`` for the step costs (default: the
        primitive loops' own costs).

    Raises
    ------
    VspriteError
        If no loop of that length exists.
    """
    if len(loops) == 0:
        raise VspriteError("no backward jump to build a video loop from (the clip may be "
                           "too short or too varied; try a larger --top-k or --local-window 0)")
    best, split, partner = compound_loop_table(loops, max_length)
    per_frame = np.full_like(best, np.inf)
    per_frame[1:] = best[1:] / np.arange(1, best.shape[0], dtype=np.float64)[:, None]
    if not np.isfinite(per_frame).any():
        raise VspriteError(f"no video loop of at most {max_length} frames (the shortest "
                           f"primitive loop has {int(loops.length.min())}); raise --max-length")
    flat = int(np.argmin(per_frame))  # ties: the shortest length, then the first column
    length, column = divmod(flat, best.shape[1])
    members = loop_members(split, partner, length, column)
    jumps = [(int(loops.source[m]), int(loops.target[m])) for m in members]
    ordered = schedule_jumps(jumps)
    frames, jump_at = loop_sequence(ordered)
    lookup = {}
    for m in members:
        lookup[(int(loops.source[m]), int(loops.target[m]))] = float(loops.cost[m])
    jump_cost = np.array([lookup[j] if cost_of is None else float(cost_of(*j))
                          for j in ordered])
    step_cost = np.zeros(frames.shape[0])
    step_cost[jump_at] = jump_cost
    assert frames.shape[0] == length, (frames.shape[0], length)
    return VideoLoop(np.array(ordered, dtype=np.int64).reshape(-1, 2), jump_cost,
                     frames.astype(np.int64), step_cost)
