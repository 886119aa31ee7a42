"""A beetle on a wooden floor: the hard cases of real footage, with per-pixel truth.

What makes it hard, on purpose:

* a **cast shadow**: light from the upper left throws the beetle's silhouette,
  offset and softened, onto the floor; the shadow darkens the floor to
  ``SHADOW_GAIN`` of its brightness without changing its colour or texture;
* **compression noise**: the clip is written through low-bitrate H.264
  (``quality``, an x264 CRF, 30 by default), so the textured floor shows blocks;
* a **resting creature**: the beetle walks, rests for ``rest`` (a fraction of
  the clip, more than half by default, so a per-pixel median plate contains it),
  then walks on;
* a **creature that never leaves**: it stays inside the frame throughout.

Truth, per frame: the beetle's mask (coverage >= 0.5), the shadow's mask
(shadow coverage >= 0.5 where the beetle is not) and, once, the true
background. Everything is deterministic for a seed; the sensor noise of frame
``t`` comes from its own generator seeded with ``(seed, t)``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: The shadow keeps this share of the floor's brightness (Horprasert's
#: brightness distortion of a cast shadow lies in about 0.4..0.95).
SHADOW_GAIN = 0.55
#: Shadow offset (px, right and down) from the light's direction, and penumbra.
SHADOW_OFFSET = (7.0, 6.0)
SHADOW_SOFTNESS = 1.5
#: Beetle half-length and half-width, px.
BODY = (20.0, 12.0)


def make_floor(width: int, height: int, seed: int) -> np.ndarray:
    """Wooden planks: brown, grained, with dark seams. ``(H, W, 3)`` float32 0..255."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng([seed, 0xF10])
    y = np.arange(height, dtype=np.float32)[:, None]
    x = np.arange(width, dtype=np.float32)[None, :]
    plank_h = 34.0
    plank = np.floor(y / plank_h)
    shade = rng.uniform(-18, 18, int(height / plank_h) + 2).astype(np.float32)[plank.astype(int)]
    grain = gaussian_filter(rng.standard_normal((height, width)).astype(np.float32), (1.2, 8.0))
    grain = 30.0 * grain / (np.abs(grain).max() + 1e-6)
    rings = 6.0 * np.sin(x / 9.0 + 3.0 * np.sin(y / 23.0 + plank))
    lum = 150.0 + shade + grain + rings
    seam = (y % plank_h) < 1.5
    lum = np.where(seam, 70.0, lum)
    base = np.array([1.0, 0.74, 0.48], np.float32)
    return np.clip(lum[..., None] * base, 0, 255).astype(np.float32)


def _beetle(xs, ys, u, v, heading):
    """Coverage (0..1) and colour of the beetle centred at ``(u, v)``."""
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = xs - u, ys - v
    bx = (c * dx + s * dy) / BODY[0]     # along the body, head at +1
    by = (-s * dx + c * dy) / BODY[1]
    r = np.sqrt(bx * bx + by * by)
    # Signed distance (px, approximate) to the ellipse, plus a round head.
    f_body = (1.0 - r) * min(BODY)
    hx = (c * dx + s * dy) - 0.95 * BODY[0]
    hy = -s * dx + c * dy
    f_head = 7.0 - np.sqrt(hx * hx + hy * hy)
    f = np.maximum(f_body, f_head)
    cover = np.clip(0.5 + f, 0.0, 1.0)
    colour = np.empty(xs.shape + (3,), np.float32)
    colour[:] = (40, 150, 90)                      # green wing cases
    colour[np.abs(by) < 0.08] = (20, 60, 35)       # the seam between them
    spots = ((bx - 0.1) % 0.45 < 0.18) & (np.abs(np.abs(by) - 0.5) < 0.2)
    colour[spots] = (230, 220, 60)                 # yellow spots
    colour[f_head > f_body] = (25, 25, 30)         # black head
    return cover, colour


def _path(frames: int, width: int, height: int, rest: float, seed: int):
    """Centre and heading per frame: walk, rest for ``rest`` of the clip, walk on."""
    rng = np.random.default_rng([seed, 0x9A7])
    t = np.arange(frames, dtype=np.float64)
    n_rest = int(round(rest * frames))
    start = (frames - n_rest) // 2
    # Walking time: the frames outside the rest; the walk is a Lissajous curve
    # that stays well inside the frame (the beetle never leaves).
    walk = np.clip(t, None, start) + np.clip(t - (start + n_rest), 0, None)
    p1, p2 = rng.uniform(0, 2 * np.pi, 2)
    ax, ay = 0.5 * width - 40, 0.5 * height - 35
    w = 2 * np.pi / 160.0
    u = 0.5 * width + ax * np.sin(w * walk + p1)
    v = 0.5 * height + ay * np.sin(1.7 * w * walk + p2)
    du = np.gradient(u)
    dv = np.gradient(v)
    heading = np.arctan2(dv, du)
    moving = np.hypot(du, dv) > 1e-6
    # At rest the beetle keeps the heading it stopped with.
    for k in range(1, frames):
        if not moving[k]:
            heading[k] = heading[k - 1]
    resting = ~moving
    return u, v, heading, resting


