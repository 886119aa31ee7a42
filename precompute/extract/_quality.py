"""Quality warnings at the end of ``vsprite extract`` and ``make``: one line each, with the fix.

Each test reads only the sprites and their metadata, so ``vsprite inspect``
can show the same lines for a file written earlier.
"""

from __future__ import annotations

import numpy as np

#: Fewer moving sprites than this in a compass direction: it cannot be steered well.
FEW_PER_DIRECTION = 5
#: A sprite moves when its speed exceeds this share of the median speed.
MOVING_SHARE = 0.25
#: The creature's median height in the tiles below this (px): a few pixels high.
SMALL_IN_TILE = 16
#: Unresolved plate pixels above this share of the creature's area: the plate
#: still contains (part of) the creature.
PLATE_SHARE = 0.1
_COMPASS = ("east", "north-east", "north", "north-west", "west", "south-west", "south",
            "south-east")


def direction_counts(velocity: np.ndarray) -> np.ndarray:
    """Moving sprites per compass direction (east first, counter-clockwise, y up)."""
    v = np.asarray(velocity, np.float64).reshape(-1, 2)
    speed = np.hypot(v[:, 0], v[:, 1])
    if speed.size == 0 or not np.any(speed > 0):
        return np.zeros(8, np.int64)
    moving = speed > MOVING_SHARE * float(np.median(speed[speed > 0]))
    sector = np.round(np.arctan2(v[moving, 1], v[moving, 0]) / (np.pi / 4)).astype(int) % 8
    return np.bincount(sector, minlength=8)


def quality_warnings(sprites) -> list[str]:
    """The warnings for a :class:`~vsprite.precompute.extract.SpriteSet` (possibly none)."""
    meta = sprites.meta
    n = len(sprites)
    out = []
    mirrored = int(meta.get("mirrored_sprites", 0) or 0)
    kept = n - mirrored
    area = float(np.median(sprites.area)) if n else 0.0
    unresolved = int(meta.get("plate_unresolved_px", 0) or 0)
    if unresolved and unresolved >= max(20.0, PLATE_SHARE * area):
        out.append(f"the background plate still contains the creature ({unresolved} px that "
                   f"no calibration frame shows uncovered): give --background FRAME.png, a "
                   f"frame or photo of the empty scene")
    fragments = int(meta.get("dropped_fragments", 0) or 0)
    merged = int(meta.get("dropped_merged", 0) or 0)
    short = int(meta.get("dropped_sprites", 0) or 0)
    dropped = fragments + merged + short
    if dropped > kept:
        out.append(f"most sprites were dropped ({dropped} of {dropped + kept}: {short} in runs "
                   f"shorter than --min-run, {fragments} fragments, {merged} merged): try "
                   f"--objects N for several creatures, a lower --min-run or --threshold")
    if n:
        counts = direction_counts(sprites.velocity)
        few = [f"{_COMPASS[d]} {counts[d]}" for d in range(8) if counts[d] < FEW_PER_DIRECTION]
        if few:
            fix = ("film the creature moving that way too" if mirrored
                   else "film the creature moving that way too, or add --mirror for a "
                        "side-on creature")
            out.append(f"few moving sprites in some compass directions ({', '.join(few)}): "
                       f"the creature cannot be steered well there; {fix}")
        height = (sprites.bbox[:, 3] - sprites.bbox[:, 1]).astype(np.float64) * sprites.scale
        tall = float(np.median(height))
        if tall < SMALL_IN_TILE:
            tile = int(sprites.tile_size)
            bigger = tile * int(2 ** np.ceil(np.log2(SMALL_IN_TILE * 2 / max(tall, 1.0))))
            out.append(f"the creature is only {tall:.0f} px high in the {tile} px tiles: "
                       f"use --tile {min(max(bigger, 2 * tile), 1024)}")
    return out
