"""Per-frame and calibration kernels against plain numpy."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.precompute.extract import _kernels as k
from vsprite.precompute.extract._background import median_plate


@pytest.mark.parametrize("samples", [1, 2, 7, 30, 31])
def test_median_plate_is_the_exact_median(samples):
    rng = np.random.default_rng(samples)
    base = rng.integers(0, 256, (1, 37, 53, 3))
    stack = np.clip(base + rng.normal(0, 30, (samples, 37, 53, 3)), 0, 255).astype(np.uint8)
    stack[:, :3] = rng.integers(0, 256, (samples, 3, 53, 3))  # uniform rows too
    got = median_plate(stack)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, np.median(stack, axis=0).astype(np.float32))


@pytest.mark.parametrize("samples", [5, 6, 31])
def test_median_distance_on_a_sparse_grid(samples):
    rng = np.random.default_rng(samples)
    frames = rng.integers(0, 256, (samples, 21, 34, 3)).astype(np.uint8)
    plate = rng.uniform(0, 255, (21, 34, 3)).astype(np.float32)
    gains = rng.uniform(0.9, 1.1, samples).astype(np.float32)
    step = 2
    out = np.full(((21 + 1) // 2, (34 + 1) // 2), -1.0, np.float32)
    k.median_distance(frames, plate, gains, step, 0, 4, out)  # two bands
    k.median_distance(frames, plate, gains, step, 4, out.shape[0], out)
    d = (frames[:, ::step, ::step].astype(np.float32)
         - gains[:, None, None, None] * plate[::step, ::step])
    ref = np.sqrt(np.median((d * d).sum(axis=-1), axis=0))
    np.testing.assert_allclose(out, ref, rtol=1e-6)


def test_coarse_counts_match_numpy():
    rng = np.random.default_rng(3)
    H, W, block, step = 45, 70, 8, 2
    frame = rng.integers(0, 256, (H, W, 3)).astype(np.uint8)
    plate = rng.uniform(0, 255, (H, W, 3)).astype(np.float32)
    tau2 = rng.uniform(50 ** 2, 200 ** 2, (H, W)).astype(np.float32)
    gain = np.float32(1.05)
    counts = np.full(((H + block - 1) // block, (W + block - 1) // block), 99, np.int32)
    off = step // 2
    tested = np.ascontiguousarray(tau2[off::step, off::step])
    no_shadow = np.zeros(3, np.float32)  # hi <= 0: the shadow test is off
    k.foreground_coarse_shadow(frame, np.ascontiguousarray(plate[off::step, off::step]), gain,
                               tested, np.float32(0), np.zeros_like(tested), no_shadow, block,
                               step, counts)
    d = frame.astype(np.float32) - gain * plate
    fg = np.zeros((H, W), bool)
    fg[off::step, off::step] = ((d * d).sum(-1) > tau2)[off::step, off::step]
    ref = np.add.reduceat(np.add.reduceat(fg.astype(np.int32), np.arange(0, H, block), 0),
                          np.arange(0, W, block), 1)
    assert ref.sum() > 20
    np.testing.assert_array_equal(counts, ref)
