"""Feature vectors for distances: uint8 images become weighted float32 rows, block by block.

A distance ``D[i, j]`` is the Euclidean norm ``|f_i - f_j|`` of two feature rows.
Features are never materialised for the whole set at once (30,000 RGBA tiles of
64 x 64 would take 2 GB as float32): :meth:`TileFeatures.block` converts a range
of rows on demand, scaling each channel and subtracting the mean feature vector
(which leaves distances unchanged but keeps ``|a|^2 + |b|^2 - 2 a.b`` accurate in
float32).
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._weights import CostWeights


class TileFeatures:
    """Weighted, mean-centred float32 features of uint8 images, converted per block.

    Parameters
    ----------
    images : ndarray, uint8, shape (N, ..., C)
        Images with channels last: sprite tiles ``(N, T, T, 4)`` or frames
        ``(N, H, W, 3)``.
    channel_weights : sequence of float, length C
        Weight of each channel's squared difference. Values are divided by 255
        and the squared differences averaged over pixels, so a weight of 1 means
        "mean squared difference in [0, 1] units".
    extras : ndarray, float, shape (N, E), optional
        Extra feature columns (already weighted), appended to every row.

    Notes
    -----
    ``dim`` is the feature length; :meth:`block` returns ``(rows, norms)``.
    ``channel_weights`` (float64) and ``pixels`` (per image) are kept, with the
    uint8 images and the extras, so that distances of chosen pairs
    (:func:`vsprite.precompute.costs.pair_distances`) follow the same definition without
    converting rows. The mean row is computed on the first :meth:`block`.
    """

    def __init__(self, images: np.ndarray, channel_weights, extras: np.ndarray | None = None):
        images = np.asarray(images)
        if images.dtype != np.uint8 or images.ndim < 2:
            raise ValueError("images must be a uint8 array (N, ..., channels)")
        self.images = images
        n = images.shape[0]
        channels = images.shape[-1]
        weights = np.asarray(channel_weights, dtype=np.float64)
        if weights.shape != (channels,) or (weights < 0).any():
            raise ValueError(f"need {channels} non-negative channel weights")
        self._flat = images.reshape(n, -1)
        pixels = self._flat.shape[1] // channels
        self.channel_weights = weights
        self.pixels = pixels
        per_channel = np.sqrt(weights / pixels) / 255.0
        self._scale = np.tile(per_channel, pixels).astype(np.float32)
        if extras is None:
            extras = np.zeros((n, 0), dtype=np.float32)
        self._extras = np.ascontiguousarray(extras, dtype=np.float32)
        if self._extras.ndim != 2 or self._extras.shape[0] != n:
            raise ValueError("extras must have shape (N, E)")
        self._offset = None  # the mean row, computed on the first block
        self.n = n
        self.dim = self._flat.shape[1] + self._extras.shape[1]

    def _mean_row(self) -> np.ndarray:
        """The mean feature row (float64 accumulation, in chunks to bound memory)."""
        n, width = self._flat.shape
        total = np.zeros(width, dtype=np.float64)
        for a in range(0, n, 2048):
            total += self._flat[a:a + 2048].sum(axis=0, dtype=np.float64)
        mean = total / max(n, 1) * self._scale
        extra_mean = self._extras.mean(axis=0, dtype=np.float64) if n else \
            np.zeros(self._extras.shape[1])
        return np.concatenate([mean, extra_mean]).astype(np.float32)

    def __getstate__(self):
        # ``_flat`` is a view of ``images``: pickled, it would be a second copy
        # (a Dask worker would receive the tiles twice).
        state = dict(self.__dict__)
        del state["_flat"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._flat = self.images.reshape(self.n, -1)

    @property
    def nbytes_per_row(self) -> int:
        return 4 * self.dim

    def block(self, start: int, stop: int, out: np.ndarray | None = None,
              norms: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Feature rows ``start:stop`` as float32 ``(rows, dim)`` and their squared norms.

        ``out`` (float32, at least ``(rows, dim)``, C-contiguous) and ``norms``
        (float32, at least ``rows``) are filled and views of them returned, when
        given: callers that convert many blocks reuse two buffers, since a fresh
        100 MB array costs more in page faults than converting into it.
        """
        if self._offset is None:
            self._offset = self._mean_row()
        rows = stop - start
        out = np.empty((rows, self.dim), dtype=np.float32) if out is None else out[:rows]
        norms = np.empty(rows, dtype=np.float32) if norms is None else norms[:rows]
        _convert_rows(self._flat[start:stop], self._extras[start:stop], self._scale,
                      self._offset, out, norms)
        return out, norms


def sprite_features(tiles: np.ndarray, velocity: np.ndarray | None = None,
                    area: np.ndarray | None = None,
                    weights: CostWeights = CostWeights()) -> TileFeatures:
    """Features of premultiplied RGBA sprite tiles, with velocity and area terms.

    Parameters
    ----------
    tiles : ndarray, uint8, shape (N, T, T, 4)
        Premultiplied RGBA tiles, aligned (creature centred, one scale).
    velocity : ndarray, shape (N, 2), optional
        Sprite velocities; divided by the set's RMS speed before weighting.
    area : ndarray, shape (N,), optional
        Sprite areas; divided by the set's mean area before weighting.
    weights : CostWeights
        Term weights.

    Returns
    -------
    TileFeatures
        Rows whose Euclidean distance is the sprite distance ``D`` of
        :class:`CostWeights`.
    """
    tiles = np.asarray(tiles)
    if tiles.ndim != 4 or tiles.shape[-1] != 4:
        raise ValueError("sprite tiles must have shape (N, T, T, 4)")
    n = tiles.shape[0]
    extras = []
    if velocity is not None and weights.velocity > 0:
        v = np.asarray(velocity, dtype=np.float64).reshape(n, 2)
        speed = float(np.sqrt(np.mean(np.sum(v * v, axis=1)))) if n else 0.0
        extras.append(v * (np.sqrt(weights.velocity) / max(speed, 1e-6)))
    if area is not None and weights.area > 0:
        a = np.asarray(area, dtype=np.float64).reshape(n, 1)
        mean_area = float(a.mean()) if n else 0.0
        extras.append(a * (np.sqrt(weights.area) / max(mean_area, 1e-6)))
    extra = np.concatenate(extras, axis=1) if extras else None
    channel = (weights.image, weights.image, weights.image, weights.alpha)
    return TileFeatures(tiles, channel, extra)


def frame_features(frames: np.ndarray) -> TileFeatures:
    """Features of uint8 RGB frames ``(N, H, W, 3)``: distance = RMS pixel difference."""
    frames = np.asarray(frames)
    if frames.ndim != 4:
        raise ValueError("frames must have shape (N, H, W, C)")
    return TileFeatures(frames, np.ones(frames.shape[-1]))


# Serial on purpose: called between SGEMMs, and numba's OpenMP threads spinning
# after a parallel region stall the BLAS threads (and vice versa) on few cores.
# fastmath lets LLVM vectorise the norm reduction (16x faster); no inf or NaN
# can occur here.
@njit(cache=True, fastmath=True)
def _convert_rows(src, extras, scale, offset, out, norms):
    rows, width = src.shape
    n_extra = extras.shape[1]
    for r in range(rows):
        acc = 0.0
        for c in range(width):
            x = np.float32(src[r, c]) * scale[c] - offset[c]
            out[r, c] = x
            acc += x * x
        for e in range(n_extra):
            x = extras[r, e] - offset[width + e]
            out[r, width + e] = x
            acc += x * x
        norms[r] = acc
