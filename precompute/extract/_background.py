"""Background models: per-pixel median, running median, a given image, a key colour."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vsprite.errors import VspriteError

MODELS = ("median", "running")
_HEX = re.compile(r"^#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")


@dataclass
class BackgroundSpec:
    """What ``--background`` asked for.

    ``kind`` is ``"median"``, ``"running"``, ``"image"`` or ``"key"``; ``path`` is set
    for an image, ``colour`` (RGB 0..255) for a key colour.
    """

    kind: str
    path: Path | None = None
    colour: tuple | None = None

    @property
    def label(self) -> str:
        if self.kind == "image":
            return f"image:{self.path}"
        if self.kind == "key":
            return "key:#%02x%02x%02x" % self.colour
        return self.kind

    @property
    def needs_median(self) -> bool:
        return self.kind in ("median", "running")

    @property
    def gain_compensated(self) -> bool:
        """Static plates are corrected for global lighting flicker frame by frame."""
        return self.kind in ("median", "image")


def parse_background(text) -> BackgroundSpec:
    """Parse ``median``, ``running``, ``#rrggbb`` / ``#rgb``, or an image path."""
    if isinstance(text, BackgroundSpec):
        return text
    text = str(text)
    if text in MODELS:
        return BackgroundSpec(text)
    if text.startswith("#"):
        if not _HEX.match(text):
            raise VspriteError(f"--background {text}: not a colour; use #rrggbb such as #00ff00")
        digits = text[1:]
        if len(digits) == 3:
            digits = "".join(c * 2 for c in digits)
        return BackgroundSpec("key", colour=tuple(int(digits[i:i + 2], 16) for i in (0, 2, 4)))
    path = Path(text)
    if not path.exists():
        raise VspriteError(f"--background {text}: no such image file (and not median, "
                           f"running or a #rrggbb key colour)")
    return BackgroundSpec("image", path=path)


def load_background_image(spec: BackgroundSpec, size) -> np.ndarray:
    """Read the plate of ``--background IMAGE`` and check it matches the footage.

    Read as footage is (``vsprite.io.read_image``): a regular file only, within
    the pixel budget, 16-bit samples by their high byte; else one line.
    """
    from vsprite.io import read_image

    rgb = read_image(spec.path, "a background image file")
    h, w = rgb.shape[:2]
    if (w, h) != tuple(size):
        raise VspriteError(f"{spec.path}: background image is {w}x{h}, but the footage is "
                           f"{size[0]}x{size[1]}")
    return rgb


def median_plate(samples: np.ndarray) -> np.ndarray:
    """Per-pixel temporal median of ``(S, H, W, 3)`` uint8 samples, as float32.

    A compiled kernel (:func:`~._kernels.median_u8`, exact) on two bands of rows
    at a time: it releases the GIL, so the bands run on two cores.
    """
    from concurrent.futures import ThreadPoolExecutor

    from ._kernels import median_u8

    S, H, W, _ = samples.shape
    out = np.empty((H, W, 3), np.float32)
    bounds = np.linspace(0, H, 9).astype(int)
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda k: median_u8(samples, bounds[k], bounds[k + 1], out),
                      range(len(bounds) - 1)))
    return out


def sparse_luma(image: np.ndarray, step: int) -> np.ndarray:
    """Sum of RGB on a sparse grid (every ``step``-th pixel): the gain probe."""
    return image[step // 2::step, step // 2::step].astype(np.float32).sum(axis=-1)
