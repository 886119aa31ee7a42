"""Motion that goes forward and back with pauses: a striped block sliding left and right.

The block moves at a steady speed, stops at an end for a pause of 1 to 4 frames
(1 = it turns at once), and comes back; the ends and the pauses vary, so the
clip is not periodic. Around the middle of each pause the clip is time-symmetric:
frame ``c - r`` looks like frame ``c + r``. Those middles are the *turning
frames*, a half-integer when a pause has an even number of frames.

Truth: ``position`` (block centre x, px, per frame), ``turning`` (the turning
frames, float), ``pause`` (frames of each pause), ``held`` (per frame: the block
holds still at an end).
"""

from __future__ import annotations

import numpy as np

from ._clip import (SynthClip, add_noise_and_quantise, box_coverage, paint, pixel_grid,
                    textured_wall)


def backforth_track(frames: int, width: int, seed: int, speed: float = 0.026, pause=(1, 4)):
    """Block positions per frame, the turning frames and the pause lengths.

    Each leg runs at (nearly) the same speed, ``speed * width`` px per frame, to
    an end drawn at random, strictly between its ends; then the block holds still
    at the end for ``hold`` frames (``hold = 1``: it turns at once), so the
    turning frame is ``first_held + (hold - 1) / 2`` and the positions mirror
    about it.
    """
    rng = np.random.default_rng([seed, 4243])
    positions: list[float] = []
    turning: list[float] = []
    pauses: list[int] = []
    x = 0.25 * width
    direction = 1
    first_leg = True
    while len(positions) < frames:
        end = (rng.uniform(0.68, 0.8) if direction > 0 else rng.uniform(0.2, 0.32)) * width
        steps = max(4, int(round(abs(end - x) / (speed * width))))
        k = np.arange(1, steps)
        if first_leg:
            # Start in the middle of a leg, moving right, so the first frames are
            # not symmetric.
            k = k[steps // 2:]
            first_leg = False
        positions.extend((x + (end - x) * k / steps).tolist())
        hold = int(rng.integers(pause[0], pause[1] + 1))
        first = len(positions)
        positions.extend([end] * hold)
        if first + hold <= frames:
            turning.append(first + (hold - 1) / 2.0)
            pauses.append(hold)
        x = end
        direction = -direction
    return np.array(positions[:frames]), np.array(turning), np.array(pauses, dtype=np.int64)


def backforth_clip(frames: int = 200, size=(64, 48), noise: float = 2.0, fps: float = 24.0,
                   seed: int = 0) -> SynthClip:
    """Render the forward-and-back clip in memory.

    Parameters
    ----------
    frames : int
        Clip length.
    size : (int, int)
        Frame width and height.
    noise : float
        Sensor noise, grey levels (std).
    fps : float
    seed : int

    Returns
    -------
    SynthClip
    """
    w, h = size
    x, y = pixel_grid(size)
    wall = textured_wall(size, seed, base=(150, 170, 150))
    position, turning, pauses = backforth_track(frames, w, seed)
    half_w, half_h = 0.12 * w, 0.22 * h
    out = np.empty((frames, h, w, 3), dtype=np.uint8)
    for t in range(frames):
        image = wall.copy()
        cx = position[t]
        x0, x1 = cx - half_w, cx + half_w
        y0, y1 = 0.5 * h - half_h, 0.5 * h + half_h
        paint(image, box_coverage(x, y, x0, y0, x1, y1), (40, 60, 160))
        # Stripes fixed to the block: texture that moves with it.
        for s in range(3):
            sx = x0 + (0.2 + 0.3 * s) * (x1 - x0)
            paint(image, box_coverage(x, y, sx, y0, sx + 0.1 * (x1 - x0), y1), (230, 220, 90))
        out[t] = add_noise_and_quantise(image, seed, t, noise)
    held = np.zeros(frames, dtype=bool)
    for c, hold in zip(turning, pauses):
        first = int(round(c - (hold - 1) / 2.0))
        held[first:first + hold] = True
    truth = {"position": position, "turning": turning, "pause": pauses, "held": held}
    meta = dict(size=list(size), noise=noise, seed=seed)
    return SynthClip("backforth", out, float(fps), truth, meta)