class FloorScene:
    """The beetle on the floor (see the module docstring); frames rendered on demand."""

    def __init__(self, frames: int = 300, seed: int = 0, size=(320, 240), fps: float = 30.0,
                 noise: float = 2.0, rest: float = 0.6):
        if frames < 8:
            raise ValueError("frames must be >= 8")
        self.frames = int(frames)
        self.seed = int(seed)
        self.width, self.height = int(size[0]), int(size[1])
        self.fps = float(fps)
        self.noise = float(noise)
        self.rest = float(rest)
        self.background = make_floor(self.width, self.height, self.seed)
        self.u, self.v, self.heading, self.resting = _path(self.frames, self.width,
                                                           self.height, self.rest, self.seed)
        self._yy, self._xx = np.mgrid[0:self.height, 0:self.width].astype(np.float32)

    def render(self, t: int):
        """Frame ``t`` (``(H, W, 3)`` uint8) and its truth ``(beetle, shadow)`` masks."""
        from scipy.ndimage import gaussian_filter

        u, v, h = self.u[t], self.v[t], self.heading[t]
        r = int(BODY[0] + 20)
        x0, x1 = max(0, int(u) - r), min(self.width, int(u) + r + 1)
        y0, y1 = max(0, int(v) - r), min(self.height, int(v) + r + 1)
        xs, ys = self._xx[y0:y1, x0:x1], self._yy[y0:y1, x0:x1]
        img = self.background.copy()
        shadow, _ = _beetle(xs, ys, u + SHADOW_OFFSET[0], v + SHADOW_OFFSET[1], h)
        shadow = gaussian_filter(shadow, SHADOW_SOFTNESS)
        crop = img[y0:y1, x0:x1]
        crop *= (1.0 - (1.0 - SHADOW_GAIN) * shadow)[..., None]
        cover, colour = _beetle(xs, ys, u, v, h)
        a = cover[..., None]
        img[y0:y1, x0:x1] = crop * (1 - a) + colour * a
        beetle = np.zeros((self.height, self.width), bool)
        beetle[y0:y1, x0:x1] = cover >= 0.5
        cast = np.zeros_like(beetle)
        cast[y0:y1, x0:x1] = (shadow >= 0.5) & (cover < 0.5)
        rng = np.random.default_rng([self.seed, 0x401, t])
        img += rng.standard_normal(img.shape, dtype=np.float32) * self.noise
        return np.clip(img + 0.5, 0, 255).astype(np.uint8), beetle, cast


