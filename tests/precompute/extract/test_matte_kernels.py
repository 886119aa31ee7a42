"""The compiled crop kernels against their scipy definitions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from vsprite.precompute.extract import _matte_kernels as mk
from vsprite.precompute.extract._segment import _feather_weights, clean_crop, difference_matte

_SQUARE = np.ones((3, 3), bool)


def _random_masks(seed, count=120):
    """Noise, blobs, stripes, empty and full masks, sizes 1x1 to 60x60."""
    rng = np.random.default_rng(seed)
    for trial in range(count):
        h, w = (int(v) for v in rng.integers(1, 61, 2))
        kind = trial % 5
        if kind == 0:
            m = rng.random((h, w)) < rng.uniform(0.1, 0.9)
        elif kind == 1:  # a few blobs with holes
            m = ndimage.binary_dilation(rng.random((h, w)) < 0.03, iterations=3)
            m &= ~(rng.random((h, w)) < 0.05)
        elif kind == 2:  # diagonal stripes: 8- and 4-connectivity differ
            yy, xx = np.mgrid[:h, :w]
            m = (yy + xx) % int(rng.integers(2, 5)) == 0
        elif kind == 3:
            m = np.zeros((h, w), bool)
        else:
            m = np.ones((h, w), bool)
        yield m


@pytest.mark.parametrize("eight", [True, False])
def test_labels_match_scipy(eight):
    for m in _random_masks(1):
        labels, n, sizes, boxes = mk.label_components(m, eight)
        ref, ref_n = ndimage.label(m, structure=_SQUARE if eight else None)
        assert n == ref_n
        np.testing.assert_array_equal(labels, ref)
        if n:
            np.testing.assert_array_equal(sizes, np.bincount(ref.ravel())[1:])
            expected = [(s[0].start, s[1].start, s[0].stop, s[1].stop)
                        for s in ndimage.find_objects(ref)]
            np.testing.assert_array_equal(boxes, np.array(expected).reshape(-1, 4))


def test_fill_holes_matches_scipy():
    for m in _random_masks(2):
        np.testing.assert_array_equal(mk.fill_holes(m), ndimage.binary_fill_holes(m))
    # A hole when the mask covers the whole crop edge is filled too.
    ring = np.ones((7, 7), bool)
    ring[3, 3] = False
    assert mk.fill_holes(ring).all()


@pytest.mark.parametrize("close_iterations", [1, 2, 3])
def test_clean_mask_matches_the_scipy_reference(close_iterations):
    for m in _random_masks(3):
        np.testing.assert_array_equal(mk.clean_mask(m, close_iterations),
                                      clean_crop(m, close_iterations))


@pytest.mark.parametrize("erode", [True, False])
@pytest.mark.parametrize("r", [1, 2])
def test_square_filters_match_scipy(erode, r):
    f = ndimage.minimum_filter if erode else ndimage.maximum_filter
    for m in _random_masks(4, 40):
        got = mk._square(m.view(np.uint8), r, erode).view(bool)
        ref = f(m.view(np.uint8), size=2 * r + 1, mode="constant", cval=0) != 0
        np.testing.assert_array_equal(got, ref)


def test_candidate_cells_match_scipy():
    rng = np.random.default_rng(5)
    counts = (rng.random((30, 40)) < 0.04) * rng.integers(1, 20, (30, 40))
    counts = counts.astype(np.int32)
    labels, n, boxes, samples = mk.candidate_cells(counts, 6)
    cells = ndimage.binary_dilation(counts >= 6, structure=_SQUARE)
    ref, ref_n = ndimage.label(cells, structure=_SQUARE)
    assert n == ref_n > 3
    np.testing.assert_array_equal(labels, ref)
    np.testing.assert_array_equal(samples, ndimage.sum(counts, ref, np.arange(1, n + 1)))


def test_blur_skips_only_zeros():
    rng = np.random.default_rng(6)
    weights = _feather_weights(1.0)
    for m in list(_random_masks(7, 25)):
        alpha = (m * rng.random(m.shape)).astype(np.float32)
        lo, hi = mk._row_extents(alpha)
        got = mk._separable_blur(alpha, weights, lo, hi)
        ref = ndimage.gaussian_filter(alpha.astype(np.float64), 1.0, mode="constant",
                                      truncate=3.0)
        np.testing.assert_allclose(got, ref, atol=1e-6)


def _scene(seed=8, H=90, W=120):
    """A textured plate and a frame with an ellipse of another colour, noisy."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:H, :W]
    plate = (120 + 40 * np.sin(xx / 7.0)[..., None] * np.array([1.0, 0.5, -0.3])
             + 20 * np.cos(yy / 5.0)[..., None]).astype(np.float32)
    inside = ((yy - 45) / 18.0) ** 2 + ((xx - 60) / 30.0) ** 2 < 1.0
    frame = plate + rng.normal(0, 2.0, plate.shape)
    frame[inside] = [200.0, 60.0, 40.0] + rng.normal(0, 2.0, (inside.sum(), 3))
    return np.clip(frame + 0.5, 0, 255).astype(np.uint8), plate, inside


