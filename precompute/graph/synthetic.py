"""A sprite set with known truth, made without footage: a fish swimming, seen from above.

For tests and benchmarks of ``vsprite build`` that must not depend on extraction.
The fish's heading follows a smooth random process (straight stretches and turns
both ways), its speed varies slowly, and its tail beats at a speed-dependent
rate; the tile is rendered in the fish's heading, so sprites that look alike also
move alike. The sequence is cut into runs (as a tracker that loses the fish
would), with a few frames missing at every cut.
"""

from __future__ import annotations

import numpy as np

from vsprite.precompute.extract import SpriteSet


def swimming_sprites(n_sprites: int = 1500, tile: int = 32, seed: int = 0,
                     run_length: tuple[int, int] = (40, 160), speed: tuple[float, float] = (1.0, 3.0),
                     max_turn_deg: float = 8.0, fps: float = 25.0,
                     chunk: int = 2048) -> SpriteSet:
    """Render a swimming fish as a :class:`SpriteSet` with ground-truth velocities.

    Parameters
    ----------
    n_sprites : int
        Number of sprites (frames with the fish).
    tile : int
        Tile size T.
    seed : int
        Random seed; the same seed gives the same set.
    run_length : (int, int)
        Range of run lengths (uniform).
    speed : (float, float)
        Range of swimming speeds, world units (source px) per frame.
    max_turn_deg : float
        Largest turn rate, degrees per frame.
    fps : float
        Frame rate written to the metadata.
    chunk : int
        Tiles rendered at a time (bounds memory for large sets).

    Returns
    -------
    SpriteSet
        With ``meta["truth"]`` describing the generator; velocities are exact
        (world units per frame, y up).
    """
    rng = np.random.default_rng(seed)
    n = int(n_sprites)
    heading, speeds, phase = _swim(n, rng, speed, np.deg2rad(max_turn_deg))
    velocity = np.stack([speeds * np.cos(heading), speeds * np.sin(heading)], axis=1)

    # Runs: cut the sequence; a few frames are lost at every cut.
    lengths = []
    while sum(lengths) < n:
        lengths.append(int(rng.integers(run_length[0], run_length[1] + 1)))
    lengths[-1] -= sum(lengths) - n
    if lengths[-1] <= 0:
        lengths.pop()
    run = np.repeat(np.arange(len(lengths), dtype=np.int32), lengths)
    gaps = np.zeros(n, dtype=np.int64)
    starts = np.cumsum([0] + lengths[:-1])
    gaps[starts[1:]] = rng.integers(2, 6, size=len(starts) - 1)
    frame = (np.arange(n) + np.cumsum(gaps)).astype(np.int32)

    world = np.cumsum(velocity, axis=0)  # the fish's path, world units, y up
    world -= world.min(axis=0) - tile
    height = int(np.ceil(world[:, 1].max())) + tile
    width = int(np.ceil(world[:, 0].max())) + tile
    centroid = np.stack([world[:, 0], height - world[:, 1]], axis=1).astype(np.float32)

    tiles = np.empty((n, tile, tile, 4), dtype=np.uint8)
    for a in range(0, n, chunk):
        tiles[a:a + chunk] = render_fish_tiles(heading[a:a + chunk], phase[a:a + chunk], tile)
    area = tiles[..., 3].reshape(n, -1).sum(axis=1, dtype=np.float64) / 255.0

    half = tile // 2
    cx = np.round(centroid[:, 0]).astype(np.int32)
    cy = np.round(centroid[:, 1]).astype(np.int32)
    bbox = np.stack([cx - half, cy - half, cx + half, cy + half], axis=1).astype(np.int32)
    position = np.stack([world[:, 0], world[:, 1], np.ones(n)], axis=1).astype(np.float32)
    arrays = {
        "tiles": tiles, "frame": frame, "run": run, "track": np.zeros(n, dtype=np.int32),
        "centroid": centroid, "bbox": bbox, "area": area.astype(np.float32),
        "depth": np.ones(n, dtype=np.float32), "scale": np.ones(n, dtype=np.float32),
        "position": position, "velocity": velocity.astype(np.float32),
        "mirrored": np.zeros(n, dtype=np.uint8),
    }
    meta = {
        "fps": float(fps), "tile": int(tile), "tile_scale": 1.0,
        "frame_size": [width, height], "frames_read": int(frame[-1]) + 1 if n else 0,
        "frames_with_sprites": n, "plane": "ground", "source": f"synthetic fish (seed {seed})",
        "producer": "vsprite.precompute.graph.synthetic.swimming_sprites",
        "truth": {"generator": "swimming_sprites", "seed": int(seed), "speed": list(speed),
                  "max_turn_deg": float(max_turn_deg)},
    }
    return SpriteSet(meta, arrays)


