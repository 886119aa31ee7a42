"""Compiled per-pixel kernels of extraction (numba, cached on disk, GIL released).

The full-frame work per frame is one pass over every other pixel of every other
row: the squared colour distance to the background, the threshold, and a count
of foreground samples per ``block x block`` cell. Only the cells that fill up
get a full-resolution mask (:func:`foreground_window_strict`), and only those crops see
morphology (:mod:`._matte_kernels`), so the cost follows the creatures, not the
frame size. The running median background visits every pixel anyway (it
updates the plate), so it makes the full mask in the same pass.

Calibration: the per-pixel medians of the sampled frames (:func:`median_u8`,
:func:`median_distance`) by bitwise selection, which vectorises over rows.
Tiles: :func:`render_tiles` resamples the cut-outs.
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._morphology import square as _square


@njit(cache=True, nogil=True)
def _median_bin(hist, n):
    """The bin holding the median of ``n > 0`` samples counted in ``hist``."""
    half = (n + 1) // 2
    acc = 0
    for k in range(hist.shape[0]):
        acc += hist[k]
        if acc >= half:
            return k
    return hist.shape[0] - 1


@njit(cache=True, nogil=True)
def lighting_gain(frame, plate_luma, step, lo, hi):
    """Median ratio of frame to plate brightness on a sparse grid.

    ``plate_luma`` is the plate's R+G+B at every ``step``-th pixel and row (offset
    ``step // 2``); points darker than 30 are skipped. A creature covers a
    minority of the points, so the median is the global lighting change. The
    median comes from a 1024-bin histogram over ``[lo, hi]`` (linear time), which
    is also the clamp.
    """
    gh, gw = plate_luma.shape
    bins = 1024
    hist = np.zeros(bins, np.int64)
    n = 0
    off = step // 2
    width = (hi - lo) / bins
    for i in range(gh):
        y = off + i * step
        for j in range(gw):
            pl = plate_luma[i, j]
            if pl <= 30.0:
                continue
            x = off + j * step
            f = np.float32(frame[y, x, 0]) + np.float32(frame[y, x, 1]) + np.float32(frame[y, x, 2])
            k = int((f / pl - lo) / width)
            hist[min(max(k, 0), bins - 1)] += 1
            n += 1
    if n == 0:
        return 1.0
    return lo + (_median_bin(hist, n) + 0.5) * width


@njit(cache=True, nogil=True)
def foreground_running(frame, background, tau2, step, block, mask, counts):
    """Threshold every pixel into ``mask`` and count per cell (as
    :func:`foreground_coarse_shadow` with ``step = 1``, no gain), then move the
    background towards the frame.

    The background is an approximate running median (a sigma-delta estimator):
    each channel moves by at most ``step`` levels per frame towards the frame, so it
    follows slow lighting drift but not a creature passing by. Under foreground
    pixels it moves 16 times slower still, so a creature that pauses is not
    absorbed quickly.
    """
    H, W = mask.shape
    counts[:] = 0
    slow = step / 16.0
    for y in range(H):
        by = y // block
        for x in range(W):
            d0 = np.float32(frame[y, x, 0]) - background[y, x, 0]
            d1 = np.float32(frame[y, x, 1]) - background[y, x, 1]
            d2 = np.float32(frame[y, x, 2]) - background[y, x, 2]
            fg = d0 * d0 + d1 * d1 + d2 * d2 > tau2[y, x]
            s = slow if fg else step
            if fg:
                mask[y, x] = 1
                counts[by, x // block] += 1
            else:
                mask[y, x] = 0
            background[y, x, 0] += min(max(d0, -s), s)
            background[y, x, 1] += min(max(d1, -s), s)
            background[y, x, 2] += min(max(d2, -s), s)


@njit(cache=True, nogil=True)
def median_distance(frames, background, gains, step, i0, i1, out):
    """Per-pixel median over samples of ``|frame - gain * background|``, on a
    sparse grid: ``out[i, j]`` is the median at frame pixel ``(i * step, j * step)``,
    for rows ``i0 <= i < i1``.

    The local noise level: a creature covers any one pixel in a minority of the
    samples, so it does not move the median.

    Parameters
    ----------
    frames : (S, H, W, 3) uint8
    background : (H, W, 3) float32
    gains : (S,) float32
        Lighting gain of each sample.
    step : int
    i0, i1 : int
        Rows of ``out`` to fill.
    out : (ceil(H / step), ceil(W / step)) float32

    The median (of the squared distances, then the root; the mean of the middle
    two for an even count, as ``np.median``) is found bit by bit, as in
    :func:`median_u8`: non-negative float32 values order like their bit
    patterns as int32, so the counts over whole rows vectorise.
    """
    S = frames.shape[0]
    gw = out.shape[1]
    lo_k = (S - 1) // 2
    hi_k = S // 2
    d2 = np.empty((S, gw), np.float32)
    bits = d2.view(np.int32)
    cand = np.empty(gw, np.int32)
    below = np.empty(gw, np.int32)
    middle = np.empty(gw, np.float32)
    for i in range(i0, i1):
        y = i * step
        for s in range(S):
            g = gains[s]
            for j in range(gw):
                x = j * step
                acc = np.float32(0.0)
                for c in range(3):
                    d = np.float32(frames[s, y, x, c]) - g * background[y, x, c]
                    acc += d * d
                d2[s, j] = acc
        for k in (lo_k, hi_k):
            cand[:] = 0
            for bit in range(30, -1, -1):
                b = np.int32(1 << bit)
                below[:] = 0
                for s in range(S):
                    for j in range(gw):
                        below[j] += bits[s, j] < (cand[j] | b)
                for j in range(gw):
                    if below[j] <= k:
                        cand[j] |= b
            value = cand.view(np.float32)
            if k == lo_k:
                middle[:] = value
            else:
                for j in range(gw):
                    middle[j] = np.float32(0.5) * (middle[j] + value[j])
            if lo_k == hi_k:
                break
        for j in range(gw):
            out[i, j] = np.sqrt(middle[j])


@njit(cache=True, nogil=True)
def median_u8(stack, y0, y1, out):
    """Per-pixel, per-channel median of ``(S, H, W, C)`` uint8 samples, rows
    ``[y0, y1)``, into ``out`` (H, W, C) float32 (as ``np.median(stack, axis=0)``).

    The k-th smallest of uint8 values, found bit by bit from the top: the largest
    ``v`` with at most ``k`` samples below ``v``. Each of the 8 rounds counts over
    whole rows, which vectorises, so this is ~10x faster than sorting per pixel.
    """
    S, H, W, C = stack.shape
    n = W * C
    lo_k = (S - 1) // 2
    hi_k = S // 2
    cand = np.empty(n, np.uint8)
    below = np.empty(n, np.int32)
    for y in range(y0, y1):
        o = out[y].reshape(n)
        for k in (lo_k, hi_k):
            cand[:] = 0
            for bit in range(7, -1, -1):
                b = np.uint8(1 << bit)
                below[:] = 0
                for s in range(S):
                    row = stack[s, y].reshape(n)
                    for i in range(n):
                        below[i] += row[i] < (cand[i] | b)
                for i in range(n):
                    if below[i] <= k:
                        cand[i] |= b
            if k == lo_k:
                for i in range(n):
                    o[i] = cand[i]
            else:
                for i in range(n):
                    o[i] = np.float32(0.5) * (o[i] + np.float32(cand[i]))
            if lo_k == hi_k:
                break


@njit(cache=True, nogil=True)
def _sat_box4(sat, h, w, xa, ya, xb, yb, total):
    """Integral of each of the 4 channels over the box ``[xa, xb] x [ya, yb]``
    (pixel units, pixel ``i`` spans ``[i - 0.5, i + 0.5]``) into ``total``, from
    a summed-area table (entry ``(i, j)`` sums pixels ``[0, i) x [0, j)``, rows of
    ``(w + 1) * 4``). The table is interpolated bilinearly, which is exact for a
    piecewise-constant image."""
    stride = (w + 1) * 4
    for c in range(4):
        total[c] = 0.0
    for corner in range(4):
        x = xb if corner & 1 else xa
        y = yb if corner & 2 else ya
        sign = 1.0 if (corner == 0 or corner == 3) else -1.0
        # Continuous coordinate t maps to table position t + 0.5.
        tx = min(max(x + 0.5, 0.0), float(w))
        ty = min(max(y + 0.5, 0.0), float(h))
        ix = min(int(tx), w - 1)
        iy = min(int(ty), h - 1)
        fx = tx - ix
        fy = ty - iy
        q00 = iy * stride + ix * 4
        q01 = q00 + 4
        q10 = q00 + stride
        q11 = q10 + 4
        for c in range(4):
            v = (sat[q00 + c] * (1 - fx) + sat[q01 + c] * fx) * (1 - fy) \
                + (sat[q10 + c] * (1 - fx) + sat[q11 + c] * fx) * fy
            total[c] += sign * v


@njit(cache=True, nogil=True)
def render_tiles(pixels, offsets, shapes, origins, centroids, scales, tile, out):
    """Resample premultiplied RGBA crops into square tiles centred on the centroid.

    Parameters
    ----------
    pixels : (P,) uint8
        All crops, each ``(h, w, 4)`` in C order, concatenated.
    offsets : (n,) int64
        Start of each crop in ``pixels``.
    shapes : (n, 2) int64
        ``h, w`` of each crop.
    origins : (n, 2) float64
        Frame coordinates ``x0, y0`` of each crop's pixel ``(0, 0)``.
    centroids : (n, 2) float64
        Frame coordinates of the centroid, which lands on the tile centre
        ``(tile / 2, tile / 2)`` (continuous tile coordinates, pixel ``i`` spans
        ``[i, i + 1]``).
    scales : (n,) float64
        Tile pixels per source pixel.
    tile : int
    out : (n, tile, tile, 4) uint8

    Enlarging samples bilinearly. Shrinking averages the source over each tile
    pixel's footprint exactly (a summed-area table per crop), so large creatures
    in small tiles neither alias nor cost more per tile pixel.
    """
    n = offsets.shape[0]
    half = tile / 2.0
    # One table for the whole batch, as large as the largest crop's (the
    # entries are integers, exact in float64, so the order of the sums does
    # not matter).
    largest = 0
    for i in range(n):
        largest = max(largest, (shapes[i, 0] + 1) * (shapes[i, 1] + 1) * 4)
    sat = np.empty(largest, np.float64)
    running = np.empty(4, np.float64)
    for i in range(n):
        h = shapes[i, 0]
        w = shapes[i, 1]
        base = offsets[i]
        inv = 1.0 / scales[i]
        cx = centroids[i, 0] - origins[i, 0]
        cy = centroids[i, 1] - origins[i, 1]
        if scales[i] < 1.0:
            stride = (w + 1) * 4
            sat[:stride] = 0.0
            for y in range(h):
                row = (y + 1) * stride
                for c in range(4):
                    sat[row + c] = 0.0
                    running[c] = 0.0
                for x in range(w):
                    for c in range(4):
                        running[c] += pixels[base + (y * w + x) * 4 + c]
                        sat[row + (x + 1) * 4 + c] = sat[row - stride + (x + 1) * 4 + c] \
                            + running[c]
            area = inv * inv
            total = np.empty(4, np.float64)
            for ty in range(tile):
                ya = cy + (ty - half) * inv
                yb = ya + inv
                if yb < -0.5 or ya > h - 0.5:
                    for tx in range(tile):
                        for c in range(4):
                            out[i, ty, tx, c] = 0
                    continue
                for tx in range(tile):
                    xa = cx + (tx - half) * inv
                    xb = xa + inv
                    _sat_box4(sat, h, w, xa, ya, xb, yb, total)
                    for c in range(4):
                        v = total[c] / area
                        out[i, ty, tx, c] = min(255, max(0, int(v + 0.5)))
            continue
        for ty in range(tile):
            v = cy + (ty + 0.5 - half) * inv
            for tx in range(tile):
                u = cx + (tx + 0.5 - half) * inv
                a0 = 0.0
                a1 = 0.0
                a2 = 0.0
                a3 = 0.0
                x0 = int(np.floor(u))
                y0 = int(np.floor(v))
                fx = u - x0
                fy = v - y0
                for dy in range(2):
                    yy = y0 + dy
                    if yy < 0 or yy >= h:
                        continue
                    wy = fy if dy else 1.0 - fy
                    for dx in range(2):
                        xx = x0 + dx
                        if xx < 0 or xx >= w:
                            continue
                        wgt = wy * (fx if dx else 1.0 - fx)
                        p = base + (yy * w + xx) * 4
                        a0 += wgt * pixels[p]
                        a1 += wgt * pixels[p + 1]
                        a2 += wgt * pixels[p + 2]
                        a3 += wgt * pixels[p + 3]
                out[i, ty, tx, 0] = min(255, int(a0 + 0.5))
                out[i, ty, tx, 1] = min(255, int(a1 + 0.5))
                out[i, ty, tx, 2] = min(255, int(a2 + 0.5))
                out[i, ty, tx, 3] = min(255, int(a3 + 0.5))


def render_tile_batch(crops, origins, centroids, scales, tile: int) -> np.ndarray:
    """Python front of :func:`render_tiles` for a list of ``(h, w, 4)`` uint8 crops."""
    n = len(crops)
    out = np.zeros((n, tile, tile, 4), np.uint8)
    if n == 0:
        return out
    shapes = np.array([c.shape[:2] for c in crops], np.int64).reshape(n, 2)
    sizes = shapes[:, 0] * shapes[:, 1] * 4
    offsets = np.zeros(n, np.int64)
    offsets[1:] = np.cumsum(sizes)[:-1]
    pixels = np.concatenate([c.reshape(-1) for c in crops])
    render_tiles(pixels, offsets, shapes, np.asarray(origins, np.float64).reshape(n, 2),
                 np.asarray(centroids, np.float64).reshape(n, 2),
                 np.asarray(scales, np.float64).reshape(n), int(tile), out)
    # Premultiplied: colour never exceeds alpha (rounding could break it by 1).
    np.minimum(out[..., :3], out[..., 3:4], out=out[..., :3])
    return out


# --- cast shadows and hysteresis ---------------------------------------------------
# A cast shadow darkens the background without changing its colour. Horprasert,
# Harwood & Davis, "A statistical approach for real-time robust background
# subtraction and shadow detection" (ICCV FRAME-RATE workshop, 1999) split the
# difference from the background colour b into a brightness distortion
# a = (f . b) / (b . b) (how far along b's colour line) and a chromaticity
# distortion CD = |f - a b| (how far off it). A pixel with a in [lo, hi] and a
# small CD is shadow, not foreground. Here CD is normalised by the pixel's own
# noise level (the median distance to the plate over the calibration frames)
# and, for the codec's chroma error that grows with brightness, by a share of
# the shaded colour's length.
#
# A lossy codec shifts a shadow's chroma by more than a dark, plain creature
# (blue jeans on a grey floor) differs from the floor, so one chromaticity
# tolerance cannot serve both. Pixels between a tight and a loose tolerance
# are shadow only if they also keep the background's texture: the normalised
# cross-correlation of frame and plate luma over 5x5 is high and the plate has
# texture there (a gradient/texture test, as SPEC section 13 describes for
# grey footage; shadows keep the background's edges).
#
# ``shadow`` holds (lo, hi, tight, loose, ncc, min_std); hi <= 0 turns it off.

@njit(cache=True, nogil=True, inline="always")
def _is_shadow(f0, f1, f2, b0, b1, b2, lo, hi, cd_noise2, cd_rel2):
    bb = b0 * b0 + b1 * b1 + b2 * b2
    if bb < 1.0:
        return False
    a = (f0 * b0 + f1 * b1 + f2 * b2) / bb
    if a < lo or a > hi:
        return False
    c0 = f0 - a * b0
    c1 = f1 - a * b1
    c2 = f2 - a * b2
    cd2 = c0 * c0 + c1 * c1 + c2 * c2
    return cd2 <= max(cd_noise2, cd_rel2 * a * a * bb)


@njit(cache=True, nogil=True, inline="always")
def _luma_at(img, y, x, scale):
    return scale * (np.float32(0.299) * img[y, x, 0] + np.float32(0.587) * img[y, x, 1]
                    + np.float32(0.114) * img[y, x, 2])


@njit(cache=True, nogil=True)
def _keeps_texture(frame, plate, gain, y, x, ncc_min, min_std):
    """Whether the 5x5 luma around ``(y, x)`` of the frame correlates with the plate's."""
    H, W = frame.shape[0], frame.shape[1]
    n = 0
    sf = 0.0
    sp = 0.0
    sff = 0.0
    spp = 0.0
    sfp = 0.0
    for yy in range(max(0, y - 2), min(H, y + 3)):
        for xx in range(max(0, x - 2), min(W, x + 3)):
            f = np.float64(_luma_at(frame, yy, xx, np.float32(1.0)))
            q = np.float64(_luma_at(plate, yy, xx, gain))
            n += 1
            sf += f
            sp += q
            sff += f * f
            spp += q * q
            sfp += f * q
    if n < 9:
        return False
    vf = sff / n - (sf / n) ** 2
    vp = spp / n - (sp / n) ** 2
    if vp < min_std * min_std or vf <= 1e-6:
        return False
    return (sfp / n - (sf / n) * (sp / n)) / np.sqrt(vf * vp) >= ncc_min


