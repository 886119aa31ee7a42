"""From a thresholded frame to blobs: morphology and components on small crops.

The full-frame kernel leaves a foreground mask and a per-cell count of
foreground pixels. Cells with enough foreground (isolated noise pixels never
fill a cell) are grown by one cell and labelled on the coarse grid; each coarse
region becomes a crop, and only the crops see opening, closing, hole filling,
labelling and feathering. So the cost follows the creatures, not the frame size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ._kernels import window_distance

BLOCK = 8
#: A cell is a candidate when at least this many of its 64 pixels are foreground.
MIN_CELL_COUNT = 6
_CROSS = ndimage.generate_binary_structure(2, 1)
_SQUARE = np.ones((3, 3), bool)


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


def fill_holes(m: np.ndarray) -> np.ndarray:
    """Fill background regions that do not reach the crop edge (4-connected)."""
    background, n = ndimage.label(~m)
    if n <= 1:
        return m if n == 1 else np.ones_like(m)
    edge = np.unique(np.concatenate([background[0], background[-1],
                                     background[:, 0], background[:, -1]]))
    keep = np.zeros(n + 1, bool)
    keep[edge] = True
    keep[0] = False
    return ~keep[background]


def _clean(crop: np.ndarray, close_iterations: int) -> np.ndarray:
    """Opening (drop specks and spurs), closing (bridge small gaps), fill holes.

    Square structuring elements via separable min/max filters (fast on crops):
    opening by a 3x3 cross, closing by a square of ``2 * close_iterations + 1``.
    """
    # A cross is the union of a vertical and a horizontal 3-segment: erode by
    # both and intersect, dilate by both and unite (two cheap 1-D filters each).
    u8 = crop.view(np.uint8)
    f1 = ndimage.minimum_filter1d
    g1 = ndimage.maximum_filter1d
    eroded = f1(u8, 3, axis=0, mode="constant") & f1(u8, 3, axis=1, mode="constant")
    m = (g1(eroded, 3, axis=0, mode="constant") | g1(eroded, 3, axis=1, mode="constant")) != 0
    size = 2 * close_iterations + 1
    pad = close_iterations + 1
    # Pad by replication so closing does not erode what touches the crop edge.
    m = np.pad(m, pad, mode="edge")
    m = ndimage.minimum_filter(ndimage.maximum_filter(m.view(np.uint8), size=size), size=size)
    m = m[pad:-pad, pad:-pad] != 0
    return fill_holes(m)


def find_blobs(frame: np.ndarray, counts: np.ndarray, window_mask, min_area: float,
               feather: float, plate: np.ndarray, gain: float, threshold: float,
               max_blobs: int | None = None, close_iterations: int = 2,
               min_cell_count: int = MIN_CELL_COUNT, cell_samples: int = BLOCK * BLOCK) -> list:
    """Blobs of one frame, largest first.

    Parameters
    ----------
    frame : (H, W, 3) uint8
    counts : (ceil(H / BLOCK), ceil(W / BLOCK)) int32
        Foreground samples per cell, from a ``foreground_*`` kernel.
    window_mask : callable
        ``window_mask(x0, y0, x1, y1)`` -> bool ``(y1 - y0, x1 - x0)``: the
        full-resolution foreground mask of a window.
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
    """
    H, W = frame.shape[:2]
    cells = counts >= min_cell_count
    if not cells.any():
        return []
    cells = ndimage.binary_dilation(cells, structure=_SQUARE)
    labels, n = ndimage.label(cells, structure=_SQUARE)
    per_sample = (BLOCK * BLOCK) / cell_samples
    found = []
    for k, (sy, sx) in enumerate(ndimage.find_objects(labels)):
        own = labels[sy, sx] == k + 1
        if counts[sy, sx][own].sum() * per_sample < min_area:
            continue  # too little foreground for a creature, whatever the cleaning
        y0, y1 = sy.start * BLOCK, min(H, sy.stop * BLOCK)
        x0, x1 = sx.start * BLOCK, min(W, sx.stop * BLOCK)
        own = np.repeat(np.repeat(own, BLOCK, axis=0), BLOCK, axis=1)[:y1 - y0, :x1 - x0]
        crop = window_mask(x0, y0, x1, y1) & own
        crop = _clean(crop, close_iterations)
        comp, m = ndimage.label(crop, structure=_SQUARE)
        if m == 0:
            continue
        sizes = np.bincount(comp.ravel())[1:]
        keep = np.flatnonzero(sizes >= min_area)
        if keep.size:
            boxes = ndimage.find_objects(comp)
            for j in keep:
                found.append((int(sizes[j]), x0, y0, comp, j + 1, boxes[j]))
    found.sort(key=lambda item: -item[0])
    if max_blobs is not None:
        found = found[:max_blobs]
    return [_make_blob(frame, plate, gain, threshold, H, W, x0, y0, comp, label, sl, feather)
            for _, x0, y0, comp, label, sl in found]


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


def _make_blob(frame, plate, gain, threshold, H, W, cx0, cy0, comp, label, sl,
               feather) -> Blob:
    by0, by1 = sl[0].start + cy0, sl[0].stop + cy0
    bx0, bx1 = sl[1].start + cx0, sl[1].stop + cx0
    pad = int(np.ceil(3 * feather)) + 2
    # Cut-out window: the mask box plus room for the feathered edge, inside the frame.
    x0, y0 = max(0, bx0 - pad), max(0, by0 - pad)
    x1, y1 = min(W, bx1 + pad), min(H, by1 + pad)
    m = np.zeros((y1 - y0, x1 - x0), bool)
    sub = comp[by0 - cy0:by1 - cy0, bx0 - cx0:bx1 - cx0] == label
    m[by0 - y0:by1 - y0, bx0 - x0:bx1 - x0] = sub
    rgb = frame[y0:y1, x0:x1]
    distance = np.empty((y1 - y0, x1 - x0), np.float32)
    window_distance(frame, plate, np.float32(gain), x0, y0, x1, y1, distance)
    alpha = difference_matte(m, distance, threshold)
    if feather > 0:
        alpha = ndimage.gaussian_filter(alpha, feather, mode="constant", truncate=3.0)
    m = alpha >= 0.5
    area = float(alpha.sum())
    col_sum, row_sum = alpha.sum(axis=0), alpha.sum(axis=1)
    cx = float(col_sum @ np.arange(alpha.shape[1], dtype=np.float32) / area) + x0
    cy = float(row_sum @ np.arange(alpha.shape[0], dtype=np.float32) / area) + y0
    support = alpha > 0.02
    cols, rows = np.flatnonzero(support.any(axis=0)), np.flatnonzero(support.any(axis=1))
    radius = float(max(abs(cols[0] + x0 - cx), abs(cols[-1] + x0 - cx),
                       abs(rows[0] + y0 - cy), abs(rows[-1] + y0 - cy))) + 0.5
    a8 = np.clip(alpha * 255.0 + 0.5, 0, 255).astype(np.uint8)
    rgba = np.empty(alpha.shape + (4,), np.uint8)
    rgba[..., :3] = (rgb.astype(np.float32) * (a8[..., None] / 255.0) + 0.5).astype(np.uint8)
    rgba[..., 3] = a8
    colour = colour_histogram(rgb[m])
    border = bx0 == 0 or by0 == 0 or bx1 == W or by1 == H
    if m.any():  # the box and lowest point of the refined matte
        rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
        by0, by1, bx0, bx1 = y0 + rows[0], y0 + rows[-1] + 1, x0 + cols[0], x0 + cols[-1] + 1
    return Blob(x0=x0, y0=y0, rgba=rgba, mask=m, area=area, centroid=np.array([cx, cy]),
                bbox=(bx0, by0, bx1, by1), bottom=float(by1) - 0.5, radius=radius,
                colour=np.asarray(colour, np.float64), border=bool(border))
