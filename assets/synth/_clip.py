"""Small synthetic clips with known structure, for video textures (whole frames).

A :class:`SynthClip` holds its frames in memory (``(N, H, W, 3)`` uint8), the
frame rate and a dictionary of ground truth; :meth:`SynthClip.write` puts the
frames through :func:`vsprite.io.open_video_writer` (mp4, GIF or a PNG folder) and
the truth into ``NAME.truth.npz`` beside them. The raster helpers draw
anti-aliased discs, segments and boxes by coverage, so motion is sub-pixel smooth.

Sensor noise of frame ``t`` comes from its own generator seeded with
``(seed, t)``: the same seed gives the same clip, and a shorter clip is a prefix
of a longer one.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class SynthClip:
    """Frames plus ground truth.

    Attributes
    ----------
    name : str
        Scene name (``pendulum``, ``periodic``, ``backforth``).
    frames : ndarray, uint8, shape (N, H, W, 3)
    fps : float
    truth : dict
        Arrays (one entry per frame or per event) and scalars; see each scene.
    meta : dict
        The parameters the clip was made with.
    """

    name: str
    frames: np.ndarray
    fps: float
    truth: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.frames.shape[0])

    def write(self, path, quality: int = 10, progress: bool = False):
        """Write the frames to ``path`` (mp4 / gif / PNG folder) and the truth beside it.

        Returns
        -------
        (Path, Path)
            The video and the ``.truth.npz`` file.
        """
        from vsprite.io import progress as tqdm

        from vsprite.io import atomic_output, check_output_path, open_video_writer

        from ._truth import truth_path_for

        truth_path = truth_path_for(path)
        check_output_path(truth_path)
        with open_video_writer(path, fps=self.fps, quality=quality) as writer:
            for frame in tqdm(self.frames, desc="writing", unit="frame",
                              disable=None if progress else True, leave=False):
                writer.write(frame)
            arrays = {k: np.asarray(v) for k, v in self.truth.items()}
            arrays["meta"] = np.array(json.dumps(dict(self.meta, scene=self.name,
                                                      fps=self.fps, frames=len(self)),
                                                 sort_keys=True))
            with atomic_output(truth_path) as tmp:
                with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
                    for key in sorted(arrays):
                        info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                        info.compress_type = zipfile.ZIP_DEFLATED
                        with zf.open(info, "w") as f:
                            np.lib.format.write_array(f, np.ascontiguousarray(arrays[key]),
                                                      allow_pickle=False)
        return Path(path), truth_path


def load_clip_truth(path) -> dict:
    """Read a ``.truth.npz`` written by :meth:`SynthClip.write` (``meta`` as a dict)."""
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files}
    out["meta"] = json.loads(str(out["meta"].reshape(-1)[0]))
    return out


# -- raster helpers ---------------------------------------------------------------

def pixel_grid(size) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates ``(x, y)``, each ``(H, W)`` float32, origin top-left."""
    w, h = size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    return x + 0.5, y + 0.5


def disc_coverage(x, y, cx, cy, radius) -> np.ndarray:
    """Anti-aliased coverage (0..1) of a disc (one-pixel soft edge)."""
    d = np.sqrt((x - cx) ** 2 + (y - cy) ** 2)
    return np.clip(radius - d + 0.5, 0.0, 1.0)


def segment_coverage(x, y, x0, y0, x1, y1, half_width) -> np.ndarray:
    """Anti-aliased coverage of a thick segment from ``(x0, y0)`` to ``(x1, y1)``."""
    dx, dy = x1 - x0, y1 - y0
    length2 = max(dx * dx + dy * dy, 1e-12)
    t = np.clip(((x - x0) * dx + (y - y0) * dy) / length2, 0.0, 1.0)
    d = np.sqrt((x - (x0 + t * dx)) ** 2 + (y - (y0 + t * dy)) ** 2)
    return np.clip(half_width - d + 0.5, 0.0, 1.0)


def box_coverage(x, y, x0, y0, x1, y1) -> np.ndarray:
    """Anti-aliased coverage of an axis-aligned box with sub-pixel edges."""
    cx = np.clip(np.minimum(x + 0.5, x1) - np.maximum(x - 0.5, x0), 0.0, 1.0)
    cy = np.clip(np.minimum(y + 0.5, y1) - np.maximum(y - 0.5, y0), 0.0, 1.0)
    return cx * cy


def paint(image, coverage, color) -> None:
    """In place: blend ``color`` (RGB 0..255) over ``image`` (float32) by ``coverage``."""
    c = np.asarray(color, dtype=np.float32)
    image += coverage[..., None] * (c - image)


def textured_wall(size, seed: int, base=(170, 160, 140), contrast: float = 25.0) -> np.ndarray:
    """A static background: a soft gradient with blotches, float32 ``(H, W, 3)``.

    Texture matters: on a flat wall any two frames of a still scene look alike
    only through the moving object, which would make the clips unrealistically easy.
    """
    w, h = size
    rng = np.random.default_rng([seed, 7919])
    x, y = pixel_grid(size)
    wall = np.empty((h, w, 3), dtype=np.float32)
    wall[:] = np.asarray(base, dtype=np.float32)
    wall += (10.0 * (y / h - 0.5))[..., None]
    for _ in range(12):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        r = rng.uniform(0.05, 0.2) * max(w, h)
        tint = rng.normal(0.0, contrast, 3).astype(np.float32)
        blob = np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * r * r))
        wall += blob[..., None] * tint
    return wall


def add_noise_and_quantise(image, seed: int, t: int, noise: float) -> np.ndarray:
    """Gaussian sensor noise of std ``noise`` (grey levels) seeded by ``(seed, t)``; uint8."""
    if noise > 0:
        rng = np.random.default_rng([seed, t])
        image = image + rng.normal(0.0, noise, image.shape).astype(np.float32)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)
