"""Helpers for render tests: in-memory bundles of known tiles (imported by test modules)."""

from __future__ import annotations

import numpy as np

from vsprite.bundle import BUNDLE_SCHEMA, Bundle, validate


def bundle_from_tiles(tiles: np.ndarray, tile_scale: float = 1.0, background=None,
                      tile_bounds=None) -> Bundle:
    """A valid bundle around ``tiles`` (premultiplied RGBA): a ring graph, zero motion."""
    tiles = np.ascontiguousarray(tiles, dtype=np.uint8)
    n, t = tiles.shape[0], tiles.shape[1]
    if tile_bounds is None:
        tile_bounds = opaque_bounds(tiles)
    directions = np.arange(8, dtype=np.float32) * np.float32(np.pi / 4)
    arrays = {
        "tiles": tiles,
        "tile_bounds": np.asarray(tile_bounds, dtype=np.uint16),
        "velocity": np.zeros((n, 2), np.float32),
        "depth": np.ones(n, np.float32),
        "scale": np.ones(n, np.float32),
        "run": np.zeros(n, np.int32),
        "frame": np.arange(n, dtype=np.int32),
        "mirrored": np.zeros(n, np.uint8),
        "source_index": np.arange(n, dtype=np.int32),
        "edge_offsets": np.arange(n + 1, dtype=np.int64),
        "edge_target": ((np.arange(n) + 1) % n).astype(np.int32),
        "edge_cost": np.zeros(n, np.float32),
        "directions": directions,
        "direction_cost": np.zeros((8, n), np.float32),
        "value_direction": np.zeros((8, 2, n), np.float32),
        "value_free": np.zeros(n, np.float32),
    }
    if background is not None:
        arrays["background"] = np.ascontiguousarray(background, dtype=np.uint8)
    meta = {"fps": 25.0, "tile": t, "tile_scale": float(tile_scale), "alpha": 0.9,
            "sigma": 1.0, "blend_frames": 1, "plane": "image"}
    validate("<test bundle>", meta, arrays, BUNDLE_SCHEMA)
    return Bundle(meta, arrays)


def opaque_bounds(tiles: np.ndarray) -> np.ndarray:
    """x0, y0, x1, y1 (exclusive) of the non-transparent pixels of each tile."""
    bounds = np.zeros((len(tiles), 4), np.uint16)
    for i, tile in enumerate(tiles):
        ys, xs = np.nonzero(tile[..., 3])
        if len(xs):
            bounds[i] = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    return bounds


def box_tile(t: int, rgba, box) -> np.ndarray:
    """A transparent ``t`` x ``t`` tile with an opaque rectangle ``box = (x0, y0, x1, y1)``."""
    tile = np.zeros((t, t, 4), np.uint8)
    x0, y0, x1, y1 = box
    tile[y0:y1, x0:x1] = rgba
    return tile


RED = (255, 0, 0, 255)
GREEN = (0, 255, 0, 255)
BLUE = (0, 0, 255, 255)
