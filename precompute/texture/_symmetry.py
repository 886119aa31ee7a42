"""Symmetric playback (after Hua et al.): reverse the direction at time-symmetric frames.

For footage in which L2 finds few jumps (plants in the wind, an insect on a
flower), playing backwards from a frame where the clip is locally symmetric in
time is invisible. The symmetry of frame ``i`` compares the mirrored pairs of
frames around it,

    Sym_i = sum_{r=1..n} w_r D[i-r, i+r]

with binomial weights ``w_r`` favouring near frames (the decreasing half of the
binomial row of :func:`vsprite.precompute.costs.binomial_weights`), and is mapped to
``[0, 1]`` by ``1 - Sym_i / max Sym`` (1: perfectly symmetric).

(ext) A turn in the middle of a pause of even length is symmetric about the
point between two equal frames, ``D[i+1-r, i+r]``, not about a frame: with
detailed texture, either frame's own mirrored pairs are then a frame of motion
apart. So a frame also takes the symmetry of the points just before and after
it (the smaller ``Sym``); reversing at either of the two held frames only
shortens the pause by one frame. Symmetry points
are frames whose value reaches a threshold and is the largest within a window
(ties go to the earlier frame). A point's reversal probability starts at half
its value (a perfect point reverses half the time); the first and last frame
always reverse. The per-visit update lives in the player
(:func:`vsprite.texture.symmetric_walk`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsprite.precompute.costs import binomial_weights, pair_distances


@dataclass
class Symmetry:
    """Symmetry analysis of a clip.

    Attributes
    ----------
    raw : ndarray, float64, shape (N,)
        ``Sym_i`` (NaN within ``n`` frames of either end, where some pair is missing).
    value : ndarray, float64, shape (N,)
        ``1 - Sym_i / max Sym`` in [0, 1] (0 where undefined).
    points : ndarray, int64
        Frames kept as symmetry points.
    reversal : ndarray, float32, shape (N,)
        Largest reversal probability per frame: ``value / 2`` at the points, 1 at
        the first and last frame, 0 elsewhere (what a ``.vtx`` stores as ``symmetry``).
    """

    raw: np.ndarray
    value: np.ndarray
    points: np.ndarray
    reversal: np.ndarray


def mirrored_distances(frames: np.ndarray, radius: int, distance: np.ndarray | None = None,
                       half: bool = False) -> np.ndarray:
    """Distances of the frames mirrored around each frame (or each gap between two).

    ``half=False``: ``M[r-1, i] = D[i-r, i+r]``, the pairs around frame ``i``.
    ``half=True``: ``M[r-1, i] = D[i+1-r, i+r]``, the pairs around the point
    ``i + 1/2`` between frames ``i`` and ``i+1``. ``r = 1 .. radius``; NaN where a
    frame is missing. Uses the full matrix ``distance`` when given, else computes
    only these pairs (:func:`vsprite.precompute.costs.pair_distances`).
    """
    n = frames.shape[0] if distance is None else distance.shape[0]
    out = np.full((radius, n), np.nan)
    shift = 1 if half else 0
    rows, cols = [], []
    for r in range(1, radius + 1):
        i = np.arange(r - shift, n - r)
        rows.append(np.full(i.shape[0], r - 1))
        cols.append(i)
    rows = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    cols = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    a, b = cols + shift - (rows + 1), cols + rows + 1
    if distance is not None:
        out[rows, cols] = distance[a, b]
    elif a.size:
        out[rows, cols] = pair_distances(frames, a, b)
    return out


def symmetry_weights(radius: int) -> np.ndarray:
    """``w_r`` for ``r = 1 .. radius``: the decreasing half of a binomial row, sum 1."""
    w = binomial_weights(radius)[radius:]
    return w / w.sum()


def _weighted(mirrored: np.ndarray) -> np.ndarray:
    """Weighted sum over ``r``; NaN unless every pair exists (near the ends a few
    near pairs alone would make any frame look symmetric)."""
    w = symmetry_weights(mirrored.shape[0])[:, None]
    complete = np.isfinite(mirrored).all(axis=0)
    return np.where(complete, np.nan_to_num(mirrored * w).sum(axis=0), np.nan)


def symmetry_values(mirrored: np.ndarray, mirrored_half: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(Sym, value)`` per frame from the mirrored distances.

    Parameters
    ----------
    mirrored : ndarray, shape (n, N)
        ``D[i-r, i+r]`` (NaN = missing pair), see :func:`mirrored_distances`.
    mirrored_half : ndarray, shape (n, N), optional
        ``D[i+1-r, i+r]``: the pairs around the point between ``i`` and ``i+1``.
        With it, a frame's ``Sym`` is the least of its own and of the two points
        beside it, so that a turn in the middle of an even-length pause (two equal
        frames) is found at either of them.

    Returns
    -------
    Sym : ndarray
        NaN where undefined.
    value : ndarray
        ``1 - Sym / max Sym`` in [0, 1] (0 where undefined).
    """
    raw = _weighted(mirrored)
    if mirrored_half is not None:
        half = _weighted(mirrored_half)
        beside = np.fmin(half, np.r_[np.nan, half[:-1]])  # points i + 1/2 and i - 1/2
        top_all = np.nanmax(np.r_[raw, half]) if np.isfinite(np.r_[raw, half]).any() else 0.0
        raw = np.fmin(raw, beside)
    else:
        top_all = np.nanmax(raw) if np.isfinite(raw).any() else 0.0
    finite = np.isfinite(raw)
    value = np.zeros_like(raw)
    if top_all > 0:
        value[finite] = 1.0 - raw[finite] / top_all
    return raw, np.clip(value, 0.0, 1.0)


def symmetry_points(value: np.ndarray, threshold: float, window: int) -> np.ndarray:
    """Frames with ``value >= threshold`` that are the largest within ``+-window``."""
    n = value.shape[0]
    out = []
    for i in np.flatnonzero(value >= threshold):
        lo, hi = max(0, i - window), min(n, i + window + 1)
        seg = value[lo:hi]
        best = lo + int(np.argmax(seg))  # first maximum: ties go to the earlier frame
        if best == i:
            out.append(i)
    return np.array(out, dtype=np.int64)


def reversal_probabilities(value: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Largest reversal probability per frame (``value / 2`` at points, 1 at the ends)."""
    q = np.zeros(value.shape[0], dtype=np.float32)
    q[points] = value[points] / 2.0
    q[0] = q[-1] = 1.0
    return q


def analyse_symmetry(frames: np.ndarray, radius: int, threshold: float, window: int,
                     distance: np.ndarray | None = None) -> Symmetry:
    """The symmetry values, points and reversal probabilities of a clip.

    Parameters
    ----------
    frames : ndarray, uint8, shape (N, H, W, 3)
    radius : int
        ``n``, the number of mirrored pairs.
    threshold : float
        Smallest value in [0, 1] of a symmetry point.
    window : int
        A point is the largest value within ``+-window`` frames.
    distance : ndarray, shape (N, N), optional
        The full distance matrix, if already computed (hybrid mode).
    """
    mirrored = mirrored_distances(frames, radius, distance)
    mirrored_half = mirrored_distances(frames, radius, distance, half=True)
    raw, value = symmetry_values(mirrored, mirrored_half)
    points = symmetry_points(value, threshold, window)
    return Symmetry(raw, value, points, reversal_probabilities(value, points))