@njit(cache=True, nogil=True)
def shadow_at(frame, plate, gain, y, x, cd2, shadow):
    """The full cast-shadow test at pixel ``(y, x)`` (see the note above)."""
    f0 = np.float32(frame[y, x, 0])
    f1 = np.float32(frame[y, x, 1])
    f2 = np.float32(frame[y, x, 2])
    b0 = gain * plate[y, x, 0]
    b1 = gain * plate[y, x, 1]
    b2 = gain * plate[y, x, 2]
    lo, hi = shadow[0], shadow[1]
    if _is_shadow(f0, f1, f2, b0, b1, b2, lo, hi, cd2[y, x], shadow[2] * shadow[2]):
        return True
    if not _is_shadow(f0, f1, f2, b0, b1, b2, lo, hi, cd2[y, x], shadow[3] * shadow[3]):
        return False
    return _keeps_texture(frame, plate, gain, y, x, shadow[4], shadow[5])


@njit(cache=True, nogil=True)
def foreground_coarse_shadow(frame, background, gain, tau2, floor2, cd2, shadow, block, step,
                             counts):
    """Count foreground samples per cell, testing every ``step``-th pixel and row,
    and leaving out cast-shadow samples.

    The squared threshold is ``max(tau2, floor2)``: ``floor2`` is this frame's
    codec noise floor (see :func:`frame_noise`). ``cd2`` (as ``tau2``, at the
    tested pixels) is the squared chromaticity distortion a shadow may have
    from noise alone; ``shadow`` is ``(lo, hi, rel)``: the brightness
    distortion range and the relative chromaticity tolerance (see the note
    above); ``hi <= 0`` turns the shadow test off. A sample is foreground when
    ``|frame - gain * background|^2`` exceeds the threshold and it is no shadow.

    Parameters
    ----------
    frame : (H, W, 3) uint8
    background : (ceil(H/step), ceil(W/step), 3) float32
        The background at the tested pixels only (``plate[off::step, off::step]``
        with ``off = step // 2``, contiguous): a quarter of the memory traffic
        of the full plate for ``step = 2``.
    gain : float
        Global lighting gain of this frame relative to the background.
    tau2 : (ceil(H/step), ceil(W/step)) float32
        Squared colour-distance threshold at the tested pixels.
    block : int
        Cell size of ``counts`` (full-resolution pixels).
    step : int
        Test pixels ``step // 2 + k * step`` in both directions.
    counts : (ceil(H/block), ceil(W/block)) int32, out
        Foreground samples per cell.
    """
    gh, gw = tau2.shape
    H, W = frame.shape[0], frame.shape[1]
    counts[:] = 0
    off = step // 2
    lo, hi, rel2 = shadow[0], shadow[1], shadow[2] * shadow[2]
    test_shadow = hi > 0
    for i in range(gh):
        y = off + i * step
        if y >= H:
            break
        by = y // block
        for j in range(gw):
            x = off + j * step
            if x >= W:
                break
            f0 = np.float32(frame[y, x, 0])
            f1 = np.float32(frame[y, x, 1])
            f2 = np.float32(frame[y, x, 2])
            b0 = gain * background[i, j, 0]
            b1 = gain * background[i, j, 1]
            b2 = gain * background[i, j, 2]
            d0, d1, d2 = f0 - b0, f1 - b1, f2 - b2
            if d0 * d0 + d1 * d1 + d2 * d2 > max(tau2[i, j], floor2):
                if not (test_shadow and _is_shadow(f0, f1, f2, b0, b1, b2, lo, hi,
                                                   cd2[i, j], rel2)):
                    counts[by, x // block] += 1


@njit(cache=True, nogil=True)
def foreground_window_strict(frame, background, gain, tau2, floor2, cd2, shadow, high2,
                             radius, x0, y0, x1, y1, out):
    """Full-resolution mask of ``[y0:y1, x0:x1]`` with shadows left out and hysteresis.

    A pixel is foreground when its distance exceeds the threshold, it is not a
    cast shadow (``shadow[1] <= 0`` turns the test off), and it lies within
    ``radius`` px (a square) of a *strong* pixel, one whose squared distance
    exceeds ``high2`` times the threshold's. Codec blocks are weak differences
    spread over 8x8 blocks; next to a creature they pass the threshold and are
    connected to it, so connectivity alone keeps them. Requiring strong support
    nearby (hysteresis with a bounded reach) cuts them off at ``radius`` px from
    the creature's strong edge, while the creature's own soft edge, a pixel or
    two wide, stays.
    """
    h, w = y1 - y0, x1 - x0
    strong = np.zeros((h, w), np.uint8)
    lo, hi = shadow[0], shadow[1]
    tight2, loose2 = shadow[2] * shadow[2], shadow[3] * shadow[3]
    test_shadow = hi > 0
    reach = int(shadow[6]) if test_shadow else 0
    sure = np.zeros((h, w), np.uint8)     # shadow by the tight test
    maybe = np.zeros((h, w), np.uint8)    # foreground that passes only the loose test
    for y in range(y0, y1):
        for x in range(x0, x1):
            f0 = np.float32(frame[y, x, 0])
            f1 = np.float32(frame[y, x, 1])
            f2 = np.float32(frame[y, x, 2])
            b0 = gain * background[y, x, 0]
            b1 = gain * background[y, x, 1]
            b2 = gain * background[y, x, 2]
            d0, d1, d2 = f0 - b0, f1 - b1, f2 - b2
            dd = d0 * d0 + d1 * d1 + d2 * d2
            t2 = max(tau2[y, x], floor2)
            fg = dd > t2
            if fg and test_shadow:
                if _is_shadow(f0, f1, f2, b0, b1, b2, lo, hi, cd2[y, x], tight2):
                    fg = False
                    sure[y - y0, x - x0] = 1
                elif _is_shadow(f0, f1, f2, b0, b1, b2, lo, hi, cd2[y, x], loose2):
                    if _keeps_texture(frame, background, gain, y, x, shadow[4], shadow[5]):
                        fg = False
                    else:
                        maybe[y - y0, x - x0] = 1
            out[y - y0, x - x0] = fg
            if fg and dd > high2 * t2:
                strong[y - y0, x - x0] = 1
    if reach > 0:
        # A loose-test pixel next to sure shadow is shadow: the codec's chroma
        # error spreads a shadow's colour, it does not make it a creature.
        grown = _square(sure, reach, False)
        for y in range(h):
            for x in range(w):
                if maybe[y, x] and grown[y, x]:
                    out[y, x] = False
                    strong[y, x] = 0
    if radius <= 0:
        return
    near = _square(strong, radius, False)
    for y in range(h):
        for x in range(w):
            if out[y, x] and near[y, x] == 0:
                out[y, x] = False


@njit(cache=True, nogil=True)
def shadow_mask_window(frame, background, gain, cd2, shadow, x0, y0, x1, y1, out):
    """Which pixels of ``[y0:y1, x0:x1]`` look like cast shadow (the test alone)."""
    for y in range(y0, y1):
        for x in range(x0, x1):
            out[y - y0, x - x0] = shadow_at(frame, background, gain, y, x, cd2, shadow)


@njit(cache=True, nogil=True)
def frame_noise(frame, background, gain, step, stride):
    """This frame's noise level: the median distance to the background over
    every ``stride``-th tested pixel (``background`` as in
    :func:`foreground_coarse_shadow`, tested pixels ``step // 2 + k * step``).

    Lossy codecs re-quantise a static background differently from frame to
    frame (quality swings between key, reference and other frames), and the
    calibration frames, mostly key or reference frames, can look far cleaner
    than the rest; the creatures cover a minority of the pixels, so the median
    is the codec's noise in this frame. From a 0.25-level histogram to 64.
    """
    gh, gw = background.shape[0], background.shape[1]
    H, W = frame.shape[0], frame.shape[1]
    bins = 256
    hist = np.zeros(bins, np.int64)
    n = 0
    off = step // 2
    for i in range(0, gh, stride):
        y = off + i * step
        if y >= H:
            break
        for j in range(0, gw, stride):
            x = off + j * step
            if x >= W:
                break
            d0 = np.float32(frame[y, x, 0]) - gain * background[i, j, 0]
            d1 = np.float32(frame[y, x, 1]) - gain * background[i, j, 1]
            d2 = np.float32(frame[y, x, 2]) - gain * background[i, j, 2]
            k = int(4.0 * np.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
            hist[min(k, bins - 1)] += 1
            n += 1
    if n == 0:
        return 0.0
    return (_median_bin(hist, n) + 0.5) / 4.0
