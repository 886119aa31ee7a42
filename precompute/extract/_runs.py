"""Runs of consecutive sprites: depth, perspective scale, tiles and velocity.

A run is one creature seen in consecutive frames with a usable matte. Depth is
smoothed along the run (a single frame's area is noisy), every tile is scaled to
the reference depth, and the velocity is the smoothed derivative of the world
position. Tiles are rendered in chunks as soon as the smoothing window has moved
past them, so a long run never holds more than a few dozen source cut-outs.

Depth cues (``cue``):

``area``
    ``z = sqrt(area_ref / area)``: linear size is proportional to 1 / depth.
``row``
    For a creature on a ground plane seen obliquely: the image row ``v`` of its
    lowest point gives ``z = (v_ref - v_h) / (v - v_h)``, with ``v_h`` the horizon
    row (fitted from the footage or given).
``fused``
    The geometric mean of the two.

In every case ``z = 1`` at the reference depth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.signal import savgol_filter

from ._kernels import render_tile_batch

#: Depth smoothing: a median over 5 frames (drops one-frame matte glitches), then
#: a Gaussian of this sigma (frames), truncated at 3 sigma.
DEPTH_SIGMA = 4.0
_MEDIAN = 5
LAG = _MEDIAN // 2 + int(3 * DEPTH_SIGMA)
#: Tiles are rendered in chunks of this many sprites.
CHUNK = 48
#: Velocity: a 5-frame median of the world position, then a quadratic
#: Savitzky-Golay derivative over this many frames.
VELOCITY_WINDOW = 15
#: A sprite whose area at the reference depth (area x depth^2) is below
#: FRAGMENT or above MERGED times its run's median is a fragment (a lone leg, a
#: creature cut in two) or a merge (two creatures, a creature and clutter): it
#: is dropped and the run split there.
FRAGMENT = 0.5
MERGED = 1.8
#: Runs shorter than this have too few sprites for a usual size: kept whole.
MIN_FOR_OUTLIERS = 8


@dataclass
class DepthModel:
    """How depth is read from a sprite (see the module docstring)."""

    cue: str = "area"
    area_ref: float = 1.0
    horizon: float | None = None
    row_ref: float | None = None

    def raw(self, area: np.ndarray, bottom: np.ndarray) -> np.ndarray:
        area = np.maximum(np.asarray(area, np.float64), 1.0)
        z_area = np.sqrt(self.area_ref / area)
        if self.cue == "area":
            return z_area
        gap = np.maximum(np.asarray(bottom, np.float64) - self.horizon, 1.0)
        z_row = (self.row_ref - self.horizon) / gap
        if self.cue == "row":
            return z_row
        return np.sqrt(z_area * z_row)


def smooth_log(values: np.ndarray, sigma: float = DEPTH_SIGMA) -> np.ndarray:
    """Robustly smooth a positive series in log space (median, then Gaussian)."""
    log = np.log(np.asarray(values, np.float64))
    if log.size >= _MEDIAN:
        log = ndimage.median_filter(log, size=_MEDIAN, mode="nearest")
    if log.size > 1 and sigma > 0:
        log = ndimage.gaussian_filter1d(log, sigma, mode="nearest", truncate=3.0)
    return np.exp(log)


def smooth_velocity(xy: np.ndarray, window: int = VELOCITY_WINDOW) -> np.ndarray:
    """Per-frame velocity of an ``(n, 2)`` track, robust to matte jitter."""
    xy = np.asarray(xy, np.float64)
    n = xy.shape[0]
    if n < 2:
        return np.zeros_like(xy)
    if n < 4:
        return np.repeat(((xy[-1] - xy[0]) / (n - 1))[None], n, axis=0)
    robust = ndimage.median_filter(xy, size=(_MEDIAN, 1), mode="nearest") if n >= _MEDIAN else xy
    w = min(window, n if n % 2 else n - 1)
    return savgol_filter(robust, w, min(2, w - 2), deriv=1, axis=0, mode="interp")


@dataclass
class Geometry:
    """Image-to-world mapping shared by every run."""

    width: int
    height: int
    plane: str = "image"       # "image" or "ground"
    focal: float = 1.0         # px, for the ground plane's forward axis

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0


@dataclass
class Run:
    """Sprites of one run, gathered frame by frame."""

    track: int
    frames: list = field(default_factory=list)
    centroid: list = field(default_factory=list)
    bbox: list = field(default_factory=list)
    area: list = field(default_factory=list)
    bottom: list = field(default_factory=list)
    radius: list = field(default_factory=list)
    crops: list = field(default_factory=list)    # rgba cut-outs not yet rendered
    origins: list = field(default_factory=list)
    tiles: list = field(default_factory=list)    # positions in the TileStore, per chunk
    rendered: int = 0
    mattes: list | None = None                   # (x0, y0, alpha u1) if kept

    def keep_mattes(self) -> "Run":
        self.mattes = []
        return self

    def __len__(self):
        return len(self.frames)

    def add(self, frame: int, blob) -> None:
        self.frames.append(frame)
        self.centroid.append(blob.centroid)
        self.bbox.append(blob.bbox)
        self.area.append(blob.area)
        self.bottom.append(blob.bottom)
        self.radius.append(blob.radius)
        self.crops.append(blob.rgba)
        self.origins.append((blob.x0, blob.y0))
        if self.mattes is not None:
            self.mattes.append((blob.x0, blob.y0, blob.rgba[..., 3].copy()))

    def depth(self, model: DepthModel) -> np.ndarray:
        return smooth_log(model.raw(self.area, self.bottom))


class TileStore:
    """Rendered tiles in large slabs, gathered into one array at the end.

    Slabs of 40 MiB (above glibc's largest mmap threshold, 32 MiB) are allocated
    and freed by the system directly, so handing them over one by one to the
    final array never holds the tiles twice.
    """

    def __init__(self, tile: int):
        self.tile = int(tile)
        self.per_slab = max(1, (40 << 20) // (self.tile * self.tile * 4))
        self.slabs: list = []
        self.count = 0

    def add(self, tiles: np.ndarray) -> np.ndarray:
        """Store ``(n, T, T, 4)`` tiles; returns their positions."""
        start = self.count
        done = 0
        while done < len(tiles):
            slot = self.count % self.per_slab
            if slot == 0:
                self.slabs.append(np.empty((self.per_slab, self.tile, self.tile, 4), np.uint8))
            k = min(len(tiles) - done, self.per_slab - slot)
            self.slabs[-1][slot:slot + k] = tiles[done:done + k]
            done += k
            self.count += k
        return np.arange(start, self.count, dtype=np.int64)

    def gather(self, positions: np.ndarray, total: int | None = None) -> np.ndarray:
        """``out[i] = tile at positions[i]``, releasing each slab once copied.

        ``total`` (>= len(positions)) leaves room at the end for more tiles.
        """
        n = len(positions)
        out = np.empty((total or n, self.tile, self.tile, 4), np.uint8)
        slab_of = positions // self.per_slab
        for s in range(len(self.slabs)):
            dest = np.flatnonzero(slab_of == s)
            if dest.size:
                out[dest] = self.slabs[s][positions[dest] - s * self.per_slab]
            self.slabs[s] = None
        self.slabs = []
        return out


class RunFinisher:
    """Turns runs into sprite records and tiles; owns the global scale.

    Parameters
    ----------
    geometry : Geometry
    depth_model : DepthModel
    tile : int
        Tile size in pixels.
    tile_scale : float or None
        Tile px per world unit; None: chosen from the first run that renders.
    min_run : int
        Shorter runs are dropped.
    """

    def __init__(self, geometry: Geometry, depth_model: DepthModel, tile: int,
                 tile_scale: float | None, min_run: int):
        self.geometry = geometry
        self.depth_model = depth_model
        self.tile = int(tile)
        self.tile_scale = tile_scale
        self.min_run = int(min_run)
        self.records: list = []   # one dict of arrays per finished run
        self.store = TileStore(tile)
        self.dropped_runs = 0
        self.dropped_sprites = 0
        self.dropped_fragments = 0
        self.dropped_merged = 0

    def _choose_tile_scale(self, radius, depth):
        self.tile_scale = fit_tile_scale(np.asarray(radius) * np.asarray(depth), self.tile)

    def progress(self, run: Run) -> None:
        """Render what the smoothing window has passed (call after each add)."""
        n = len(run)
        if n - LAG - run.rendered >= CHUNK and n >= self.min_run:
            self._render(run, n - LAG)

    def _render(self, run: Run, upto: int) -> None:
        depth = run.depth(self.depth_model)
        if self.tile_scale is None:
            self._choose_tile_scale(run.radius, depth)
        lo = run.rendered
        k = upto - lo
        crops = run.crops[:k]
        scales = self.tile_scale * depth[lo:upto]
        tiles = render_tile_batch(crops, run.origins[:k], run.centroid[lo:upto], scales,
                                  self.tile)
        run.tiles.append(self.store.add(tiles))
        del run.crops[:k]
        del run.origins[:k]
        run.rendered = upto

    def finish(self, run: Run) -> None:
        """The run has ended: render the rest and record it (or drop it if short)."""
        n = len(run)
        if n == 0:
            return
        if n < self.min_run:
            self.dropped_runs += 1
            self.dropped_sprites += n
            return
        if run.rendered < n:
            self._render(run, n)
        g = self.geometry
        depth = run.depth(self.depth_model)
        centroid = np.asarray(run.centroid, np.float64)
        X = (centroid[:, 0] - g.cx) * depth
        Y = -(centroid[:, 1] - g.cy) * depth
        if g.plane == "ground":
            motion = np.stack([X, g.focal * depth], axis=1)
        else:
            motion = np.stack([X, Y], axis=1)
        area = np.asarray(run.area, np.float64)
        bbox = np.asarray(run.bbox, np.int64).reshape(n, 4)
        record = dict(
            track=run.track,
            frame=np.asarray(run.frames, np.int64),
            centroid=centroid,
            bbox=bbox,
            area=area,
            depth=depth,
            bottom=np.asarray(run.bottom, np.float64),
            radius=np.asarray(run.radius, np.float64),
            motion=motion,
            tiles=np.concatenate(run.tiles),
            mattes=run.mattes,
        )
        run.tiles = []
        small, large = outliers(area, depth)
        if not (small.any() or large.any()):
            self.records.append(record)
            return
        self.dropped_fragments += int(small.sum())
        self.dropped_merged += int(large.sum())
        # Split the run at the dropped sprites: no transition may assume a
        # fragment's neighbours follow each other.
        keep = ~(small | large)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], keep.view(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a < self.min_run:
                self.dropped_runs += 1
                self.dropped_sprites += int(b - a)
                continue
            part = {k: (v[a:b] if isinstance(v, np.ndarray) else v) for k, v in record.items()}
            if record["mattes"] is not None:
                part["mattes"] = record["mattes"][a:b]
            self.records.append(part)


def outliers(area: np.ndarray, depth: np.ndarray):
    """Fragments and merges of one run: ``(small, large)`` bool arrays.

    Sizes are compared at the reference depth (``area * depth^2``), so a
    creature walking away is not a fragment; the run's median is its usual size.
    """
    n = len(area)
    none = np.zeros(n, bool)
    if n < MIN_FOR_OUTLIERS:
        return none, none
    size = area * depth * depth
    ratio = size / max(float(np.median(size)), 1e-9)
    # Shape alone is no test: a fish that turns to swim upwards changes its
    # box's aspect ratio four-fold (measured on the synthetic tank).
    return ratio < FRAGMENT, ratio > MERGED


def fit_tile_scale(world_radius, tile: int) -> float:
    """Tile px per world unit so the largest creature fits with a small margin.

    Uses the 98th percentile of the creatures' world radius (Chebyshev, from the
    centroid), plus 5 %, so one stray merged blob does not shrink every tile.
    """
    r = np.asarray(world_radius, np.float64)
    r = r[np.isfinite(r) & (r > 0)]
    if r.size == 0:
        return 1.0
    extent = 1.05 * float(np.percentile(r, 98))
    return (tile / 2.0 - 1.0) / max(extent, 1e-6)