def test_blob_matte_matches_the_scipy_reference():
    frame, plate, inside = _scene()
    gain, threshold, feather = 1.02, 12.0, 1.0
    comp, n, sizes, boxes = mk.label_components(inside, True)
    pad = int(np.ceil(3 * feather)) + 2
    (x0, y0, rgba, mask, area, cx, cy, radius, hist, bx0, by0, bx1, by1,
     border) = mk.blob_matte(frame, plate, np.float32(gain), threshold, comp, 1, 0, 0,
                             boxes[0], pad, _feather_weights(feather),
                             np.zeros((1, 1), np.float32), np.zeros(7, np.float32))
    # The reference: the same window, difference_matte and gaussian_filter.
    h, w = rgba.shape[:2]
    m = inside[y0:y0 + h, x0:x0 + w]
    d = frame[y0:y0 + h, x0:x0 + w].astype(np.float32) - np.float32(gain) * plate[y0:y0 + h,
                                                                               x0:x0 + w]
    distance = np.sqrt((d * d).sum(axis=-1))
    alpha = ndimage.gaussian_filter(difference_matte(m, distance, threshold), feather,
                                    mode="constant", truncate=3.0)
    a8 = np.clip(alpha * 255.0 + 0.5, 0, 255).astype(np.uint8)
    assert np.abs(rgba[..., 3].astype(int) - a8).max() <= 1
    assert area == pytest.approx(alpha.sum(), rel=1e-5)
    ys, xs = np.mgrid[:h, :w]
    assert cx == pytest.approx((alpha * xs).sum() / alpha.sum() + x0, abs=1e-4)
    assert cy == pytest.approx((alpha * ys).sum() / alpha.sum() + y0, abs=1e-4)
    # The kernel is compiled for this CPU (FMA, fast-math): its alpha may differ
    # from scipy's in the last bits, so a pixel within a hair of 0.5 may fall
    # either side, and a premultiplied value a hair from .5 may round either way.
    differ = mask != (alpha >= 0.5)
    assert (np.abs(alpha[differ] - 0.5) < 1e-4).all()
    # Premultiplied colour, the colour histogram under the mask, the boxes.
    expect = (frame[y0:y0 + h, x0:x0 + w].astype(np.float32) * (rgba[..., 3:] / 255.0)
              + 0.5).astype(np.uint8)
    assert np.abs(rgba[..., :3].astype(int) - expect).max() <= 1
    assert (rgba[..., :3] == expect).mean() > 0.99
    q = (frame[y0:y0 + h, x0:x0 + w][mask] >> 6).astype(np.int64)
    np.testing.assert_array_equal(hist, np.bincount(q[:, 0] * 16 + q[:, 1] * 4 + q[:, 2],
                                                    minlength=64))
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    assert (bx0, by0, bx1, by1) == (x0 + cols[0], y0 + rows[0], x0 + cols[-1] + 1,
                                    y0 + rows[-1] + 1)
    assert not border
    # The matte's edge is soft: partial alpha on a band around the ellipse.
    soft = (rgba[..., 3] > 20) & (rgba[..., 3] < 235)
    assert 0.05 < soft.sum() / inside.sum() < 0.5
