"""Playing a video texture: which frame comes next, in each of the four modes.

Every mode is a small numba kernel that emits a run of output frames from a
state and a block of uniform random numbers (two per step, drawn from a seeded
NumPy generator), so the same seed gives the same playback however the steps
are grouped, and a batch of a million steps takes milliseconds.

random
    Monte Carlo sampling of the stored graph: from frame ``i`` draw edge
    ``e = i->j`` with probability ``∝ exp(-(edge_cost[e] + alpha value[j]) / sigma)``
    (normalised per frame, cumulative sum against a uniform number).
loop
    The stored loop cycle ``loop_frames``, over and over.
symmetric
    Play forward or backward through the original order and reverse at
    time-symmetric frames: at frame ``i`` with reversal probability ``q_i > 0``
    reverse with probability ``q_i``; a reversal lowers ``q_i`` by the increment,
    a pass raises it again (up to its largest value ``symmetry[i]``). The first and
    last frame always reverse.
hybrid
    Symmetric playback with the ordinary jumps of the graph added at the
    symmetry points: at a point that does not reverse, the next frame is drawn
    between "continue" (weight 1) and the point's jumps in the current direction
    of play (weight ``exp(-C/sigma)`` each): forward, the point's out-edges;
    backward, the edges into it taken in reverse (showing ``j`` after ``i`` while
    playing backward costs ``C[j->i]``).

Each step also records the direction of play after it and the cost of the
transition it makes (0 for the original successor and for reversals), which is
what cross-fading needs (:mod:`._compose`).
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ..errors import VspriteError

#: Steps generated per kernel call by :class:`TexturePlayer`.
DEFAULT_CHUNK = 1024


def edge_cdf(offsets: np.ndarray, target: np.ndarray, cost: np.ndarray, value: np.ndarray,
             alpha: float, sigma: float) -> np.ndarray:
    """Per-frame cumulative probabilities of the out-edges, float64, shape (E,).

    ``P[e] ∝ exp(-(F[e] - min F) / sigma)`` with ``F[e] = cost[e] + alpha value[j]``;
    subtracting the per-frame minimum keeps the exponentials in range. The last
    entry of every frame is exactly 1.
    """
    offsets = np.asarray(offsets, dtype=np.int64)
    n = offsets.shape[0] - 1
    e = int(offsets[-1])
    if e == 0:
        return np.zeros(0, dtype=np.float64)
    f = np.asarray(cost, dtype=np.float64) + float(alpha) * np.asarray(value, np.float64)[target]
    degree = np.diff(offsets)
    if (degree <= 0).any():
        raise VspriteError(f"frame {int(np.argmax(degree <= 0))} has no successor")
    source = np.repeat(np.arange(n), degree)
    low = np.minimum.reduceat(f, offsets[:-1])
    w = np.exp(-(f - low[source]) / float(sigma))
    c = np.cumsum(w)
    before = np.r_[0.0, c][offsets[:-1]]
    total = c[offsets[1:] - 1] - before
    cdf = (c - before[source]) / total[source]
    cdf[offsets[1:] - 1] = 1.0
    return cdf


def reverse_graph(offsets, target, cost, n: int):
    """CSR of the reversed graph: for each frame ``i``, the edges ``j -> i``."""
    offsets = np.asarray(offsets, dtype=np.int64)
    source = np.repeat(np.arange(n, dtype=np.int64), np.diff(offsets))
    order = np.lexsort((source, np.asarray(target)))
    rev_offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(np.asarray(target), minlength=n), out=rev_offsets[1:])
    return (rev_offsets, source[order].astype(np.int32),
            np.asarray(cost, dtype=np.float32)[order])


@njit(cache=True)
def _pick(cdf, a, b, u):
    e = a
    while e < b - 1 and cdf[e] < u:
        e += 1
    return e


@njit(cache=True)
def random_walk(offsets, target, cost, cdf, start, uniforms, seq, dirs, step_cost):
    """Emit ``len(uniforms)`` frames of random play from ``start``; return the next frame."""
    i = start
    for t in range(uniforms.shape[0]):
        seq[t] = i
        e = _pick(cdf, offsets[i], offsets[i + 1], uniforms[t, 0])
        j = target[e]
        dirs[t] = 1
        step_cost[t] = 0.0 if j == i + 1 else cost[e]
        i = j
    return i


@njit(cache=True)
def loop_walk(loop, loop_cost, position, count, seq, dirs, step_cost):
    """Emit ``count`` frames of the loop cycle from ``position``; return the next position."""
    m = loop.shape[0]
    p = position
    for t in range(count):
        seq[t] = loop[p]
        dirs[t] = 1
        step_cost[t] = loop_cost[p]
        p += 1
        if p == m:
            p = 0
    return p


@njit(cache=True)
def _is_point(i, n, qmax):
    """A symmetry point (the first and last frame only reverse where play would leave)."""
    return qmax[i] > 0.0 and 0 < i < n - 1


@njit(cache=True)
def _reverse_here(i, d, n, qmax, q, increment, u):
    """Whether play at frame ``i`` moving in direction ``d`` reverses; updates ``q``."""
    nxt = i + d
    if nxt < 0 or nxt >= n:
        return True
    if not _is_point(i, n, qmax):
        return False
    if u < q[i]:
        q[i] = max(q[i] - increment, 0.0)
        return True
    q[i] = min(q[i] + increment, qmax[i])
    return False


@njit(cache=True)
def symmetric_walk(n, qmax, q, increment, start, direction, uniforms, seq, dirs, step_cost):
    """Emit frames of symmetric playback; return the next ``(frame, direction)``."""
    i = start
    d = direction
    for t in range(uniforms.shape[0]):
        seq[t] = i
        if _reverse_here(i, d, n, qmax, q, increment, uniforms[t, 0]):
            d = -d
        dirs[t] = d
        step_cost[t] = 0.0
        i += d
    return i, d


@njit(cache=True)
def hybrid_walk(n, qmax, q, increment, start, direction, fwd_offsets, fwd_target, fwd_cost,
                bwd_offsets, bwd_target, bwd_cost, sigma, uniforms, seq, dirs, step_cost):
    """Symmetric playback plus, at the symmetry points, the graph's jumps in the direction
    of play."""
    i = start
    d = direction
    for t in range(uniforms.shape[0]):
        seq[t] = i
        step_cost[t] = 0.0
        if _reverse_here(i, d, n, qmax, q, increment, uniforms[t, 0]):
            d = -d
            dirs[t] = d
            i += d
            continue
        if not _is_point(i, n, qmax):
            dirs[t] = d
            i += d
            continue
        if d > 0:
            offsets, target, cost = fwd_offsets, fwd_target, fwd_cost
        else:
            offsets, target, cost = bwd_offsets, bwd_target, bwd_cost
        a, b = offsets[i], offsets[i + 1]
        # "Continue" has cost 0 and weight 1; each jump weighs exp(-C / sigma).
        total = 1.0
        for e in range(a, b):
            if target[e] != i + d:
                total += np.exp(-cost[e] / sigma)
        u = uniforms[t, 1] * total
        nxt = i + d
        acc = 1.0
        if u >= acc:
            for e in range(a, b):
                if target[e] == i + d:
                    continue
                acc += np.exp(-cost[e] / sigma)
                if u < acc or e == b - 1:
                    nxt = target[e]
                    step_cost[t] = cost[e]
                    break
        dirs[t] = d
        i = nxt
    return i, d


class PlaySequence:
    """A run of output frames: ``frames[t]`` is shown at step ``t``.

    Attributes
    ----------
    frames : ndarray, int32
        Frame index shown at each step.
    directions : ndarray, int8
        Direction of play after each step (+1 forward, -1 backward).
    step_cost : ndarray, float32
        Cost of the transition from step ``t`` to ``t + 1`` (0 for the original
        successor and for reversals).
    """

    def __init__(self, frames, directions, step_cost):
        self.frames = frames
        self.directions = directions
        self.step_cost = step_cost

    def __len__(self):
        return int(self.frames.shape[0])

    def cuts(self) -> np.ndarray:
        """Steps ``t`` whose transition to ``t + 1`` is a jump (not successor, not reversal)."""
        f = self.frames.astype(np.int64)
        return np.flatnonzero(f[1:] != f[:-1] + self.directions[:-1])


class TexturePlayer:
    """Plays a :class:`~vsprite.texture.VideoTexture` step by step, at its frame rate.

    Parameters
    ----------
    texture : VideoTexture
    mode : str, optional
        ``"random"``, ``"loop"``, ``"symmetric"`` or ``"hybrid"``; default the
        file's own mode (``texture.mode``).
    seed : int
        Random seed: the same seed gives the same frames.
    start : int, optional
        First frame (default ``texture.start``; loop mode starts its cycle).
    chunk : int
        Steps generated per kernel call.

    Notes
    -----
    :meth:`advance` turns wall time into steps at ``texture.fps``;
    :attr:`frame` is the frame shown now and :meth:`image` the picture, with the
    texture's cross-fade applied after weak jumps.
    """

    def __init__(self, texture, mode: str | None = None, seed: int = 0,
                 start: int | None = None, chunk: int = DEFAULT_CHUNK):
        self.texture = texture
        self.mode = texture.mode if mode is None else str(mode)
        if self.mode not in texture.modes:
            have = ", ".join(texture.modes)
            where = texture.path or "this video texture"
            raise VspriteError(f"{where}: cannot play mode {self.mode!r} (it holds: {have})")
        self._rng = np.random.default_rng(seed)
        self._chunk = max(1, int(chunk))
        self._n = texture.n_frames
        self._history = max(0, texture.crossfade)
        self._time = 0.0
        first = texture.start if start is None else int(start)
        if not (0 <= first < self._n):
            raise VspriteError(f"start frame {first} is outside 0..{self._n - 1}")
        if self.mode == "random":
            self._cdf = edge_cdf(texture.edge_offsets, texture.edge_target, texture.edge_cost,
                                 texture.value, texture.alpha, texture.sigma)
            self._state = first
        elif self.mode == "loop":
            self._state = 0
        else:
            self._qmax = np.ascontiguousarray(texture.symmetry, dtype=np.float64).copy()
            self._qmax[0] = self._qmax[-1] = 1.0
            self._q = self._qmax.copy()
            self._state = (first, 1 if first < self._n - 1 else -1)
            if self.mode == "hybrid":
                self._reverse = reverse_graph(texture.edge_offsets, texture.edge_target,
                                              texture.edge_cost, self._n)
        empty = PlaySequence(np.zeros(0, np.int32), np.zeros(0, np.int8),
                             np.zeros(0, np.float32))
        self._buffer = empty
        self._position = 0
        self.steps = 0
        self._fill(1)

    # -- generation ---------------------------------------------------------------
    def _generate(self, count: int) -> PlaySequence:
        seq = np.empty(count, dtype=np.int32)
        dirs = np.empty(count, dtype=np.int8)
        cost = np.empty(count, dtype=np.float32)
        uniforms = self._rng.random((count, 2))
        t = self.texture
        if self.mode == "random":
            self._state = int(random_walk(t.edge_offsets, t.edge_target, t.edge_cost,
                                          self._cdf, self._state, uniforms, seq, dirs, cost))
        elif self.mode == "loop":
            self._state = int(loop_walk(t.loop_frames, t.loop_cost, self._state, count,
                                        seq, dirs, cost))
        elif self.mode == "symmetric":
            i, d = self._state
            self._state = symmetric_walk(self._n, self._qmax, self._q, t.reversal_increment,
                                         i, d, uniforms, seq, dirs, cost)
        else:
            i, d = self._state
            ro, rt, rc = self._reverse
            self._state = hybrid_walk(self._n, self._qmax, self._q, t.reversal_increment, i, d,
                                      t.edge_offsets, t.edge_target, t.edge_cost, ro, rt, rc,
                                      t.sigma, uniforms, seq, dirs, cost)
        return PlaySequence(seq, dirs, cost)

    def _fill(self, needed: int) -> None:
        """Make sure steps ``position .. position + needed`` (inclusive) are generated."""
        have = len(self._buffer) - self._position
        if have > needed:
            return
        keep_from = max(0, self._position - self._history)
        new = self._generate(max(self._chunk, needed + 1 - have))
        old = self._buffer
        self._buffer = PlaySequence(
            np.concatenate([old.frames[keep_from:], new.frames]),
            np.concatenate([old.directions[keep_from:], new.directions]),
            np.concatenate([old.step_cost[keep_from:], new.step_cost]))
        self._position -= keep_from

    # -- stepping -----------------------------------------------------------------
    @property
    def frame(self) -> int:
        """Index of the frame shown now."""
        return int(self._buffer.frames[self._position])

    @property
    def direction(self) -> int:
        """Direction of play after the current frame (+1 forward, -1 backward)."""
        return int(self._buffer.directions[self._position])

    def step(self, count: int = 1) -> int:
        """Move ``count`` frames on; return the new current frame."""
        count = int(count)
        if count > 0:
            self._fill(count)
            self._position += count
            self.steps += count
        return self.frame

    def advance(self, dt: float) -> int:
        """Let ``dt`` seconds pass at the texture's frame rate; return the steps taken."""
        self._time += max(0.0, float(dt)) * self.texture.fps
        steps = int(self._time)
        self._time -= steps
        if steps:
            self.step(steps)
        return steps

    def take(self, count: int) -> PlaySequence:
        """The next ``count`` output steps, starting with the current frame; advances."""
        count = int(count)
        self._fill(count)
        p = self._position
        b = self._buffer
        out = PlaySequence(b.frames[p:p + count].copy(), b.directions[p:p + count].copy(),
                           b.step_cost[p:p + count].copy())
        self.step(count)
        return out

    def image(self) -> np.ndarray:
        """The picture shown now, ``(H, W, 3)`` uint8, cross-faded after weak jumps."""
        from ._compose import compose_frame

        t = self.texture
        if t.crossfade <= 0:
            return t.frames[self.frame]
        return compose_frame(t.frames, self._buffer, self._position, t.crossfade, t.fade_cost)
