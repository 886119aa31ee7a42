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

from vsprite.bundle import ArraySpec, Schema, read_container, write_container
from vsprite.bundle.meta import Field, integer, number
from vsprite.bundle.schema import (FPS, MAX_COORDINATE, MAX_FRAME_SIDE, MAX_PICTURE_SIDE,
                                   MAX_TILE, PLANE, TILE, TILE_SCALE, check_tile)

#: What ``vsprite build`` and ``vsprite inspect`` read from a ``.sprites`` file's
#: metadata (FORMAT.md); the shared fields come from the bundle schema, so that a
#: file that loads here builds a bundle that loads too.
SPRITES_META = {
    "fps": FPS,
    "tile": TILE,
    "tile_scale": TILE_SCALE,
    "frame_size": Field("list", required=True, low=2, high=2,
                        items=integer(1, MAX_FRAME_SIDE)),
    "frames_read": integer(0, 2 ** 31 - 1, required=True),
    "frames_with_sprites": integer(0, 2 ** 31 - 1, required=True),
    "plane": PLANE,
    "mirrored_sprites": integer(0, 2 ** 31 - 1),
    # Counts the report and its warnings read as int(value or 0).
    **{key: integer(0, 2 ** 63 - 1, nullable=True)
       for key in ("dropped_fragments", "dropped_merged", "dropped_sprites", "ghost_blobs",
                   "plate_repaired_px", "plate_unresolved_px")},
    # The floor camera of ground-plane footage; the build checks their finiteness.
    "horizon_row": number(-1e7, 1e7, finite=False),
    "focal_px": number(1e-3, 1e7, finite=False),
    "image_centre": Field("list", nullable=True, low=2, high=2, items=number(-1e7, 1e7)),
    "options": Field("object"),
}


def _check_frames(meta, arrays, dims):
    if int(meta.get("frames_with_sprites", 0)) > int(meta.get("frames_read", 0)):
        return (f"metadata frames_with_sprites = {meta['frames_with_sprites']} is more than "
                f"frames_read = {meta['frames_read']}")
    return None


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
        "centroid": ArraySpec("<f4", ("N", 2), finite=True, bound=MAX_COORDINATE,
                              doc="alpha-weighted centroid in source pixels (x right, y down)"),
        "bbox": ArraySpec("<i4", ("N", 4), doc="x0, y0, x1, y1 (exclusive) in source pixels"),
        "area": ArraySpec("<f4", ("N",), finite=True, nonnegative=True, bound=1e12,
                          doc="alpha sum in source pixels, before correction"),
        "depth": ArraySpec("<f4", ("N",), finite=True, bound=MAX_COORDINATE,
                       doc="relative depth, reference = 1"),
        "scale": ArraySpec("<f4", ("N",), finite=True, bound=MAX_COORDINATE,
                           doc="tile px per source px applied to this sprite"),
        "position": ArraySpec("<f4", ("N", 3), finite=True, bound=MAX_COORDINATE,
                              doc="world position X, Y (up), Z = depth; world unit = "
                                  "one source pixel at depth 1"),
        "velocity": ArraySpec("<f4", ("N", 2), finite=True, bound=MAX_COORDINATE,
                              doc="world units per frame in the motion plane (x right, y up)"),
        "mirrored": ArraySpec("|u1", ("N",), doc="1 if a mirrored copy (--mirror)"),
        "background": ArraySpec("|u1", ("H", "W", 3), required=False,
                                doc="background plate, RGB"),
    },
    meta=SPRITES_META,
    dims={"N": (0, 2 ** 31 - 2), "T": (1, MAX_TILE), "H": (1, MAX_PICTURE_SIDE),
          "W": (1, MAX_PICTURE_SIDE)},
    checks=(check_tile, _check_frames, _check_runs),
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
