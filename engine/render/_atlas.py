"""Sprite tiles on the GPU: texture arrays ("pages") with mipmaps, premultiplied alpha."""

from __future__ import annotations

import numpy as np

from ..errors import VspriteError

#: Width of the 2D texture that holds the per-tile crop bounds (texelFetch by tile id).
BOUNDS_TEXTURE_WIDTH = 1024


class TileAtlas:
    """The tiles of one or more bundles in texture arrays ("pages") of at most
    ``max_layers`` layers each.

    With one bundle, tile ``i`` lives in page ``i // layers_per_page``, layer
    ``i % layers_per_page``. Several bundles (a scene of several species) share
    one id space: group ``g``'s tile ``i`` has the global id ``base[g] + i``, and
    every group starts on a page of its own (tile sizes may differ between
    groups). Tiles are premultiplied RGBA (as stored in bundles); mipmaps are
    built by the driver's box filter, which is correct for premultiplied colour.

    Parameters
    ----------
    ctx : moderngl.Context
    tiles : ndarray (N, T, T, 4) uint8, or a list of them (one per group)
        Premultiplied RGBA tiles, row 0 at the top.
    tile_bounds : ndarray (N, 4), or a list of them (entries may be None), optional
        Opaque bounds x0, y0, x1, y1 (exclusive) of each tile, in tile pixels; the
        billboard quad is cropped to them (grown by one texel for the linear
        filter). Default: the whole tile.
    max_layers : int, optional
        Layers per page; default ``GL_MAX_ARRAY_TEXTURE_LAYERS``.
    mipmaps : bool
        Build mipmaps and sample with trilinear filtering (default), else bilinear.
    """

    def __init__(self, ctx, tiles, tile_bounds=None, max_layers: int | None = None,
                 mipmaps: bool = True):
        import moderngl

        groups = list(tiles) if isinstance(tiles, (list, tuple)) else [tiles]
        if isinstance(tiles, (list, tuple)):
            bounds_in = list(tile_bounds) if tile_bounds is not None else [None] * len(groups)
        else:
            bounds_in = [tile_bounds]
        if not groups or len(bounds_in) != len(groups):
            raise VspriteError("tile atlas: one bounds array (or None) per group of tiles")
        limit = int(ctx.info.get("GL_MAX_ARRAY_TEXTURE_LAYERS", 256))
        self.layers_per_page = min(limit, int(max_layers) if max_layers else limit)
        lpp = self.layers_per_page
        self.pages = []
        self.base = []         # global id of each group's tile 0
        self.group_sizes = []  # tiles of each group
        fractions = []
        for tiles_g, bounds_g in zip(groups, bounds_in):
            tiles_g = np.ascontiguousarray(tiles_g, dtype=np.uint8)
            if tiles_g.ndim != 4 or tiles_g.shape[3] != 4 or tiles_g.shape[1] != tiles_g.shape[2]:
                raise VspriteError(f"tiles must be (N, T, T, 4) uint8, got {tiles_g.shape}")
            n, t = int(tiles_g.shape[0]), int(tiles_g.shape[1])
            if n == 0:
                raise VspriteError("the bundle has no tiles to draw")
            self.base.append(len(self.pages) * lpp)
            self.group_sizes.append(n)
            for start in range(0, n, lpp):
                chunk = tiles_g[start:start + lpp]
                tex = ctx.texture_array((t, t, len(chunk)), 4, chunk.tobytes())
                tex.repeat_x = tex.repeat_y = False
                if mipmaps:
                    tex.build_mipmaps()
                    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
                else:
                    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
                self.pages.append(tex)
            # Crop bounds as fractions of the group's own tile, padded to its pages.
            padded = np.zeros((-(-n // lpp) * lpp, 4), np.float32)
            padded[:n] = _slack_bounds(bounds_g, n, t) / float(t)
            fractions.append(padded)
        self.n_tiles = self.base[-1] + self.group_sizes[-1]
        self.tile_size = int(np.asarray(groups[0]).shape[1])
        bounds = np.concatenate(fractions)[:self.n_tiles]
        #: Crop bounds with their slack, as fractions of each tile, by global id.
        self.bounds = bounds
        n = self.n_tiles
        rows = -(-n // BOUNDS_TEXTURE_WIDTH)
        padded = np.zeros((rows * BOUNDS_TEXTURE_WIDTH, 4), dtype=np.float32)
        padded[:n] = bounds
        width = min(n, BOUNDS_TEXTURE_WIDTH) if rows == 1 else BOUNDS_TEXTURE_WIDTH
        data = padded.reshape(rows, BOUNDS_TEXTURE_WIDTH, 4)[:, :width]
        self.bounds_width = width  # texels per row: tile i is at (i % width, i // width)
        self.bounds_texture = ctx.texture((width, rows), 4, np.ascontiguousarray(data).tobytes(),
                                          dtype="f4")
        self.bounds_texture.filter = (moderngl.NEAREST, moderngl.NEAREST)

    @property
    def n_pages(self) -> int:
        return len(self.pages)

    def release(self) -> None:
        for tex in self.pages:
            tex.release()
        self.bounds_texture.release()
        self.pages = []


def _slack_bounds(tile_bounds, n: int, t: int) -> np.ndarray:
    """Opaque bounds in tile pixels, grown by one texel of slack (the linear filter
    reads half a texel outside them); the whole tile when none are given."""
    if tile_bounds is None:
        return np.tile(np.array([0, 0, t, t], dtype=np.float32), (n, 1))
    bounds = np.asarray(tile_bounds, dtype=np.float32).reshape(n, 4).copy()
    bounds[:, :2] -= 1.0
    bounds[:, 2:] += 1.0
    np.clip(bounds, 0.0, float(t), out=bounds)
    empty = (bounds[:, 2] <= bounds[:, 0]) | (bounds[:, 3] <= bounds[:, 1])
    bounds[empty] = 0.0  # fully transparent tile: a zero-area quad
    return bounds
