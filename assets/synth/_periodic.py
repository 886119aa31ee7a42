"""A strictly periodic clip: the same motion every ``period`` frames, plus sensor noise.

A ball runs round a figure-of-eight while a bar turns once per period, so every
phase of the cycle looks different from every other (no frame of one phase
resembles a frame of another, forwards or backwards). Frames ``t`` and
``t + k * period`` differ only by noise: their distance is the *noise floor*,
and any loop whose length is a multiple of the period can close at that cost.

Truth: ``phase`` (per frame, ``t mod period``) and the scalar ``period``.
"""

from __future__ import annotations

import math

import numpy as np

from ._clip import (SynthClip, add_noise_and_quantise, disc_coverage, paint, pixel_grid,
                    segment_coverage, textured_wall)


def periodic_clip(frames: int = 160, size=(64, 48), period: int = 16, noise: float = 3.0,
                  fps: float = 24.0, seed: int = 0) -> SynthClip:
    """Render the periodic clip in memory.

    Parameters
    ----------
    frames : int
        Clip length.
    size : (int, int)
        Frame width and height.
    period : int
        Period in frames (the motion repeats exactly).
    noise : float
        Sensor noise, grey levels (std).
    fps : float
    seed : int

    Returns
    -------
    SynthClip
    """
    if period < 3:
        raise ValueError("period must be at least 3 frames")
    w, h = size
    x, y = pixel_grid(size)
    wall = textured_wall(size, seed, base=(120, 150, 170))
    out = np.empty((frames, h, w, 3), dtype=np.uint8)
    r = 0.09 * h
    for t in range(frames):
        phi = 2 * math.pi * (t % period) / period
        image = wall.copy()
        cx = 0.5 * w + 0.32 * w * math.sin(phi)
        cy = 0.5 * h + 0.28 * h * math.sin(2 * phi)
        bx, by = 0.5 * w + 0.3 * h * math.cos(phi), 0.5 * h - 0.3 * h * math.sin(phi)
        paint(image, segment_coverage(x, y, 0.5 * w, 0.5 * h, bx, by, max(0.8, 0.03 * h)),
              (30, 60, 30))
        paint(image, disc_coverage(x, y, cx, cy, r), (230, 80, 60))
        out[t] = add_noise_and_quantise(image, seed, t, noise)
    truth = {"phase": np.arange(frames) % period, "period": np.int64(period)}
    meta = dict(size=list(size), period=period, noise=noise, seed=seed)
    return SynthClip("periodic", out, float(fps), truth, meta)
