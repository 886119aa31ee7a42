"""The ``.sprites`` file: what extraction writes and ``vsprite build`` reads.

It uses the same zip-of-npy container as bundles (``engine/bundle/FORMAT.md``),
with ``kind = "sprites"``.

Ordering invariant: sprites are sorted by run, then by source frame, and the
sprites of one run are consecutive. Sprite ``i+1`` is the original successor of
sprite ``i`` exactly when ``run[i+1] == run[i]``; no stage may assume more.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engine.bundle import ArraySpec, Schema, read_container, write_container


def _check_runs(meta, arrays, dims):
    run = arrays.get("run")
    if run is None or run.size == 0:
        return None
    if (np.diff(run) < 0).any():
        return "sprites are not sorted by run"
    frame = arrays.get("frame")
    if frame is not None:
        same = run[1:] == run[:-1]
        if (np.diff(frame)[same] <= 0).any():
            return "sprites of one run are not in increasing frame order"
    return None


SPRITES_SCHEMA = Schema(
    kind="sprites",
    required_meta=("fps", "tile", "tile_scale", "frame_size", "frames_read",
                   "frames_with_sprites"),
    arrays={
        "tiles": ArraySpec("|u1", ("N", "T", "T", 4),
                           doc="premultiplied RGBA tiles centred on the centroid, "
                               "scaled to the reference depth"),
        "frame": ArraySpec("<i4", ("N",), nonnegative=True, doc="source frame index"),
        "run": ArraySpec("<i4", ("N",), nonnegative=True,
                         doc="run id; runs are contiguous and sorted"),
        "track": ArraySpec("<i4", ("N",), nonnegative=True, doc="creature (track) id"),
        "centroid": ArraySpec("<f4", ("N", 2), finite=True,
                              doc="alpha-weighted centroid in source pixels (x right, y down)"),
        "bbox": ArraySpec("<i4", ("N", 4), doc="x0, y0, x1, y1 (exclusive) in source pixels"),
        "area": ArraySpec("<f4", ("N",), finite=True, nonnegative=True,
                          doc="alpha sum in source pixels, before correction"),
        "depth": ArraySpec("<f4", ("N",), finite=True, doc="relative depth, reference = 1"),
        "scale": ArraySpec("<f4", ("N",), finite=True,
                           doc="tile px per source px applied to this sprite"),
        "position": ArraySpec("<f4", ("N", 3), finite=True,
                              doc="world position X, Y (up), Z = depth; world unit = "
                                  "one source pixel at depth 1"),
        "velocity": ArraySpec("<f4", ("N", 2), finite=True,
                              doc="world units per frame in the motion plane (x right, y up)"),
        "mirrored": ArraySpec("|u1", ("N",), doc="1 if a mirrored copy (--mirror)"),
        "background": ArraySpec("|u1", ("H", "W", 3), required=False,
                                doc="background plate, RGB"),
    },
    checks=(_check_runs,),
)


class SpriteSet:
    """A loaded ``.sprites`` file: arrays as attributes plus ``meta``."""

    def __init__(self, meta: dict, arrays: dict, path: Path | None = None):
        self.meta = dict(meta)
        self.path = path
        for name in SPRITES_SCHEMA.arrays:
            setattr(self, name, arrays.get(name))

    def __len__(self) -> int:
        return int(self.tiles.shape[0])

    @property
    def tile_size(self) -> int:
        return int(self.tiles.shape[1])

    @property
    def fps(self) -> float:
        return float(self.meta["fps"])

    def next_in_run(self) -> np.ndarray:
        """Boolean ``(N,)``: sprite ``i+1`` originally followed sprite ``i``."""
        out = np.zeros(len(self), dtype=bool)
        out[:-1] = self.run[1:] == self.run[:-1]
        return out

    def arrays(self) -> dict:
        return {name: getattr(self, name) for name in SPRITES_SCHEMA.arrays
                if getattr(self, name) is not None}


def load_sprites(path) -> SpriteSet:
    """Load and validate a ``.sprites`` file (raises ``BundleError`` in one line)."""
    meta, arrays = read_container(path, SPRITES_SCHEMA)
    return SpriteSet(meta, arrays, Path(path))


def save_sprites(path, meta: dict, arrays: dict) -> Path:
    """Validate and write a ``.sprites`` file atomically. Tiles are deflated
    (mostly transparent, they shrink several-fold)."""
    return write_container(path, "sprites", meta, arrays, compress=("tiles", "background"),
                           schema=SPRITES_SCHEMA)
