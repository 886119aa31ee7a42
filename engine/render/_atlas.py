"""Sprite tiles on the GPU: texture arrays ("pages") with mipmaps, premultiplied alpha."""

from __future__ import annotations

import numpy as np

from ..errors import VspriteError

#: Width of the 2D texture that holds the per-tile crop bounds (texelFetch by tile id).
BOUNDS_TEXTURE_WIDTH = 1024


class TileAtlas:
    """All tiles of a bundle in texture arrays of at most ``max_layers`` layers each.

    Tile ``i`` lives in page ``i // layers_per_page``, layer ``i % layers_per_page``.
    Tiles are premultiplied RGBA (as stored in bundles); mipmaps are built by the
    driver's box filter, which is correct for premultiplied colour.

    Parameters
    ----------
    ctx : moderngl.Context
    tiles : ndarray, (N, T, T, 4) uint8
        Premultiplied RGBA tiles, row 0 at the top.
    tile_bounds : ndarray, (N, 4), optional
        Opaque bounds x0, y0, x1, y1 (exclusive) of each tile, in tile pixels; the
        billboard quad is cropped to them (grown by one texel for the linear
        filter). Default: the whole tile.
    max_layers : int, optional
        Layers per page; default ``GL_MAX_ARRAY_TEXTURE_LAYERS``.
    mipmaps : bool
        Build mipmaps and sample with trilinear filtering (default), else bilinear.
    """

    def __init__(self, ctx, tiles: np.ndarray, tile_bounds: np.ndarray | None = None,
                 max_layers: int | None = None, mipmaps: bool = True):
        import moderngl

        tiles = np.ascontiguousarray(tiles, dtype=np.uint8)
        if tiles.ndim != 4 or tiles.shape[3] != 4 or tiles.shape[1] != tiles.shape[2]:
            raise VspriteError(f"tiles must be (N, T, T, 4) uint8, got {tiles.shape}")
        n, t = int(tiles.shape[0]), int(tiles.shape[1])
        if n == 0:
            raise VspriteError("the bundle has no tiles to draw")
        limit = int(ctx.info.get("GL_MAX_ARRAY_TEXTURE_LAYERS", 256))
        self.layers_per_page = min(limit, int(max_layers) if max_layers else limit)
        self.n_tiles = n
        self.tile_size = t
        self.pages = []
        for start in range(0, n, self.layers_per_page):
            chunk = tiles[start:start + self.layers_per_page]
            tex = ctx.texture_array((t, t, len(chunk)), 4, chunk.tobytes())
            tex.repeat_x = tex.repeat_y = False
            if mipmaps:
                tex.build_mipmaps()
                tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            else:
                tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self.pages.append(tex)

        if tile_bounds is None:
            bounds = np.tile(np.array([0, 0, t, t], dtype=np.float32), (n, 1))
        else:
            bounds = np.asarray(tile_bounds, dtype=np.float32).reshape(n, 4).copy()
            # One texel of slack: the linear filter reads half a texel outside the bounds.
            bounds[:, :2] -= 1.0
            bounds[:, 2:] += 1.0
            np.clip(bounds, 0.0, float(t), out=bounds)
            empty = (bounds[:, 2] <= bounds[:, 0]) | (bounds[:, 3] <= bounds[:, 1])
            bounds[empty] = 0.0  # fully transparent tile: a zero-area quad
        self.bounds = bounds
        rows = -(-n // BOUNDS_TEXTURE_WIDTH)
        padded = np.zeros((rows * BOUNDS_TEXTURE_WIDTH, 4), dtype=np.float32)
        padded[:n] = bounds / float(t)  # as fractions of the tile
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
