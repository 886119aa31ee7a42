"""From a thresholded frame to blobs: morphology and components on small crops.

The full-frame kernel leaves a per-cell count of foreground samples. Cells with
enough foreground (isolated noise pixels never fill a cell) are grown by one
cell and labelled on the coarse grid; each coarse region becomes a crop, and
only the crops get a full-resolution mask and see opening, closing, hole
filling, labelling and feathering. So the cost follows the creatures, not the
frame size. The crop work runs in compiled kernels (:mod:`._matte_kernels`);
:func:`clean_crop` and :func:`difference_matte` state the same operations with
scipy, as references.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ._matte_kernels import blob_matte, candidate_cells, clean_mask, keep_region, label_components

BLOCK = 8
#: A cell is a candidate when at least this many of its 64 pixels are foreground.
MIN_CELL_COUNT = 6


@dataclass
class Blob:
    """One connected foreground component of one frame (source pixels).

    ``rgba`` is the premultiplied RGBA cut-out whose pixel ``(0, 0)`` sits at frame
    pixel ``(x0, y0)``; ``mask`` is the cleaned binary mask on the same grid.
    Coordinates are pixel centres (pixel ``(0, 0)`` is centred on ``(0, 0)``).
    """

    x0: int
    y0: int
    rgba: np.ndarray        # (h, w, 4) uint8, premultiplied
    mask: np.ndarray        # (h, w) bool
    area: float             # alpha sum
    centroid: np.ndarray    # (2,) alpha-weighted, frame px
    bbox: tuple             # x0, y0, x1, y1 (exclusive) of the mask
    bottom: float           # image row of the lower edge of the lowest mask pixel
    radius: float           # max |x - cx|, |y - cy| over the matte, px (Chebyshev)
    colour: np.ndarray      # (64,) histogram of RGB (4 levels a channel) under the mask
    border: bool            # the mask touches the image border
    ghost: bool = False     # background missing from the plate, not a creature (_plate)

    def contains(self, point, tolerance: int = 2) -> bool:
        """Whether ``point`` (frame px) lies on the mask, within ``tolerance`` px."""
        x = int(round(point[0])) - self.x0
        y = int(round(point[1])) - self.y0
        h, w = self.mask.shape
        ya, yb = max(0, y - tolerance), min(h, y + tolerance + 1)
        xa, xb = max(0, x - tolerance), min(w, x + tolerance + 1)
        if ya >= yb or xa >= xb:
            return False
        return bool(self.mask[ya:yb, xa:xb].any())

    def nearest_point(self, point) -> np.ndarray:
        """The mask pixel nearest to ``point`` (frame px)."""
        ys, xs = np.nonzero(self.mask)
        if ys.size == 0:
            return self.centroid.copy()
        d = (xs + self.x0 - point[0]) ** 2 + (ys + self.y0 - point[1]) ** 2
        i = int(np.argmin(d))
        return np.array([xs[i] + self.x0, ys[i] + self.y0], np.float64)


def _erode(m: np.ndarray, size: int) -> np.ndarray:
    """Binary erosion by a ``size x size`` square (outside counts as background)."""
    return ndimage.minimum_filter(m.view(np.uint8), size=size, mode="constant", cval=0) != 0


def _dilate(m: np.ndarray, size: int) -> np.ndarray:
    """Binary dilation by a ``size x size`` square."""
    return ndimage.maximum_filter(m.view(np.uint8), size=size, mode="constant", cval=0) != 0


def find_blobs(frame: np.ndarray, counts: np.ndarray, window_mask, min_area: float,
               feather: float, plate: np.ndarray, gain: float, threshold: float,
               max_blobs: int | None = None, close_iterations: int = 2,
               min_cell_count: int = MIN_CELL_COUNT, cell_samples: int = BLOCK * BLOCK,
               shadow=None, cd2=None) -> list:
    """Blobs of one frame, largest first.

    Parameters
    ----------
    frame : (H, W, 3) uint8
    counts : (ceil(H / BLOCK), ceil(W / BLOCK)) int32
        Foreground samples per cell, from a ``foreground_*`` kernel.
    window_mask : callable
        ``window_mask(x0, y0, x1, y1)`` -> bool ``(y1 - y0, x1 - x0)``: the
        full-resolution foreground mask of a window (the caller's to modify).
    min_area : float
        Components with fewer mask pixels are dropped.
    feather : float
        Gaussian sigma (px) that softens the alpha edge; 0 keeps the matte as is.
    plate : (H, W, 3) float32
        The background this frame was compared with, and ``gain`` its lighting
        gain; the matte's edge is estimated from the colour distance to it.
    threshold : float
        The foreground threshold (colour distance).
    max_blobs : int, optional
        Keep only this many (the largest).
    min_cell_count, cell_samples : int
        A cell is a candidate with at least ``min_cell_count`` foreground samples
        out of the ``cell_samples`` the kernel tested.
    shadow, cd2 : optional
        The cast-shadow test (``(lo, hi, rel)`` float32 and the ``(H, W)``
        squared chromaticity tolerance): shadow pixels stay out of the soft edge.

    The crop work (cleaning, components, the matte) runs in the compiled kernels
    of :mod:`._matte_kernels`; :func:`clean_crop` and :func:`difference_matte`
    are the same definitions in scipy terms.
    """
    H, W = frame.shape[:2]
    labels, n, boxes, samples = candidate_cells(counts, min_cell_count)
    if n == 0:
        return []
    per_sample = (BLOCK * BLOCK) / cell_samples
    found = []
    for k in range(n):
        if samples[k] * per_sample < min_area:
            continue  # too little foreground for a creature, whatever the cleaning
        cy0, cx0, cy1, cx1 = (int(v) for v in boxes[k])
        y0, y1 = cy0 * BLOCK, min(H, cy1 * BLOCK)
        x0, x1 = cx0 * BLOCK, min(W, cx1 * BLOCK)
        crop = window_mask(x0, y0, x1, y1)
        keep_region(crop, labels, k + 1, cy0, cx0, BLOCK)
        comp, m, sizes, comp_boxes = label_components(clean_mask(crop, close_iterations), True)
        for j in np.flatnonzero(sizes >= min_area):
            found.append((int(sizes[j]), x0, y0, comp, j + 1, comp_boxes[j]))
    found.sort(key=lambda item: -item[0])
    if max_blobs is not None:
        found = found[:max_blobs]
    weights = _feather_weights(float(feather))
    pad = int(np.ceil(3 * feather)) + 2
    if shadow is None or cd2 is None:
        shadow, cd2 = _NO_SHADOW, _NO_CD2
    return [_make_blob(frame, plate, gain, threshold, x0, y0, comp, label, box, pad, weights,
                       cd2, shadow)
            for _, x0, y0, comp, label, box in found]


_NO_SHADOW = np.zeros(7, np.float32)
_NO_CD2 = np.zeros((1, 1), np.float32)


@functools.lru_cache(maxsize=8)
def _feather_weights(sigma: float) -> np.ndarray:
    """The 1-D Gaussian of ``scipy.ndimage.gaussian_filter(sigma, truncate=3)``
    (cached: every frame uses the same one; callers must not modify it)."""
    if not sigma > 0:
        return np.ones(1)
    radius = int(3.0 * float(sigma) + 0.5)
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    phi = np.exp(-0.5 / (float(sigma) ** 2) * x * x)
    return phi / phi.sum()


def clean_crop(crop: np.ndarray, close_iterations: int = 2) -> np.ndarray:
    """Reference (scipy) version of :func:`~._matte_kernels.clean_mask`.

    Opening by a 3x3 cross (pixels beyond the crop are background), closing by a
    square of ``2 * close_iterations + 1`` with the crop continued by its edge
    pixels (so closing does not erode what touches the crop edge), then holes
    filled.
    """
    u8 = crop.view(np.uint8)
    f1 = ndimage.minimum_filter1d
    g1 = ndimage.maximum_filter1d
    eroded = f1(u8, 3, axis=0, mode="constant") & f1(u8, 3, axis=1, mode="constant")
    m = (g1(eroded, 3, axis=0, mode="constant") | g1(eroded, 3, axis=1, mode="constant")) != 0
    size = 2 * close_iterations + 1
    pad = close_iterations + 1
    m = np.pad(m, pad, mode="edge")
    m = ndimage.minimum_filter(ndimage.maximum_filter(m.view(np.uint8), size=size), size=size)
    m = m[pad:-pad, pad:-pad] != 0
    return ndimage.binary_fill_holes(m)


def difference_matte(m: np.ndarray, distance: np.ndarray, threshold: float) -> np.ndarray:
    """Soft alpha from a binary mask and the colour distance to the background.

    A boundary pixel covered by a fraction ``c`` of the creature is ``c`` of the way
    from the background colour to the creature's, so its distance to the
    background is ``c`` times the creature's local contrast. The local contrast is
    the mean distance of the mask interior (the mask eroded by 2 px) within 9 px;
    inside the interior alpha is 1, in a band from the interior to 1 px beyond the
    mask it is distance / contrast, and 0 where the distance is mere noise.
    """
    interior = _erode(m, 5)
    if interior.sum() < 4:
        interior = m
    wi = interior.astype(np.float32)
    num = ndimage.uniform_filter(distance * wi, 9, mode="constant")
    den = ndimage.uniform_filter(wi, 9, mode="constant")
    fallback = float(distance[interior].mean()) if interior.any() else 2.0 * threshold
    contrast = np.where(den > 1e-3, num / np.maximum(den, 1e-3), fallback)
    contrast = np.maximum(contrast, threshold)
    band = _dilate(m, 3) & ~interior
    alpha = interior.astype(np.float32)
    soft = np.clip(distance / contrast, 0.0, 1.0)
    soft[distance < 0.5 * threshold] = 0.0
    alpha[band] = soft[band]
    return alpha


def colour_histogram(pixels: np.ndarray) -> np.ndarray:
    """Normalised 64-bin histogram (4 levels per channel) of ``(n, 3)`` uint8 pixels.

    The appearance signature that tells creatures apart after they meet.
    """
    q = (pixels >> 6).astype(np.int64)
    h = np.bincount(q[:, 0] * 16 + q[:, 1] * 4 + q[:, 2], minlength=64).astype(np.float64)
    total = h.sum()
    return h / total if total else h


def _make_blob(frame, plate, gain, threshold, cx0, cy0, comp, label, box, pad,
               weights, cd2, shadow) -> Blob:
    (x0, y0, rgba, mask, area, cx, cy, radius, hist, bx0, by0, bx1, by1,
     border) = blob_matte(frame, plate, np.float32(gain), float(threshold), comp, int(label),
                          int(cy0), int(cx0), np.asarray(box, np.int64), int(pad), weights,
                          cd2, shadow)
    total = hist.sum()
    colour = hist / total if total else hist.astype(np.float64)
    return Blob(x0=int(x0), y0=int(y0), rgba=rgba, mask=mask, area=float(area),
                centroid=np.array([cx, cy]), bbox=(int(bx0), int(by0), int(bx1), int(by1)),
                bottom=float(by1) - 0.5, radius=float(radius), colour=colour,
                border=bool(border))
