"""A pendulum that swings, slows down and comes to rest (a clock that stopped).

Frames ``0 .. swing-1`` swing with a constant amplitude and period ``period``;
over the next ``decay`` frames the amplitude falls smoothly to zero; the rest of
the clip shows the pendulum hanging still while the lamp slowly dims.

The dimming is what makes the resting stretch a one-way street to the end of the
clip, like footage that simply ends after the clock stopped: no resting frame
looks like any frame far from it, so the resting part has no cheap way back and
no long cheap cycle of its own. Random play without future cost that wanders into
it never leaves (every jump out of it is far too costly to be kept); with future
cost the stretch is expensive and playback keeps swinging.

Truth (per frame): ``angle`` (degrees), ``amplitude`` (degrees), ``resting``
(the pendulum hangs still), ``brightness`` (lamp factor), plus the scalars
``period``, ``swing_frames``, ``rest_start`` and ``max_amplitude``.
"""

from __future__ import annotations

import math

import numpy as np

from ._clip import (SynthClip, add_noise_and_quantise, disc_coverage, paint, pixel_grid,
                    segment_coverage, textured_wall)


def pendulum_amplitude(frames: int, swing: int, decay: int, amplitude: float) -> np.ndarray:
    """Amplitude (degrees) per frame: constant, then a smooth fall to zero, then zero."""
    t = np.arange(frames, dtype=np.float64)
    s = np.clip((t - swing) / max(decay, 1), 0.0, 1.0)
    return amplitude * (1.0 - s) ** 2


def pendulum_clip(frames: int = 288, size=(64, 48), period: int = 24, swing: int = 216,
                  decay: int = 24, amplitude: float = 30.0, dim_per_frame: float = 0.01,
                  noise: float = 2.0, fps: float = 24.0, seed: int = 0) -> SynthClip:
    """Render the pendulum clip in memory.

    Parameters
    ----------
    frames : int
        Clip length.
    size : (int, int)
        Frame width and height.
    period : int
        Swing period in frames.
    swing : int
        Frames of full-amplitude swinging at the start.
    decay : int
        Frames over which the amplitude falls to zero.
    amplitude : float
        Full swing amplitude, degrees.
    dim_per_frame : float
        Brightness lost per frame once the pendulum rests (a factor: 0.004 is
        1 % of the light per frame).
    noise : float
        Sensor noise, grey levels (std).
    fps : float
        Frame rate.
    seed : int
        Seed of the wall texture and the noise.

    Returns
    -------
    SynthClip
    """
    if frames < 2 or period < 2:
        raise ValueError("need at least 2 frames and a period of at least 2 frames")
    w, h = size
    x, y = pixel_grid(size)
    wall = textured_wall(size, seed)
    amp = pendulum_amplitude(frames, swing, decay, amplitude)
    t = np.arange(frames, dtype=np.float64)
    # Released at the extreme: frame 0 does not look like the pendulum hanging still.
    angle = amp * np.cos(2 * np.pi * t / period)
    rest_start = min(frames, swing + decay)
    brightness = 1.0 - dim_per_frame * np.maximum(0.0, t - rest_start)
    brightness = np.clip(brightness, 0.05, 1.0)
    px, py = 0.5 * w, 0.1 * h
    length = 0.66 * h
    bob = 0.1 * h
    rod = max(0.6, 0.015 * h)
    out = np.empty((frames, h, w, 3), dtype=np.uint8)
    for k in range(frames):
        image = wall.copy()
        a = math.radians(angle[k])
        bx, by = px + length * math.sin(a), py + length * math.cos(a)
        paint(image, segment_coverage(x, y, px, py, bx, by, rod), (60, 50, 40))
        paint(image, disc_coverage(x, y, bx, by, bob), (200, 160, 40))
        paint(image, disc_coverage(x, y, px, py, 1.2 * rod + 0.5), (40, 40, 40))
        out[k] = add_noise_and_quantise(image * np.float32(brightness[k]), seed, k, noise)
    truth = {
        "angle": angle,
        "amplitude": amp,
        "resting": t >= rest_start,
        "brightness": brightness,
        "period": np.int64(period),
        "swing_frames": np.int64(swing),
        "rest_start": np.int64(rest_start),
        "max_amplitude": np.float64(amplitude),
    }
    meta = dict(size=list(size), period=period, swing=swing, decay=decay, amplitude=amplitude,
                dim_per_frame=dim_per_frame, noise=noise, seed=seed)
    return SynthClip("pendulum", out, float(fps), truth, meta)
