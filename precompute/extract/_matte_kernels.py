"""Compiled crop kernels of extraction: morphology, components and the soft matte.

These replace chains of a dozen scipy.ndimage and numpy calls per crop with one
pass each over the crop (numba, cached on disk, GIL released). They keep the
same definitions as the scipy versions they replace:

* components are numbered in raster order of their first pixel, like
  ``scipy.ndimage.label``;
* binary erosion and dilation by squares and the cross use the same boundary
  rules as the ``minimum_filter`` / ``maximum_filter`` calls they stand for;
* box means and the Gaussian feather are separable, accumulated in float64.

So a crop's cleaned mask and components are exactly the scipy ones; the soft
alpha can differ from the float32 scipy filters only in the last bits.
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._kernels import shadow_at
from ._morphology import square as _square


# --- components ----------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _runs(mask, value):
    """Runs of ``mask == value`` per row: ``(row, x0, x1)`` arrays (x1 exclusive),
    in raster order, and where each row's runs start (``row_start``, h + 1)."""
    h, w = mask.shape
    cap = h * ((w + 1) // 2 + 1)
    ry = np.empty(cap, np.int32)
    rx0 = np.empty(cap, np.int32)
    rx1 = np.empty(cap, np.int32)
    row_start = np.empty(h + 1, np.int32)
    n = 0
    for y in range(h):
        row_start[y] = n
        x = 0
        while x < w:
            if mask[y, x] != value:
                x += 1
                continue
            x0 = x
            while x < w and mask[y, x] == value:
                x += 1
            ry[n] = y
            rx0[n] = x0
            rx1[n] = x
            n += 1
    row_start[h] = n
    return ry[:n], rx0[:n], rx1[:n], row_start


@njit(cache=True, nogil=True)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@njit(cache=True, nogil=True)
def _run_components(ry, rx0, rx1, row_start, h, eight):
    """Component of every run (0-based, numbered by first run) and the count.

    Runs on neighbouring rows join when they overlap (8-connected: also when
    they touch diagonally). Union by the smaller index keeps each component's
    first run as its root, so numbering roots in run order numbers components in
    raster order of their first pixel.
    """
    n = ry.shape[0]
    parent = np.arange(n).astype(np.int32)
    slack = 1 if eight else 0
    for y in range(1, h):
        i = row_start[y - 1]
        i_end = row_start[y]
        for j in range(row_start[y], row_start[y + 1]):
            # skip runs of the row above that end before this one starts
            while i < i_end and rx1[i] + slack <= rx0[j]:
                i += 1
            k = i
            while k < i_end and rx0[k] < rx1[j] + slack:
                a = _find(parent, j)
                b = _find(parent, k)
                if a != b:
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
                k += 1
    comp = np.empty(n, np.int32)
    count = 0
    for j in range(n):
        root = _find(parent, j)
        if root == j:
            comp[j] = count
            count += 1
        else:
            comp[j] = comp[root]
    return comp, count


@njit(cache=True, nogil=True)
def label_components(mask, eight):
    """Connected components of a 2-D bool mask.

    Parameters
    ----------
    mask : (h, w) bool
    eight : bool
        8-connected (True) or 4-connected (False).

    Returns
    -------
    labels : (h, w) int32
        0 for background, 1..n numbered in raster order of each component's first
        pixel (as ``scipy.ndimage.label``).
    n : int
    sizes : (n,) int64
        Pixels per component.
    boxes : (n, 4) int64
        ``y0, x0, y1, x1`` (exclusive) per component.

    Works on runs of pixels along rows (union-find between overlapping runs of
    neighbouring rows), so the cost follows the outline, not the area.
    """
    h, w = mask.shape
    ry, rx0, rx1, row_start = _runs(mask, True)
    comp, n = _run_components(ry, rx0, rx1, row_start, h, eight)
    labels = np.zeros((h, w), np.int32)
    sizes = np.zeros(n, np.int64)
    boxes = np.empty((n, 4), np.int64)
    boxes[:, 0] = h
    boxes[:, 1] = w
    boxes[:, 2] = 0
    boxes[:, 3] = 0
    for j in range(ry.shape[0]):
        k = comp[j]
        y = ry[j]
        for x in range(rx0[j], rx1[j]):
            labels[y, x] = k + 1
        sizes[k] += rx1[j] - rx0[j]
        boxes[k, 0] = min(boxes[k, 0], y)
        boxes[k, 1] = min(boxes[k, 1], rx0[j])
        boxes[k, 2] = max(boxes[k, 2], y + 1)
        boxes[k, 3] = max(boxes[k, 3], rx1[j])
    return labels, n, sizes, boxes


@njit(cache=True, nogil=True)
def fill_holes(m):
    """Fill background regions that do not reach the crop edge (4-connected)."""
    h, w = m.shape
    ry, rx0, rx1, row_start = _runs(m, False)
    comp, n = _run_components(ry, rx0, rx1, row_start, h, False)
    edge = np.zeros(n, np.bool_)
    for j in range(ry.shape[0]):
        if ry[j] == 0 or ry[j] == h - 1 or rx0[j] == 0 or rx1[j] == w:
            edge[comp[j]] = True
    out = m.copy()
    for j in range(ry.shape[0]):
        if not edge[comp[j]]:
            y = ry[j]
            for x in range(rx0[j], rx1[j]):
                out[y, x] = True
    return out


# --- binary morphology -------------------------------------------------------------
# Square windows by running counts along rows, then columns (0/1 uint8 arrays):
# dilation is "count > 0", erosion "count == 2r + 1" with pixels beyond the
# edge counting 0 (the ``mode="constant"`` min/max filters).

@njit(cache=True, nogil=True)
def clean_mask(crop, close_iterations):
    """Opening by a 3x3 cross, closing by a ``2 * close_iterations + 1`` square,
    hole filling: the cleaning of a candidate crop.

    The opening treats pixels beyond the crop as background. The closing treats
    the crop as continued by its edge pixels (replication), so it does not
    erode what touches the crop edge.
    """
    h, w = crop.shape
    # Opening by the cross (pixels beyond the crop are background): erosion keeps
    # a pixel whose four neighbours are set, dilation sets the four neighbours.
    eroded = np.zeros((h, w), np.uint8)
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            eroded[y, x] = crop[y, x] & crop[y - 1, x] & crop[y + 1, x] \
                & crop[y, x - 1] & crop[y, x + 1]
    opened = np.zeros((h, w), np.uint8)
    for y in range(h):
        for x in range(w):
            v = eroded[y, x]
            if y > 0:
                v |= eroded[y - 1, x]
            if y < h - 1:
                v |= eroded[y + 1, x]
            if x > 0:
                v |= eroded[y, x - 1]
            if x < w - 1:
                v |= eroded[y, x + 1]
            opened[y, x] = v
    # Closing with edge replication: pad by 2r with edge pixels; the dilation is
    # then exact on the crop widened by r, and the erosion on the crop.
    r = close_iterations
    q = 2 * r
    padded = np.empty((h + 2 * q, w + 2 * q), np.uint8)
    for yp in range(h + 2 * q):
        y = min(max(yp - q, 0), h - 1)
        for xp in range(w + 2 * q):
            padded[yp, xp] = opened[y, min(max(xp - q, 0), w - 1)]
    closed = _square(_square(padded, r, False), r, True)
    out = np.empty((h, w), np.bool_)
    for y in range(h):
        for x in range(w):
            out[y, x] = closed[y + q, x + q] != 0
    return fill_holes(out)


@njit(cache=True, nogil=True)
def candidate_cells(counts, min_cell_count):
    """Candidate regions on the cell grid.

    Cells with at least ``min_cell_count`` foreground samples, grown by one cell
    (3x3), labelled 8-connected.

    Returns
    -------
    labels : (gh, gw) int32
    n : int
    boxes : (n, 4) int64
        ``y0, x0, y1, x1`` in cells (exclusive).
    samples : (n,) int64
        Foreground samples in each region's cells.
    """
    gh, gw = counts.shape
    cells = np.zeros((gh, gw), np.bool_)
    for y in range(gh):
        for x in range(gw):
            if counts[y, x] >= min_cell_count:
                for dy in range(-1, 2):
                    yy = y + dy
                    if yy < 0 or yy >= gh:
                        continue
                    for dx in range(-1, 2):
                        xx = x + dx
                        if 0 <= xx < gw:
                            cells[yy, xx] = True
    labels, n, sizes, boxes = label_components(cells, True)
    samples = np.zeros(n, np.int64)
    for y in range(gh):
        for x in range(gw):
            k = labels[y, x]
            if k > 0:
                samples[k - 1] += counts[y, x]
    return labels, n, boxes, samples


@njit(cache=True, nogil=True)
def keep_region(crop, labels, label, cy0, cx0, block):
    """``crop &= (cell label == label)``, the crop's pixel (0, 0) lying at cell
    ``(cy0, cx0)``'s corner."""
    h, w = crop.shape
    for y in range(h):
        row = cy0 + y // block
        for x in range(w):
            if crop[y, x] and labels[row, cx0 + x // block] != label:
                crop[y, x] = False


# --- the soft matte ----------------------------------------------------------------

@njit(cache=True, nogil=True)
def _interior_tables(distance, interior):
    """Summed-area tables of ``distance`` over the interior and of the interior
    count: entry ``(i, j)`` sums pixels ``[0, i) x [0, j)``."""
    h, w = distance.shape
    sd = np.zeros((h + 1, w + 1), np.float64)
    sn = np.zeros((h + 1, w + 1), np.float64)
    for y in range(h):
        row_d = 0.0
        row_n = 0.0
        for x in range(w):
            if interior[y, x]:
                row_d += distance[y, x]
                row_n += 1.0
            sd[y + 1, x + 1] = sd[y, x + 1] + row_d
            sn[y + 1, x + 1] = sn[y, x + 1] + row_n
    return sd, sn


@njit(cache=True, nogil=True)
def _row_extents(a):
    """Per row, the first and one past the last nonzero column (0, 0 if none)."""
    h, w = a.shape
    lo = np.zeros(h, np.int64)
    hi = np.zeros(h, np.int64)
    for y in range(h):
        x = 0
        while x < w and a[y, x] == 0:
            x += 1
        if x == w:
            continue
        e = w
        while a[y, e - 1] == 0:
            e -= 1
        lo[y] = x
        hi[y] = e
    return lo, hi


@njit(cache=True, nogil=True)
def _separable_blur(alpha, weights, lo, hi):
    """Correlate with ``weights`` (odd length) along y then x; zero outside.

    ``lo, hi`` (from :func:`_row_extents`) bound the nonzero columns of each
    row; outside them the sums are of zeros, so they are skipped (the results
    are the same, term by term, as the plain double loop).
    """
    h, w = alpha.shape
    r = weights.shape[0] // 2
    out = np.zeros((h, w), np.float32)
    column = np.zeros(w, np.float64)
    acc = np.zeros(w, np.float64)
    for y in range(h):
        # The columns this output row can see: rows y - r .. y + r.
        xa = w
        xb = 0
        for yy in range(max(0, y - r), min(h, y + r + 1)):
            if hi[yy] > lo[yy]:
                xa = min(xa, lo[yy])
                xb = max(xb, hi[yy])
        if xb <= xa:
            continue
        for x in range(xa, xb):
            column[x] = 0.0
        for k in range(-r, r + 1):
            yy = y + k
            if yy < 0 or yy >= h:
                continue
            wk = weights[k + r]
            for x in range(xa, xb):
                column[x] += wk * alpha[yy, x]
        oa = max(0, xa - r)
        ob = min(w, xb + r)
        for x in range(oa, ob):
            acc[x] = 0.0
        for k in range(-r, r + 1):
            wk = weights[k + r]
            # acc[x] += wk * column[x + k] where x + k lies in [xa, xb)
            ta = max(oa, xa - k)
            tb = min(ob, xb - k)
            for x in range(ta, tb):
                acc[x] += wk * column[x + k]
        for x in range(oa, ob):
            out[y, x] = acc[x]
    return out


@njit(cache=True, nogil=True)
def blob_matte(frame, plate, gain, threshold, comp, label, cy0, cx0, box, pad, weights,
               cd2, shadow):
    """The premultiplied RGBA cut-out of one component and its measurements.

    Parameters
    ----------
    frame : (H, W, 3) uint8
    plate : (H, W, 3) float32
        Background; ``gain`` its lighting gain for this frame.
    threshold : float
        Foreground threshold (colour distance).
    comp : (h, w) int32
        Component labels of a crop whose pixel (0, 0) is frame pixel
        ``(cx0, cy0)``; this blob is ``label``, with box ``(y0, x0, y1, x1)`` in
        crop pixels.
    pad : int
        Room around the box for the feathered edge.
    weights : (2k+1,) float64
        The feather's 1-D Gaussian (``[1.0]`` for none).
    cd2, shadow
        The cast-shadow test of :func:`~._kernels.foreground_window_strict`
        (``shadow[1] <= 0``: off). Outside the interior, pixels that look like
        shadow get alpha 0: a shadow is far from the plate, so the soft edge
        would otherwise fade the creature into its own shadow.

    The alpha is the difference matte (see :func:`~._segment.difference_matte`)
    blurred by ``weights``.

    Returns
    -------
    (x0, y0, rgba, mask, area, cx, cy, radius, hist, bx0, by0, bx1, by1, border)
        ``rgba`` (h, w, 4) uint8 premultiplied with pixel (0, 0) at frame
        ``(x0, y0)``, ``mask`` = alpha >= 0.5, ``hist`` the 64-bin colour counts
        under the mask, ``(bx0, by0, bx1, by1)`` the mask's box (the
        component's box if the mask is empty), ``border`` whether the component
        touches the frame border.
    """
    H, W = frame.shape[0], frame.shape[1]
    by0 = box[0] + cy0
    bx0 = box[1] + cx0
    by1 = box[2] + cy0
    bx1 = box[3] + cx0
    x0 = max(0, bx0 - pad)
    y0 = max(0, by0 - pad)
    x1 = min(W, bx1 + pad)
    y1 = min(H, by1 + pad)
    h = y1 - y0
    w = x1 - x0
    m = np.zeros((h, w), np.uint8)
    for y in range(by0, by1):
        for x in range(bx0, bx1):
            m[y - y0, x - x0] = comp[y - cy0, x - cx0] == label
    # The colour distance where the matte can be soft or is interior: on the
    # mask grown by one pixel (row by row, within its extent).
    near = _square(m, 1, False)
    near_lo, near_hi = _row_extents(near)
    distance = np.zeros((h, w), np.float32)
    g = np.float32(gain)
    for y in range(h):
        for x in range(near_lo[y], near_hi[y]):
            acc = np.float32(0.0)
            for c in range(3):
                d = np.float32(frame[y + y0, x + x0, c]) - g * plate[y + y0, x + x0, c]
                acc += d * d
            distance[y, x] = np.sqrt(acc)
    # Difference matte: interior = mask eroded by a 5x5 square (outside the window
    # counts as background); contrast = mean interior distance within 9x9.
    interior = _square(m, 2, True)
    n_interior = 0
    for y in range(h):
        for x in range(w):
            n_interior += interior[y, x]
    if n_interior < 4:
        interior = m.copy()
    sd, sn = _interior_tables(distance, interior)
    n_interior = sn[h, w]
    fallback = sd[h, w] / n_interior if n_interior > 0 else 2.0 * threshold
    alpha = np.zeros((h, w), np.float32)
    noise = 0.5 * threshold
    r = 4
    test_shadow = shadow[1] > 0
    for y in range(h):
        ya = max(y - r, 0)
        yb = min(y + r + 1, h)
        for x in range(near_lo[y], near_hi[y]):
            if interior[y, x]:
                alpha[y, x] = 1.0
            elif near[y, x]:
                d = distance[y, x]
                if d < noise:
                    continue
                if test_shadow and shadow_at(frame, plate, g, y + y0, x + x0, cd2, shadow):
                    continue
                xa = max(x - r, 0)
                xb = min(x + r + 1, w)
                count = sn[yb, xb] - sn[ya, xb] - sn[yb, xa] + sn[ya, xa]
                if count > 0.5:
                    contrast = (sd[yb, xb] - sd[ya, xb] - sd[yb, xa] + sd[ya, xa]) / count
                else:
                    contrast = fallback
                contrast = max(contrast, threshold)
                alpha[y, x] = min(max(d / contrast, 0.0), 1.0)
    if weights.shape[0] > 1:
        alpha = _separable_blur(alpha, weights, near_lo, near_hi)
    lo, hi = _row_extents(alpha)
    # Measurements of the soft matte, the cut-out and its colours, in one pass
    # over each row's nonzero extent (alpha, and so the cut-out, is 0 elsewhere).
    mask = np.zeros((h, w), np.bool_)
    rgba = np.zeros((h, w, 4), np.uint8)
    hist = np.zeros(64, np.int64)
    area = 0.0
    sx = 0.0
    sy = 0.0
    sxa, sxb, sya, syb = w, -1, h, -1
    mxa, mxb, mya, myb = w, -1, h, -1
    for y in range(h):
        row_area = 0.0
        for x in range(lo[y], hi[y]):
            av = alpha[y, x]
            a = np.float64(av)
            row_area += a
            sx += a * x
            if av > 0.02:
                sxa = min(sxa, x)
                sxb = max(sxb, x)
                sya = min(sya, y)
                syb = max(syb, y)
            v = av * np.float32(255.0) + np.float32(0.5)
            v = min(max(v, np.float32(0.0)), np.float32(255.0))
            a8 = np.uint8(v)
            s = np.float64(a8) / 255.0
            rr = frame[y + y0, x + x0, 0]
            gg = frame[y + y0, x + x0, 1]
            bb = frame[y + y0, x + x0, 2]
            rgba[y, x, 0] = np.uint8(np.float64(rr) * s + 0.5)
            rgba[y, x, 1] = np.uint8(np.float64(gg) * s + 0.5)
            rgba[y, x, 2] = np.uint8(np.float64(bb) * s + 0.5)
            rgba[y, x, 3] = a8
            if av >= 0.5:
                mask[y, x] = True
                mxa = min(mxa, x)
                mxb = max(mxb, x)
                mya = min(mya, y)
                myb = max(myb, y)
                hist[(rr >> 6) * 16 + (gg >> 6) * 4 + (bb >> 6)] += 1
        area += row_area
        sy += row_area * y
    cx = sx / area + x0 if area > 0 else 0.5 * (bx0 + bx1 - 1)
    cy = sy / area + y0 if area > 0 else 0.5 * (by0 + by1 - 1)
    radius = 0.5
    if sxb >= 0:
        radius = max(max(abs(sxa + x0 - cx), abs(sxb + x0 - cx)),
                     max(abs(sya + y0 - cy), abs(syb + y0 - cy))) + 0.5
    border = bx0 == 0 or by0 == 0 or bx1 == W or by1 == H
    if mxb >= 0:
        by0, by1, bx0, bx1 = y0 + mya, y0 + myb + 1, x0 + mxa, x0 + mxb + 1
    return (x0, y0, rgba, mask, area, cx, cy, radius, hist, bx0, by0, bx1, by1, border)
