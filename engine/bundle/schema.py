"""Schemas of the engine's file kinds: sprite bundles and video textures.

``FORMAT.md`` beside this module documents the same fields for readers in other
languages; keep the two in step.
"""

from __future__ import annotations

import numpy as np

from ._container import ArraySpec, Schema
from .meta import Field, choice, integer, number

# ---------------------------------------------------------------- metadata fields
# Ranges are generous for any real footage and build, and tight enough that no
# derived quantity (1 / fps, tile / tile_scale, F / sigma, ...) can be zero,
# infinite or NaN at run time.

#: Largest magnitude of a stored cost or value: sums of a few stay finite in float32.
MAX_COST = 1e30
#: Largest magnitude of a stored position, velocity, depth or scale (world units).
MAX_COORDINATE = 1e6
#: Largest picture side the renderer uploads (GL implementations allow at least 16384).
MAX_PICTURE_SIDE = 16384
#: Largest frame side in ``frame_size``.
MAX_FRAME_SIDE = 1 << 20

FPS = number(1e-3, 1000.0, required=True, doc="frame rate of the footage (steps per second)")
#: Largest tile side: what `vsprite extract --tile` allows. A contact sheet or a
#: texture page is sized by it.
MAX_TILE = 1024

TILE = integer(1, MAX_TILE, required=True, doc="tile size T in pixels")
TILE_SCALE = number(1e-3, 1e3, required=True, doc="tile pixels per world unit")
ALPHA = number(0.0, 1.0, required=True, low_open=True, high_open=True,
               doc="discount of the future cost")
SIGMA = number(1e-30, MAX_COST, required=True, doc="temperature, in cost units")
POWER = number(0.0, 1e3, low_open=True, doc="cost power p")
PLANE = choice("image", "ground", doc="motion plane")
#: A file's free-form options and statistics: only the keys some reader uses are typed.
OPTIONS = Field("object", fields={
    "weights": Field("object", values=number(0.0, 1e6)),
    "seed": integer(0, 2 ** 63 - 1),
})
STATS = Field("object", fields={
    "sprites_in": integer(0, 2 ** 31 - 1),
    "rollout_heading_error_deg": Field("list", nullable=True, items=number(-1e6, 1e6)),
    "residual_direction_max": Field("number", nullable=True),
})

#: The footage's floor camera (``vsprite build`` on ground-plane footage): framing
#: and the tank divide by ``focal_px`` and multiply by ``height``.
CAMERA = Field("object", nullable=True, fields={
    "focal_px": number(1e-3, 1e7, required=True),
    "horizon_row": number(-1e7, 1e7, required=True),
    "height": number(1e-6, 1e7, required=True),
    "centre": Field("list", low=2, high=2, items=number(-1e7, 1e7)),
    "tilt_deg": number(-360.0, 360.0),
})

BUNDLE_META = {
    "fps": FPS,
    "tile": TILE,
    "tile_scale": TILE_SCALE,
    "alpha": ALPHA,
    "sigma": SIGMA,
    "p": POWER,
    "delta": number(0.0, MAX_COST),
    "still_speed": number(0.0, MAX_COORDINATE),
    "blend_frames": integer(0, 1000, required=True, doc="steps of the blend-in tables"),
    "plane": PLANE,
    "frame_size": Field("list", low=2, high=2, nullable=True, items=integer(1, MAX_FRAME_SIDE),
                        doc="[W, H] of the footage"),
    "camera": CAMERA,
    "options": OPTIONS,
    "stats": STATS,
}


def check_tile(meta, arrays, dims):
    """``meta.tile`` is the tiles' size T (the renderer and the report use either)."""
    t = dims.get("T")
    if t is not None and "tile" in meta and int(meta["tile"]) != t:
        return f"metadata tile = {meta['tile']} but the tiles are {t} px"
    return None


def _check_tile_bounds(meta, arrays, dims):
    bounds = arrays.get("tile_bounds")
    t = dims.get("T")
    if bounds is None or t is None or bounds.size == 0:
        return None
    inverted = (bounds[:, 2] < bounds[:, 0]).any() or (bounds[:, 3] < bounds[:, 1]).any()
    if int(bounds.max()) > t or inverted:
        return f"array 'tile_bounds' holds a box outside the {t} px tile or with x1 < x0"
    return None


def _check_csr(meta, arrays, dims):
    """Edges are stored as CSR: ``edge_offsets[i]:edge_offsets[i+1]`` are sprite i's."""
    offsets = arrays.get("edge_offsets")
    if offsets is None:
        return None
    n = dims.get("N")
    if n is not None and offsets.shape[0] != n + 1:
        return f"array 'edge_offsets' has {offsets.shape[0]} entries, expected N+1 = {n + 1}"
    e = dims.get("E")
    if offsets[0] != 0 or (e is not None and offsets[-1] != e):
        return f"array 'edge_offsets' must start at 0 and end at the edge count {e}"
    steps = np.diff(offsets)
    if (steps < 0).any():
        return "array 'edge_offsets' is not non-decreasing"
    if (steps == 0).any():
        i = int(np.argmax(steps == 0))
        return f"sprite {i} has no successor (a walk would dead-end there)"
    return None