class FloorTruth:
    """Per-frame beetle and shadow masks, the true background and the rest frames.

    Masks are stored as tight boxes packed with ``numpy.packbits``; read them
    with :meth:`mask_crop` (``kind`` ``"beetle"`` or ``"shadow"``) or :meth:`mask`.
    """

    _KINDS = ("beetle", "shadow")

    def __init__(self, meta: dict, arrays: dict):
        self.meta = dict(meta)
        self.arrays = dict(arrays)

    @classmethod
    def build(cls, scene: FloorScene, masks) -> "FloorTruth":
        """``masks``: per frame ``(beetle, shadow)`` full-frame bool masks."""
        arrays = dict(background=np.clip(scene.background + 0.5, 0, 255).astype(np.uint8),
                      resting=scene.resting.copy(),
                      centre=np.stack([scene.u, scene.v], axis=1))
        for j, kind in enumerate(cls._KINDS):
            boxes = np.zeros((scene.frames, 4), np.int32)
            offsets = np.zeros(scene.frames, np.int64)
            bits, n = [], 0
            for t, pair in enumerate(masks):
                m = pair[j]
                offsets[t] = n
                if not m.any():
                    continue
                rows = np.flatnonzero(m.any(axis=1))
                cols = np.flatnonzero(m.any(axis=0))
                box = (cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)
                boxes[t] = box
                packed = np.packbits(m[box[1]:box[3], box[0]:box[2]].ravel())
                bits.append(packed)
                n += packed.size
            arrays[f"{kind}_box"] = boxes
            arrays[f"{kind}_offset"] = offsets
            arrays[f"{kind}_bits"] = np.concatenate(bits) if bits else np.zeros(0, np.uint8)
        meta = dict(scene="floor", frames=scene.frames, fps=scene.fps, seed=scene.seed,
                    size=[scene.width, scene.height], noise=scene.noise, rest=scene.rest,
                    shadow_gain=SHADOW_GAIN)
        return cls(meta, arrays)

    @property
    def frames(self) -> int:
        return int(self.meta["frames"])

    @property
    def background(self) -> np.ndarray:
        return self.arrays["background"]

    @property
    def resting(self) -> np.ndarray:
        return self.arrays["resting"]

    def mask_crop(self, t: int, kind: str = "beetle"):
        """``(x0, y0, bool crop)`` of frame ``t``'s ``kind`` mask, or None when empty."""
        x0, y0, x1, y1 = (int(a) for a in self.arrays[f"{kind}_box"][t])
        if x1 <= x0 or y1 <= y0:
            return None
        n = (x1 - x0) * (y1 - y0)
        off = int(self.arrays[f"{kind}_offset"][t])
        bits = self.arrays[f"{kind}_bits"][off:off + (n + 7) // 8]
        return x0, y0, np.unpackbits(bits, count=n).astype(bool).reshape(y1 - y0, x1 - x0)

    def mask(self, t: int, kind: str = "beetle") -> np.ndarray:
        """Full-frame ``(H, W)`` bool mask."""
        W, H = self.meta["size"]
        out = np.zeros((H, W), bool)
        crop = self.mask_crop(t, kind)
        if crop is not None:
            x0, y0, m = crop
            out[y0:y0 + m.shape[0], x0:x0 + m.shape[1]] = m
        return out

    def save(self, path) -> Path:
        """Write atomically (compressed ``.npz``, no pickle, fixed timestamps)."""
        from ._truth import write_truth_file

        return write_truth_file(path, self.arrays, self.meta)


def load_floor_truth(path) -> FloorTruth:
    """Read the ``.truth.npz`` of :func:`write_floor`."""
    from ._truth import read_truth_file

    return FloorTruth(*read_truth_file(path))


def write_floor(path, frames: int = 300, seed: int = 1, size=(320, 240), fps: float = 30.0,
                rest: float = 0.6, quality: int = 30, progress: bool = False):
    """Render the floor scene to ``path`` through H.264 at CRF ``quality``, and its truth.

    Returns ``(video path, truth path)``.
    """
    from vsprite.io import progress as tqdm

    from vsprite.io import check_output_path, open_video_writer

    from ._truth import truth_path_for

    truth_path = truth_path_for(path)
    check_output_path(truth_path)
    scene = FloorScene(frames, seed=seed, size=size, fps=fps, rest=rest)
    masks = []
    with open_video_writer(path, fps=fps, quality=quality) as writer:
        for t in tqdm(range(frames), desc="rendering", unit="frame",
                      disable=None if progress else True, leave=False):
            frame, beetle, cast = scene.render(t)
            writer.write(frame)
            masks.append((beetle, cast))
        truth = FloorTruth.build(scene, masks)
        truth.arrays["background_encoded"] = _encoded_background(scene, fps, quality)
        truth.save(truth_path)
    return Path(path), truth_path


def _encoded_background(scene: FloorScene, fps: float, quality: int, frames: int = 9):
    """The empty floor as the codec renders it: the per-pixel median of a short
    clip of the floor alone (same noise, same CRF), decoded.

    At a low bitrate the codec's own error (several grey levels on this grain)
    dwarfs a plate's error, so a plate is judged against this, not the raw floor.
    """
    import tempfile

    from vsprite.io import open_video_writer

    from vsprite.precompute.footage import open_footage

    with tempfile.TemporaryDirectory() as tmp:
        clip = Path(tmp) / "empty.mp4"
        with open_video_writer(clip, fps=fps, quality=quality) as writer:
            for t in range(frames):
                rng = np.random.default_rng([scene.seed, 0x401, t])
                img = scene.background + rng.standard_normal(
                    scene.background.shape, dtype=np.float32) * scene.noise
                writer.write(np.clip(img + 0.5, 0, 255).astype(np.uint8))
        footage = open_footage(clip)
        decoded = np.stack([rgb for _, rgb in footage.frames()])
    return np.median(decoded, axis=0).astype(np.uint8)


def floor_arguments(p) -> None:
    from vsprite.cli.option_types import bounded, footage_size, fraction, frame_count, output_fps, seed

    p.add_argument("--frames", type=frame_count, default=300, help="number of frames (300)")
    p.add_argument("--seed", type=seed, default=1, help="random seed (default 1)")
    p.add_argument("--size", type=footage_size, default=(320, 240), metavar="WxH",
                   help="frame size (default 320x240)")
    p.add_argument("--fps", type=output_fps, default=30.0, help="frame rate (default 30)")
    p.add_argument("--rest", type=fraction, default=0.6,
                   help="share of the clip the beetle rests (default 0.6)")
    p.add_argument("--quality", type=bounded(0, 51, integer=True), default=30,
                   help="x264 CRF: higher is blockier (default 30)")


def write_floor_from_args(args):
    return write_floor(args.output, frames=args.frames, seed=args.seed, size=args.size,
                       fps=args.fps, rest=args.rest, quality=args.quality, progress=True)
