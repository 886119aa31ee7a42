"""A synthetic fish tank filmed from the side, with exact ground truth.

The scene
---------
A pinhole camera looks horizontally into a tank. World axes: ``X`` right, ``Y``
up, ``Z`` away from the camera (metres). A point ``(X, Y, Z)`` projects to the
pixel ``u = cx + f X / Z``, ``v = cy - f Y / Z`` with ``(cx, cy)`` the image centre
in pixel-centre coordinates (pixel ``(0, 0)`` is centred on ``(0.0, 0.0)``).

Each fish is a flat, side-on body (a textured outline with stripes, fins and an
eye) in a plane parallel to the image. It swims along a heading ``theta`` in the
X-Y plane (0 = east, counter-clockwise, y up): swimming up or down pitches the
body, swimming west mirrors it. A travelling wave runs down the body to the
tail; its phase advances with speed, so the appearance cycles with the swim
phase. Depth ``Z`` drifts between ``Z_NEAR`` and ``Z_FAR`` (apparent size changes
by ``Z_FAR / Z_NEAR = 1.8``), independently of the heading.

The heading follows a schedule: every 1 to 2.5 s the fish turns (smoothly, at
most 5 degrees per frame) to the direction it has used least so far among
those it can follow for 1.5 s without reaching a wall, so every direction gets
about equal time, many times over, and the fish stay mostly inside the frame.
The directions are ``headings`` equal parts of the circle from east: the 8
compass directions by default; 16 adds the half-way ones (the footage of the
default fish, so that it is filmed holding, and can be steered along, the
half-way goals too). Speed varies between 0.4 and 1.1 body lengths per second.

Everything is deterministic for a seed. Motion is simulated per frame from one
generator, and the sensor noise of frame ``t`` comes from its own generator
seeded with ``(seed, t)``, so a shorter clip is a prefix of a longer one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Near and far depth of the swimming volume, metres.
Z_NEAR = 1.0
Z_FAR = 1.8
#: Fish body length, metres, and how much it varies between fish.
FISH_LENGTH = 0.25
#: Compass directions, radians (east, north-east, ..., south-east).
COMPASS = np.arange(8) * (np.pi / 4)

# Fish colours (RGB 0..1): body, belly, fins. Chosen to stand out from the
# blue-green water in brightness as well as hue, so 4:2:0 chroma subsampling
# does not erase the edges; neighbours in the list differ most, so the first
# fish of a school are easy to tell apart.
_PALETTES = (
    ((0.95, 0.50, 0.12), (1.00, 0.85, 0.55), (0.98, 0.65, 0.25)),   # orange
    ((0.62, 0.42, 0.95), (0.92, 0.85, 1.00), (0.78, 0.60, 1.00)),   # violet
    ((0.95, 0.88, 0.25), (1.00, 0.97, 0.75), (0.90, 0.75, 0.20)),   # yellow
    ((0.88, 0.22, 0.25), (1.00, 0.80, 0.78), (0.95, 0.45, 0.45)),   # red
    ((0.96, 0.96, 0.92), (1.00, 1.00, 1.00), (0.85, 0.85, 0.80)),   # white
)


@dataclass
class Camera:
    """Pinhole camera of the tank: focal length and principal point in pixels."""

    width: int
    height: int
    focal: float

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """``(..., 3)`` world points to ``(..., 2)`` pixel coordinates (x right, y down)."""
        xyz = np.asarray(xyz, dtype=np.float64)
        z = xyz[..., 2]
        return np.stack([self.cx + self.focal * xyz[..., 0] / z,
                         self.cy - self.focal * xyz[..., 1] / z], axis=-1)


@dataclass
class FishPaths:
    """Simulated motion of every fish: arrays of shape ``(F, K, ...)``."""

    position: np.ndarray    # (F, K, 3) world position of the body centre
    heading: np.ndarray     # (F, K) direction of motion in the X-Y plane, radians
    speed: np.ndarray       # (F, K) commanded speed, metres per frame
    facing: np.ndarray      # (F, K) +1 head to the right, -1 mirrored
    pitch: np.ndarray       # (F, K) body rotation in the image, radians (ccw, y up)
    tail_phase: np.ndarray  # (F, K) travelling-wave phase, radians
    length: np.ndarray      # (K,) body length, metres
    palette: np.ndarray     # (K,) palette index


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def simulate_paths(frames: int, fish: int, camera: Camera, seed: int, fps: float,
                   headings: int = 8) -> FishPaths:
    """Simulate ``fish`` fish for ``frames`` frames, swimming along ``headings``
    directions (see the module docstring)."""
    directions = np.arange(headings) * (2 * np.pi / headings)
    sector_width = 2 * np.pi / headings
    rng = np.random.default_rng([seed, 0x715])
    F, K = frames, fish
    out = dict(position=np.zeros((F, K, 3)), heading=np.zeros((F, K)), speed=np.zeros((F, K)),
               facing=np.zeros((F, K)), pitch=np.zeros((F, K)), tail_phase=np.zeros((F, K)))
    length = FISH_LENGTH * rng.uniform(0.9, 1.1, K)
    if K > 1:
        length[1:] *= rng.uniform(0.8, 1.0, K - 1)
    palette = np.arange(K) % len(_PALETTES)

    def margin_px(k, z):
        # Half the body length plus a few pixels: the body may point anywhere.
        return 0.55 * camera.focal * length[k] / z + 6.0

    def inside(k, pos):
        u, v = camera.project(pos)
        m = margin_px(k, pos[2])
        return m <= u <= camera.width - 1 - m and m <= v <= camera.height - 1 - m

    # Per-fish state.
    pos = np.zeros((K, 3))
    for k in range(K):
        z = rng.uniform(Z_NEAR + 0.2, Z_FAR - 0.2)
        half_w = (camera.width / 2 - margin_px(k, z)) * z / camera.focal
        half_h = (camera.height / 2 - margin_px(k, z)) * z / camera.focal
        pos[k] = (rng.uniform(-0.6, 0.6) * half_w, rng.uniform(-0.6, 0.6) * half_h, z)
    heading = rng.uniform(-np.pi, np.pi, K)
    target_heading = heading.copy()
    speed = np.full(K, 0.0)
    target_speed = rng.uniform(0.6, 1.4, K)
    facing = np.where(np.cos(heading) >= 0, 1.0, -1.0)
    phase = rng.uniform(0, 2 * np.pi, K)
    z_target = pos[:, 2].copy()
    z_vel = np.zeros(K)
    next_turn = np.zeros(K, dtype=np.int64)
    next_depth = np.zeros(K, dtype=np.int64)
    usage = np.zeros((K, headings))
    avoid_until = np.zeros(K, dtype=np.int64)

    def choose(k, exclude=None):
        """The least used direction the fish can swim in for ~1.5 s."""
        lps = length[k] / fps
        best, best_score = None, np.inf
        for d in range(headings):
            step = np.array([math.cos(directions[d]), math.sin(directions[d]), 0.0])
            ok = all(inside(k, pos[k] + n * max(target_speed[k], 0.5) * lps * step)
                     for n in (15, 30, 45))
            if not ok or d == exclude:
                continue
            score = usage[k, d] + rng.uniform(0, 40)
            if score < best_score:
                best, best_score = directions[d], score
        if best is None:  # cornered: head for the middle of the tank
            best = math.atan2(-pos[k, 1], -pos[k, 0])
        return best

    max_turn = math.radians(5.0)       # per frame
    flip = math.sin(math.radians(15))  # hysteresis of the left/right flip
    for t in range(F):
        for k in range(K):
            lps = length[k] / fps  # one body length per second, in metres per frame
            if t >= next_turn[k]:
                target_speed[k] = rng.uniform(0.4, 1.1)
                chosen = choose(k, exclude=int(np.round(heading[k] / sector_width)) % headings)
                target_heading[k] = chosen + math.radians(rng.uniform(-6, 6))
                next_turn[k] = t + int(rng.integers(int(1.0 * fps), int(2.5 * fps)))
            # Wall ahead: turn to the least used direction that leads inwards.
            look = pos[k] + 25 * speed[k] * np.array([math.cos(heading[k]), math.sin(heading[k]), 0])
            look[2] = pos[k, 2] + 25 * z_vel[k]
            if t > 0 and not inside(k, look) and t >= avoid_until[k]:
                target_heading[k] = choose(k)
                avoid_until[k] = t + int(0.5 * fps)
                next_turn[k] = max(next_turn[k], t + int(1.5 * fps))
            sector = int(np.round(heading[k] / sector_width)) % headings
            usage[k, sector] += 1
            # Smooth turn and speed change.
            dh = _wrap(target_heading[k] - heading[k])
            heading[k] = _wrap(heading[k] + np.clip(0.12 * dh, -max_turn, max_turn))
            speed[k] += 0.04 * (target_speed[k] * lps - speed[k])
            # Depth drifts to a new target now and then.
            if t >= next_depth[k]:
                z_target[k] = rng.uniform(Z_NEAR, Z_FAR)
                next_depth[k] = t + int(rng.integers(int(2 * fps), int(5 * fps)))
            z_vel[k] += 0.02 * (np.clip(0.03 * (z_target[k] - pos[k, 2]), -0.006, 0.006) - z_vel[k])
            pos[k, 0] += speed[k] * math.cos(heading[k])
            pos[k, 1] += speed[k] * math.sin(heading[k])
            pos[k, 2] = float(np.clip(pos[k, 2] + z_vel[k], Z_NEAR, Z_FAR))
            # Last resort: keep the body in the frame.
            u, v = camera.project(pos[k])
            m = margin_px(k, pos[k, 2]) - 8
            u = np.clip(u, m, camera.width - 1 - m)
            v = np.clip(v, m, camera.height - 1 - m)
            pos[k, 0] = (u - camera.cx) * pos[k, 2] / camera.focal
            pos[k, 1] = -(v - camera.cy) * pos[k, 2] / camera.focal
            c = math.cos(heading[k])
            if facing[k] > 0 and c < -flip:
                facing[k] = -1.0
            elif facing[k] < 0 and c > flip:
                facing[k] = 1.0
            # Tail-beat frequency grows with speed (1.2 Hz at rest, ~3.5 Hz flat out).
            beat_hz = 1.2 + 1.5 * speed[k] / lps
            phase[k] = (phase[k] + 2 * np.pi * beat_hz / fps) % (2 * np.pi)
            out["position"][t, k] = pos[k]
            out["heading"][t, k] = heading[k]
            out["speed"][t, k] = speed[k]
            out["facing"][t, k] = facing[k]
            out["pitch"][t, k] = heading[k] if facing[k] > 0 else _wrap(heading[k] - np.pi)
            out["tail_phase"][t, k] = phase[k]
    return FishPaths(length=length, palette=palette, **out)


def make_background(width: int, height: int, seed: int) -> np.ndarray:
    """The static tank: water gradient, soft caustic texture, sand, rocks and weed.

    Returns ``(H, W, 3)`` float32 in 0..255.
    """
    rng = np.random.default_rng([seed, 0xB6])
    y = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None]
    x = np.linspace(0.0, 1.0, width, dtype=np.float32)[None, :]
    top = np.array([70, 135, 160], np.float32)
    bottom = np.array([25, 70, 100], np.float32)
    img = top + (bottom - top) * y[..., None] + np.zeros((1, width, 1), np.float32)

    def smooth_noise(scale_px, amp):
        from scipy.ndimage import gaussian_filter, zoom

        gh, gw = max(2, int(height / scale_px) + 2), max(2, int(width / scale_px) + 2)
        grid = rng.standard_normal((gh, gw)).astype(np.float32)
        up = zoom(grid, (height / (gh - 1) + 0.01, width / (gw - 1) + 0.01), order=3)
        up = gaussian_filter(up[:height, :width], 1.0)
        return amp * up / (np.abs(up).max() + 1e-6)

    img += smooth_noise(40, 14.0)[..., None]
    img += smooth_noise(8, 5.0)[..., None] * np.array([0.8, 1.0, 1.0], np.float32)
    # Sand along the bottom, with a wavy top edge and grain.
    sand_top = 0.86 + 0.03 * np.sin(2 * np.pi * (2.3 * x + rng.uniform()))
    sand = y >= sand_top
    grain = rng.normal(0, 9, (height, width)).astype(np.float32)
    sand_rgb = np.array([170, 150, 105], np.float32) + grain[..., None] * 0.8
    img = np.where(sand[..., None], sand_rgb, img)
    # Rocks: grey ellipses sitting on the sand.
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    for _ in range(4):
        rx, ry = rng.uniform(0.04, 0.09) * width, rng.uniform(0.03, 0.06) * height
        px, py = rng.uniform(0.05, 0.95) * width, rng.uniform(0.88, 0.97) * height
        inside = ((xx - px) / rx) ** 2 + ((yy - py) / ry) ** 2 <= 1
        shade = rng.uniform(70, 110) + 25 * (-(yy - py) / ry)
        img = np.where(inside[..., None], (shade[..., None] * np.array([1.0, 1.0, 0.95]))
                       .astype(np.float32), img)
    # Water weed: dark green wavy strands rising from the sand, at the sides.
    for _ in range(5):
        base = rng.choice([rng.uniform(0.02, 0.2), rng.uniform(0.8, 0.98)]) * width
        top_y = rng.uniform(0.35, 0.6) * height
        amp = rng.uniform(3, 8)
        wob = base + amp * np.sin(yy / rng.uniform(12, 25) + rng.uniform(0, 6))
        strand = (np.abs(xx - wob) < rng.uniform(2, 4)) & (yy > top_y)
        img = np.where(strand[..., None], np.array([30, 95, 45], np.float32)
                       + rng.uniform(-8, 8), img)
    return np.clip(img, 0, 255).astype(np.float32)


def _fish_coverage(xs, ys, u, v, scale, pitch, facing, phase):
    """Coverage in 0..1 and body coordinates of a fish on a pixel grid.

    ``scale`` is the body length in pixels. Returns ``(coverage, q, w, part)`` with
    ``q`` 0 at the snout and 1 at the tail tip, ``w`` the signed offset from the
    (undulating) midline in body lengths, ``part`` 0 body, 1 tail, 2 dorsal fin.
    """
    dx = xs - u
    dy = -(ys - v)
    c, s = math.cos(pitch), math.sin(pitch)
    bx = (c * dx + s * dy) / scale
    by = (-s * dx + c * dy) / scale
    bx = bx * facing
    q = 0.5 - bx
    qc = np.clip(q, 0.0, 1.0)
    midline = 0.075 * qc ** 2 * np.sin(2 * np.pi * qc / 0.9 - phase)
    w = by - midline
    aw = np.abs(w)
    hmax = 0.15
    # Body: rounded head (ellipse) to q = 0.3, tapering to the tail stalk at 0.78.
    front = hmax * np.sqrt(np.clip(1 - ((q - 0.3) / 0.3) ** 2, 0, 1))
    taper = hmax * (1 - 0.78 * np.clip((q - 0.3) / 0.48, 0, 1) ** 1.2)
    h_body = np.where(q < 0.3, front, taper)
    f_body = np.where((q >= 0) & (q <= 0.8), h_body - aw, -1.0)
    f_body = np.minimum(f_body, np.where(q < 0.02, q - 0.02 + (h_body - aw), 1.0))
    # Forked tail fin.
    h_tail = hmax * (0.3 + 0.8 * np.clip((q - 0.72) / 0.28, 0, 1) ** 1.2)
    q_end = 0.9 + 0.1 * np.clip(aw / (1.1 * hmax), 0, 1)
    f_tail = np.where(q >= 0.72, np.minimum(h_tail - aw, q_end - q), -1.0)
    # Dorsal fin on the back (w > 0): a triangle over q in 0.28..0.58.
    fin_h = 0.09 * np.clip(1 - np.abs(q - 0.38) / np.where(q < 0.38, 0.1, 0.2), 0, 1)
    f_fin = np.where((w > 0) & (q > 0.28) & (q < 0.58), h_body + fin_h - aw, -1.0)
    f = np.maximum(np.maximum(f_body, f_tail), f_fin)
    coverage = np.clip(0.5 + f * scale, 0.0, 1.0)
    part = np.where(f_body >= np.maximum(f_tail, f_fin), 0, np.where(f_tail >= f_fin, 1, 2))
    return coverage, q, w, part


def _fish_colour(q, w, part, palette_index):
    body, belly, fin = (np.array(c, np.float32) for c in _PALETTES[palette_index])
    hmax = 0.15
    t = np.clip(0.5 - 0.5 * w / hmax, 0.0, 1.0)[..., None]  # 0 back, 1 belly
    col = body * (1 - t) * 0.85 + belly * t
    # Three dark stripes across the body, and a spot at the tail stalk.
    stripe = 0.5 + 0.5 * np.cos(2 * np.pi * (q - 0.22) / 0.19)
    dark = ((stripe > 0.72) & (q > 0.15) & (q < 0.62)) | ((q > 0.68) & (q < 0.74))
    col = np.where(dark[..., None], col * 0.42, col)
    col = np.where((part > 0)[..., None], fin * (0.75 + 0.25 * np.cos(40 * q))[..., None], col)
    # Eye: white ring, black pupil.
    r = np.hypot(q - 0.09, w - 0.035)
    col = np.where((r < 0.035)[..., None], np.array([0.95, 0.95, 0.95], np.float32), col)
    col = np.where((r < 0.022)[..., None], np.array([0.03, 0.03, 0.05], np.float32), col)
    return col * 255.0


def _flicker(t, fps, seed):
    """Slow global lighting gain (a few per cent)."""
    rng = np.random.default_rng([seed, 0xF1])
    p1, p2 = rng.uniform(0, 2 * np.pi, 2)
    s = t / fps
    return 1.0 + 0.025 * math.sin(2 * np.pi * s / 3.7 + p1) + 0.015 * math.sin(2 * np.pi * s / 11.3 + p2)


@dataclass
class FrameTruth:
    """Ground truth of one rendered frame (arrays over the K fish)."""

    masks: list          # K entries: (x0, y0, bool crop) of the visible mask, or None
    centroid: np.ndarray  # (K, 2) visible-mask centroid, NaN if invisible
    area: np.ndarray      # (K,) visible pixels


class FishtankScene:
    """The fish tank: motion simulated up front, frames rendered on demand.

    Parameters
    ----------
    frames : int
        Number of frames.
    seed : int
        Seed of everything random (motion, background, noise, flicker).
    fish : int
        Number of fish.
    size : (int, int)
        Frame width and height in pixels.
    fps : float
        Frame rate.
    noise : float
        Standard deviation of the sensor noise, 0..255 levels per channel.
    headings : int
        How many directions the fish swim along (equal parts of the circle from
        east): 8, the compass, by default; 16 adds the half-way ones.
    """

    def __init__(self, frames: int, seed: int = 0, fish: int = 1, size=(480, 360),
                 fps: float = 30.0, noise: float = 2.0, headings: int = 8):
        if frames < 1:
            raise ValueError("frames must be >= 1")
        if fish < 1:
            raise ValueError("fish must be >= 1")
        if headings < 4:
            raise ValueError("headings must be >= 4")
        self.frames = int(frames)
        self.seed = int(seed)
        self.fish = int(fish)
        self.width, self.height = (int(size[0]), int(size[1]))
        self.fps = float(fps)
        self.noise = float(noise)
        self.camera = Camera(self.width, self.height, focal=1.0 * self.width)
        self.background = make_background(self.width, self.height, self.seed)
        self.headings = int(headings)
        self.paths = simulate_paths(self.frames, self.fish, self.camera, self.seed, self.fps,
                                    headings=self.headings)
        self._yy, self._xx = np.mgrid[0:self.height, 0:self.width].astype(np.float32)

    def render(self, t: int) -> tuple[np.ndarray, FrameTruth]:
        """Render frame ``t``: ``(H, W, 3)`` uint8 RGB and its :class:`FrameTruth`."""
        paths, cam = self.paths, self.camera
        img = self.background.copy()
        K = self.fish
        pos = paths.position[t]
        uv = cam.project(pos)
        order = np.argsort(-pos[:, 2])  # far to near
        covers = [None] * K
        for k in order:
            u, v = uv[k]
            scale = cam.focal * paths.length[k] / pos[k, 2]
            r = int(math.ceil(0.62 * scale)) + 2
            x0, x1 = max(0, int(u) - r), min(self.width, int(u) + r + 1)
            y0, y1 = max(0, int(v) - r), min(self.height, int(v) + r + 1)
            if x0 >= x1 or y0 >= y1:
                continue
            xs, ys = self._xx[y0:y1, x0:x1], self._yy[y0:y1, x0:x1]
            cov, q, w, part = _fish_coverage(xs, ys, u, v, scale, paths.pitch[t, k],
                                             paths.facing[t, k], paths.tail_phase[t, k])
            col = _fish_colour(q, w, part, int(paths.palette[k]))
            a = cov[..., None]
            img[y0:y1, x0:x1] = img[y0:y1, x0:x1] * (1 - a) + col * a
            covers[k] = (x0, y0, cov > 0.5)
        # Visible masks: a fish is hidden where a nearer fish covers it.
        masks = [None] * K
        centroid = np.full((K, 2), np.nan)
        area = np.zeros(K)
        for i, k in enumerate(order):
            if covers[k] is None:
                continue
            x0, y0, m = covers[k]
            m = m.copy()
            for k2 in order[i + 1:]:
                if covers[k2] is None:
                    continue
                a0, b0, m2 = covers[k2]
                ox0, oy0 = max(x0, a0), max(y0, b0)
                ox1 = min(x0 + m.shape[1], a0 + m2.shape[1])
                oy1 = min(y0 + m.shape[0], b0 + m2.shape[0])
                if ox0 < ox1 and oy0 < oy1:
                    m[oy0 - y0:oy1 - y0, ox0 - x0:ox1 - x0] &= \
                        ~m2[oy0 - b0:oy1 - b0, ox0 - a0:ox1 - a0]
            n = int(m.sum())
            area[k] = n
            if n:
                ys, xs = np.nonzero(m)
                centroid[k] = (xs.mean() + x0, ys.mean() + y0)
                masks[k] = (x0, y0, m)
        gain = _flicker(t, self.fps, self.seed)
        rng = np.random.default_rng([self.seed, 0x401, t])
        img *= gain
        img += rng.standard_normal(img.shape, dtype=np.float32) * self.noise
        frame = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        return frame, FrameTruth(masks=masks, centroid=centroid, area=area)

    def __iter__(self):
        for t in range(self.frames):
            yield self.render(t)