def _swim(n, rng, speed, max_turn):
    """Heading (rad, world, CCW from +x), speed and tail phase of each frame."""
    # Turn rate: piecewise constant segments (straight or turning either way),
    # smoothed so the heading changes without kinks.
    rate = np.empty(n)
    i = 0
    while i < n:
        length = int(rng.integers(15, 60))
        kind = rng.random()
        value = 0.0 if kind < 0.3 else rng.uniform(0.3, 1.0) * max_turn * rng.choice([-1, 1])
        rate[i:i + length] = value
        i += length
    rate = _smooth(rate, 9)
    heading = np.mod(rng.uniform(0, 2 * np.pi) + np.cumsum(rate), 2 * np.pi)
    level = _smooth(rng.uniform(0, 1, n + 80), 41)[40:40 + n]
    level = (level - level.min()) / max(np.ptp(level), 1e-9)
    speeds = speed[0] + (speed[1] - speed[0]) * level
    phase = np.cumsum(0.35 + 0.12 * speeds)
    return heading, speeds, phase


def _smooth(x, width):
    kernel = np.hanning(width + 2)[1:-1]
    kernel /= kernel.sum()
    pad = width // 2
    return np.convolve(np.pad(x, pad, mode="edge"), kernel, mode="valid")[: x.shape[0]]


def render_fish_tiles(heading: np.ndarray, phase: np.ndarray, tile: int) -> np.ndarray:
    """Premultiplied RGBA tiles of a fish seen from above, pointing along ``heading``.

    ``heading`` is in world coordinates (y up, counter-clockwise from +x); the tile
    is an image (y down), so the fish points at ``(cos h, -sin h)`` in the tile.
    """
    h = np.asarray(heading, dtype=np.float32)[:, None, None]
    ph = np.asarray(phase, dtype=np.float32)[:, None, None]
    t = float(tile)
    coords = (np.arange(tile, dtype=np.float32) + 0.5) - t / 2
    dx = coords[None, None, :]
    dy = -coords[None, :, None]  # world y up
    cos, sin = np.cos(h), np.sin(h)
    u = dx * cos + dy * sin            # along the fish, forward positive
    w = -dx * sin + dy * cos           # across the fish
    a = 0.30 * t                        # body half-length
    b = 0.11 * t                        # body half-width
    # The body bends towards the tail with the tail beat.
    bend = 0.10 * t * np.sin(ph) * np.clip((a - u) / (2 * a), 0, 1.5) ** 2
    wc = w - bend
    taper = np.clip(1.0 - 0.45 * np.clip(-u / a, 0, 1), 0.2, 1.0)
    r = np.sqrt((u / a) ** 2 + (wc / (b * taper)) ** 2)
    body = np.clip((1.0 - r) * b * taper + 0.5, 0, 1)
    # Tail fin: a fork behind the body that widens away from it, swinging.
    tail_len = 0.16 * t
    s = (-a - u) / tail_len                      # 0 at the body, 1 at the tip
    fin_w = (0.25 + 0.9 * np.clip(s, 0, 1)) * 0.10 * t
    fin = np.clip(np.minimum(fin_w - np.abs(wc - 0.06 * t * np.sin(ph) * s), 1e9) + 0.5, 0, 1)
    fin *= np.clip(np.minimum(s + 0.3, 1.0 - s) * tail_len + 0.5, 0, 1)
    alpha = np.maximum(body, fin)
    # Colours: an orange body with dark bands, a pale fin, dark eyes.
    band = 0.5 + 0.5 * np.cos(u / a * 7.0)
    shade = np.clip(1.0 - 0.25 * np.abs(wc) / b, 0.6, 1.0)
    red = (0.95 - 0.35 * band) * shade
    green = (0.50 - 0.25 * band) * shade
    blue = (0.12 + 0.05 * band) * shade
    eyes = np.clip(0.05 * t - np.sqrt((u - 0.6 * a) ** 2 + (np.abs(wc) - 0.55 * b) ** 2) + 0.5,
                   0, 1) * body
    rgb = np.stack([red, green, blue], axis=-1)
    fin_rgb = np.array([1.0, 0.85, 0.55], dtype=np.float32)
    is_fin = (fin > body)[..., None]
    rgb = np.where(is_fin, fin_rgb, rgb) * (1.0 - eyes[..., None]) + 0.05 * eyes[..., None]
    rgba = np.concatenate([rgb * alpha[..., None], alpha[..., None]], axis=-1)
    return np.clip(np.round(rgba * 255.0), 0, 255).astype(np.uint8)