def _check_levels(meta, arrays, dims):
    blend = meta.get("blend_frames")
    levels = dims.get("L")
    if levels is not None and blend is not None and levels != int(blend) + 1:
        return (f"value_direction has {levels} blend levels, expected blend_frames+1 = "
                f"{int(blend) + 1}")
    directions = arrays.get("directions")
    if directions is not None and directions.size:
        if (np.diff(directions) <= 0).any() or directions[0] < 0 or directions[-1] >= 2 * np.pi:
            return "array 'directions' must be increasing angles in [0, 2*pi)"
    alpha = meta.get("alpha")
    if alpha is not None and not (0.0 < float(alpha) < 1.0):
        return f"discount alpha = {alpha} is outside (0, 1)"
    return None


def _check_individual(meta, arrays, dims):
    """Individual ids are -1 (unknown) or at most N - 1 (no more creatures than
    sprites); a reader may index per-individual tables by them."""
    ind = arrays.get("individual")
    if ind is None or ind.size == 0:
        return None
    lo, hi = int(ind.min()), int(ind.max())
    n = dims.get("N", ind.shape[0])
    if lo < -1 or hi >= n:
        return (f"array 'individual' holds id {lo if lo < -1 else hi}, outside -1..{n - 1} "
                f"(-1 = unknown)")
    return None


_EDGES = {
    "edge_offsets": ArraySpec("<i8", ("N1",), nonnegative=True,
                              doc="CSR row offsets: out-edges of sprite i are "
                                  "edge_offsets[i]:edge_offsets[i+1]"),
    "edge_target": ArraySpec("<i4", ("E",), index_of="N", doc="successor sprite of each edge"),
    "edge_cost": ArraySpec("<f4", ("E",), finite=True, nonnegative=True, bound=MAX_COST,
                           doc="transition cost C[i->j]**p of each edge"),
}

BUNDLE_SCHEMA = Schema(
    kind="bundle",
    required_meta=("fps", "tile", "alpha", "sigma", "blend_frames", "tile_scale"),
    meta=BUNDLE_META,
    arrays={
        "tiles": ArraySpec("|u1", ("N", "T", "T", 4),
                           doc="premultiplied RGBA tiles, perspective-corrected"),
        "tile_bounds": ArraySpec("<u2", ("N", 4),
                                 doc="opaque bounds of each tile: x0, y0, x1, y1 (exclusive)"),
        "velocity": ArraySpec("<f4", ("N", 2), finite=True, bound=MAX_COORDINATE,
                              doc="world units per frame in the motion plane (x right, y up)"),
        "depth": ArraySpec("<f4", ("N",), finite=True, bound=MAX_COORDINATE,
                           doc="relative depth in the footage"),
        "scale": ArraySpec("<f4", ("N",), finite=True, bound=MAX_COORDINATE,
                           doc="tile px per source px applied"),
        "run": ArraySpec("<i4", ("N",), nonnegative=True, doc="run id in the footage"),
        "frame": ArraySpec("<i4", ("N",), nonnegative=True, doc="source frame index"),
        "mirrored": ArraySpec("|u1", ("N",), doc="1 if the tile is a mirrored copy"),
        "source_index": ArraySpec("<i4", ("N",), nonnegative=True,
                                  doc="index of the sprite in the .sprites file"),
        **_EDGES,
        "directions": ArraySpec("<f4", ("D",), finite=True,
                                doc="compass angles in radians, 0 = +x (east), counter-clockwise"),
        "direction_cost": ArraySpec("<f4", ("D", "N"), finite=True, nonnegative=True,
                                    bound=MAX_COST,
                                    doc="delta * |angle(v_j) - theta| per direction and sprite"),
        "value_direction": ArraySpec("<f4", ("D", "L", "N"), finite=True, nonnegative=True,
                                     bound=MAX_COST, doc="V^n_theta[j] = min_k F^n_theta[j->k], "
                                                         "n = 0..blend_frames"),
        "value_free": ArraySpec("<f4", ("N",), finite=True, nonnegative=True, bound=MAX_COST,
                                doc="free-play value V[j] = min_k F[j->k]"),
        "background": ArraySpec("|u1", ("H", "W", 3), required=False,
                                doc="background plate of the footage, RGB"),
        "individual": ArraySpec("<i4", ("N",), required=False,
                                doc="the individual (creature) each sprite shows, "
                                    "0..N-1; -1 unknown"),
    },
    dims={"N": (1, 2 ** 31 - 2), "D": (1, 360), "T": (1, MAX_TILE),
          "H": (1, MAX_PICTURE_SIDE), "W": (1, MAX_PICTURE_SIDE)},
    checks=(_check_csr, _check_levels, check_tile, _check_tile_bounds, _check_individual),
)

#: Playback modes of a video texture (``meta["mode"]``, the default of the engine's player).
TEXTURE_MODES = ("random", "loop", "symmetric", "hybrid")


def _number(meta, key):
    """``meta[key]`` as a float, None if absent; raises ValueError if not a number."""
    value = meta.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"metadata {key} = {value!r} is not a number")
    return float(value)


def _check_texture(meta, arrays, dims):
    try:
        return _check_texture_values(meta, arrays, dims)
    except ValueError as exc:
        return str(exc)


def _check_texture_values(meta, arrays, dims):
    n = dims.get("N")
    if n is not None and n < 2:
        return f"a video texture needs at least 2 frames, this one has {n}"
    sigma = _number(meta, "sigma")
    if sigma is not None and not sigma > 0.0:
        return f"sigma = {sigma} must be > 0"
    alpha = _number(meta, "alpha")
    if alpha is not None and not (0.0 < alpha < 1.0):
        return f"discount alpha = {alpha} is outside (0, 1)"
    fps = _number(meta, "fps")
    if fps is not None and not fps > 0.0:
        return f"frame rate fps = {fps} must be > 0"
    mode = meta.get("mode", "random")
    if mode not in TEXTURE_MODES:
        return f"unknown playback mode {mode!r} (expected one of {', '.join(TEXTURE_MODES)})"
    if mode == "loop" and "loop_frames" not in arrays:
        return "mode 'loop' needs the array 'loop_frames'"
    if mode in ("symmetric", "hybrid") and "symmetry" not in arrays:
        return f"mode {mode!r} needs the array 'symmetry'"
    symmetry = arrays.get("symmetry")
    if symmetry is not None and symmetry.size and symmetry.max() > 1.0:
        return "array 'symmetry' holds probabilities above 1"
    loop = arrays.get("loop_frames")
    if loop is not None and loop.shape[0] < 2:
        return "array 'loop_frames' must hold at least 2 frames"
    if ("loop_cost" in arrays) != (loop is not None):
        return "arrays 'loop_frames' and 'loop_cost' go together"
    start = _number(meta, "start")
    if start is not None and n is not None and not (0 <= start < n and start == int(start)):
        return f"start frame {meta['start']} is outside 0..{n - 1}"
    for key in ("crossfade", "reversal_increment", "fade_cost"):
        value = _number(meta, key)
        if value is not None and not value >= 0.0:
            return f"metadata {key} = {value} must be >= 0"
    return None


TEXTURE_META = {
    "fps": FPS,
    "alpha": ALPHA,
    "sigma": SIGMA,
    "p": POWER,
    "mode": Field("string", doc="default playback mode (its value: _check_texture)"),
    "start": integer(0, 2 ** 31 - 1, doc="first frame of random play"),
    "future_cost": Field("bool"),
    "crossfade": integer(0, 10_000, doc="frames blended after a weak jump"),
    "fade_cost": number(0.0, MAX_COST),
    "reversal_increment": number(0.0, 1.0),
    "frame_offset": integer(0, 2 ** 31 - 1),
    "options": Field("object"),
    "stats": Field("object"),
}


TEXTURE_SCHEMA = Schema(
    kind="texture",
    required_meta=("fps", "alpha", "sigma"),
    meta=TEXTURE_META,
    arrays={
        "frames": ArraySpec("|u1", ("N", "H", "W", 3), doc="RGB frames of the clip"),
        **_EDGES,
        "value": ArraySpec("<f4", ("N",), finite=True, nonnegative=True, bound=MAX_COST,
                           doc="future cost V[j] = min_k F[j->k] (zeros: no future cost)"),
        "symmetry": ArraySpec("<f4", ("N",), required=False, finite=True, nonnegative=True,
                              doc="largest reversal probability at each frame (0 = never "
                                  "reverse; 1 at the first and last frame)"),
        "loop_frames": ArraySpec("<i4", ("M",), required=False, index_of="N",
                                 doc="one cycle of the scheduled video loop, as frame indices"),
        "loop_cost": ArraySpec("<f4", ("M",), required=False, finite=True, nonnegative=True,
                               bound=MAX_COST,
                               doc="cost of the step out of each loop frame (0 = its "
                                   "original successor)"),
    },
    dims={"N": (2, 2 ** 31 - 2), "H": (1, MAX_PICTURE_SIDE), "W": (1, MAX_PICTURE_SIDE)},
    checks=(_check_csr, _check_texture),
)
