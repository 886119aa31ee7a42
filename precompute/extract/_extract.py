"""``extract_sprites``: footage in, perspective-corrected sprites out.

Two passes over the footage, both streamed:

1. **Calibration** on an even subsample of frames (31 by default): the median
   background plate, the noise level of the frame-to-background distance and
   so the automatic threshold, and the creatures' typical size, which fixes the
   reference area (depth 1), the horizon for ``--plane ground`` and the tile
   scale. Videos decode only keyframes, or only the reference frames when
   keyframes are rare (see ``Footage.sample``), on FFmpeg frame threads; the
   medians and the calibration blobs run on two threads (compiled kernels that
   release the GIL).
   With the median plate, a second look at the same frames (``_plate``)
   tells creatures from ghosts (background the plate lacks, where a creature
   rested) and rebuilds the plate and its noise level from the frames in which
   each pixel is uncovered (a masked median).
2. **Extraction** of every frame: decoding runs ahead in a thread (FFmpeg frame
   threads, so it also fills the time this thread waits), this thread does the
   coarse threshold, crops, morphology, blobs, tracking, runs, tiles. With a
   static plate the threshold is at least NOISE_FACTOR x this frame's codec
   noise (``frame_noise``), cast shadows are left out (``_kernels._is_shadow``,
   Horprasert et al. 1999), and a foreground pixel needs a strong one within
   STRONG_REACH px (hysteresis that cuts off codec blocks next to a creature).
   Runs are split at fragments and merges (``_runs.outliers``).

Where the time goes at 1280x720 (2 cores): H.264 decoding is about two thirds
of the CPU time (the per-frame pass decodes every frame, the calibration about
half of them again when keyframes are rare); the compiled segmentation kernels
take about 3 ms per frame.

Memory holds the subsample, the plate, a few dozen cut-outs per live track and
the finished tiles (in slabs, see ``TileStore``); it does not grow with the
length of the clip otherwise.

Conventions (see ``engine/bundle/FORMAT.md``): world unit = one source pixel
at depth 1; depth is relative with the median depth of the kept sprites = 1;
``position = (X, Y, Z)`` with ``X = (u - cx) z``, ``Y = -(v - cy) z``, ``Z = z``,
``(u, v)`` the centroid in pixel-centre coordinates and ``(cx, cy)`` the image
centre ``((W - 1) / 2, (H - 1) / 2)``; ``scale = tile_scale * depth``.

Velocity, world units per frame:

* ``plane="image"`` (side view): ``d(X, Y)/dframe``, x right, y up.
* ``plane="ground"`` (a floor seen obliquely): ``d(X, F)/dframe`` with ``F =
  focal * Z`` the distance along the floor away from the camera, so "up" in the
  motion plane is "away from the camera". ``focal`` (px) comes from ``--fov``
  (horizontal field of view, default 60 degrees).
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from vsprite.errors import VspriteError

from ._background import load_background_image, median_plate, parse_background, sparse_luma
from ._runs import DepthModel, Geometry, Run, RunFinisher, fit_tile_scale
from ._segment import BLOCK, MIN_CELL_COUNT, find_blobs
from ._sprites_file import SpriteSet

PLANES = ("image", "ground")
DEPTH_CUES = ("area", "row", "fused")
SHADOWS = ("remove", "keep")
#: Cast shadows (see ``_kernels._is_shadow``): the brightness distortion range
#: of a shadow, and the chromaticity distortion it may have, as a multiple of
#: the pixel's noise level and as a share of the shaded colour.
SHADOW_BRIGHTNESS = (0.40, 0.97)
SHADOW_CD_NOISE = 3.0
SHADOW_CD_RELATIVE = 0.10
#: Up to this relative chromaticity distortion, a pixel that keeps the
#: background's texture (5x5 luma correlation >= SHADOW_TEXTURE_NCC where the
#: plate's luma varies by >= SHADOW_TEXTURE_STD levels) is shadow too.
SHADOW_CD_LOOSE = 0.30
SHADOW_TEXTURE_NCC = 0.5
SHADOW_TEXTURE_STD = 2.0
#: ... and so is one within this many px of a pixel that passes the tight test.
SHADOW_REACH = 4
#: Footage whose plate has less colour than this (99th percentile of max - min
#: channel) is grey: a darker grey pixel always lies on the plate's colour line,
#: so the colour test cannot tell a shadow from a dark creature; it is off.
GREY_CHROMA = 4.0
#: Hysteresis of the static-plate mask: foreground pixels must lie within
#: STRONG_REACH px of a pixel STRONG_FACTOR x farther than the threshold.
STRONG_FACTOR = 2.0
STRONG_REACH = 3
#: The per-frame codec noise level reads every _NOISE_STRIDE-th tested pixel.
_NOISE_STRIDE = 4
#: Automatic threshold: this many times the median frame-to-background distance
#: (the noise level), and never below THRESHOLD_FLOOR.
NOISE_FACTOR = 4.0
THRESHOLD_FLOOR = 8.0
_GAIN_STEP = 16
#: The per-frame threshold tests every _COARSE-th pixel of every _COARSE-th row;
#: candidate cells then get a full-resolution mask.
_COARSE = 2
#: Running median: background levels moved per frame towards the footage.
RUNNING_STEP = 0.5
#: Python's thread switch interval (s) during the per-frame pass.
_SWITCH_INTERVAL = 0.0005
#: Frames decoded ahead of the per-frame pass (16 measured no faster at 720p).
_PREFETCH = 4


@dataclass
class ExtractStats:
    """What happened, for the closing summary and the file's metadata."""

    frames_read: int = 0
    frames_with_sprites: int = 0
    sprites: int = 0
    runs: int = 0
    tracks: int = 0
    dropped_runs: int = 0
    merged_blobs: int = 0
    border_blobs: int = 0
    dropped_sprites: int = 0      # in runs shorter than --min-run
    dropped_fragments: int = 0    # far smaller than their run's usual sprite
    dropped_merged: int = 0       # far larger (creatures merged, or creature and clutter)
    ghost_blobs: int = 0          # calibration blobs that were background missing from the plate
    plate_repaired_px: int = 0
    plate_unresolved_px: int = 0
    calibration_seconds: float = 0.0  # timings stay out of the file (determinism)
    extraction_seconds: float = 0.0

    @property
    def frames_without_sprites(self) -> int:
        return self.frames_read - self.frames_with_sprites

    def summary(self, mirrored: int = 0) -> str:
        extra = f" (+{mirrored} mirrored)" if mirrored else ""
        def n(count, word):
            return f"{count} {word}{'' if count == 1 else 's'}"

        text = (f"kept {n(self.sprites, 'sprite')}{extra} in {n(self.runs, 'run')} of "
                f"{n(self.tracks, 'track')}; {self.frames_without_sprites} of "
                f"{n(self.frames_read, 'frame')} had no usable sprite")
        if self.dropped_fragments or self.dropped_merged:
            text += (f"; dropped {self.dropped_fragments} fragment(s) and "
                     f"{self.dropped_merged} merged sprite(s)")
        return text


def _progress(iterable, total, desc, enabled):
    from vsprite.io import progress as tqdm

    return tqdm(iterable, total=total, desc=desc, unit="frame", disable=None if enabled else True,
                leave=False, dynamic_ncols=True)


def extract_sprites(source, *, background="median", threshold: float | None = None,
                    objects: int = 1, min_area: float | None = None, tile: int = 64,
                    plane: str = "auto", depth_cue: str | None = None,
                    horizon: float | None = None, fov: float = 60.0, feather: float = 1.0,
                    mirror: bool = False, min_run: int = 4, samples: int = 31,
                    shadows: str = "remove", matte: str = "threshold",
                    start: int | None = None, end: int | None = None, fps: float | None = None,
                    progress: bool = False, return_mattes: bool = False,
                    producer: str | None = None, options: dict | None = None) -> SpriteSet:
    """Cut the moving creature(s) out of footage from a fixed camera.

    Parameters
    ----------
    source : path-like or Footage
        Video, GIF, image folder, or an opened :class:`~vsprite.precompute.footage.Footage`.
    background : str
        ``"median"`` (per-pixel median of a subsample, corrected for global
        lighting flicker), ``"running"`` (approximate running median for slow
        drift), an image path, or a key colour ``"#rrggbb"``.
    threshold : float, optional
        Colour distance (RGB, 0..255 per channel) above which a pixel is
        foreground, the same everywhere. Default, per pixel: ``NOISE_FACTOR`` x
        the local noise level (the median distance to the background over the
        calibration frames, smoothed over 5 px), and at least that factor of the
        global noise level and ``THRESHOLD_FLOOR``.
    objects : int
        Creatures tracked at once (the largest blobs per frame).
    min_area : float, optional
        Smallest component kept, px (default 0.05 % of the frame, at least 30).
    tile : int
        Tile size, px.
    plane : {"auto", "image", "ground"}
        Motion plane: a side view, or a floor seen obliquely. ``"auto"``
        (default) decides from the calibration sprites (:mod:`._plane`): a floor
        when their size grows with the row of their lowest point, or when the
        lowest points lie on one line (a floor seen from the side); the choice
        and its evidence are in the metadata (``plane_evidence``).
    depth_cue : {"area", "row", "fused"}, optional
        Default ``"area"`` for ``plane="image"``, ``"row"`` for ``"ground"``.
    horizon : float, optional
        Horizon row for the ``row`` cue; default fitted from the footage.
    fov : float
        Horizontal field of view, degrees (ground plane's forward axis).
    feather : float
        Gaussian sigma of the alpha edge, px.
    mirror : bool
        Add horizontally mirrored copies as extra runs (velocity x negated).
    min_run : int
        Runs shorter than this are dropped.
    samples : int
        Frames in the calibration subsample.
    shadows : {"remove", "keep"}
        ``"remove"`` (default): pixels that look like a cast shadow on the
        background (darker, same chromaticity; Horprasert et al. 1999) are left
        out of the matte, on colour footage with a static plate. ``"keep"``:
        every pixel far enough from the background is foreground.
    matte : {"threshold", "graphcut"}
        ``"graphcut"`` refines each blob's threshold mask with a min cut (colour
        models from the threshold matte, contrast-sensitive smoothness; needs
        PyMaxflow), static plates only; see :mod:`._graphcut`.
    start, end, fps
        Footage options (ignored when ``source`` is already opened).
    progress : bool
        Show progress bars (hidden when not on a terminal).
    return_mattes : bool
        Attach ``sprites.mattes``: per sprite ``(x0, y0, alpha uint8)`` in source
        pixels (for tests and diagnostics).

    Returns
    -------
    SpriteSet
        With ``sprites.stats`` (:class:`ExtractStats`) attached.

    Raises
    ------
    VspriteError
        Bad footage or options, or nothing usable found (the message suggests
        ``--threshold``).
    """
    from vsprite.precompute.footage import Footage, open_footage

    from scipy import ndimage

    from ._kernels import (foreground_coarse_shadow, foreground_running,
                           foreground_window_strict, frame_noise, lighting_gain,
                           median_distance)
    from ._plate import PlateRepair, is_ghost, rebuild_plate
    from ._track import Tracker

    if plane not in PLANES + ("auto",):
        raise VspriteError(f"--plane {plane}: use one of auto, {', '.join(PLANES)}")
    if depth_cue is not None and depth_cue not in DEPTH_CUES:
        raise VspriteError(f"--depth-cue {depth_cue}: use one of {', '.join(DEPTH_CUES)}")
    if objects < 1:
        raise VspriteError(f"--objects {objects}: must be at least 1")
    if not 8 <= tile <= 1024:
        raise VspriteError(f"--tile {tile}: must be between 8 and 1024")
    if threshold is not None and not threshold > 0:
        raise VspriteError(f"--threshold {threshold}: must be positive")
    if not 1.0 < fov < 179.0:
        raise VspriteError(f"--fov {fov}: must be between 1 and 179 degrees")
    if shadows not in SHADOWS:
        raise VspriteError(f"--shadows {shadows}: use one of {', '.join(SHADOWS)}")
    from ._graphcut import MATTES, refine_blob, require_maxflow

    if matte not in MATTES:
        raise VspriteError(f"--matte {matte}: use one of {', '.join(MATTES)}")
    if matte == "graphcut":
        require_maxflow()
    spec = parse_background(background)
    footage = source if isinstance(source, Footage) else open_footage(source, start, end, fps)
    W, H = footage.size
    path = footage.path
    if min_area is None:
        min_area = max(30.0, 0.0005 * W * H)

    # --- pass 1: calibration on a subsample --------------------------------------
    clock = time.perf_counter()
    _, stack = footage.sample(samples)
    n = len(stack)
    if n == 0:
        raise VspriteError(f"{path}: video has no frames")
    if spec.kind == "image":
        plate = load_background_image(spec, (W, H)).astype(np.float32)
    elif spec.kind == "key":
        plate = np.empty((H, W, 3), np.float32)
        plate[:] = np.array(spec.colour, np.float32)
    else:
        plate = median_plate(stack)
    plate_luma = np.ascontiguousarray(sparse_luma(plate, _GAIN_STEP))

    def gain_of(rgb):
        if not spec.gain_compensated:
            return 1.0
        return float(lighting_gain(rgb, plate_luma, _GAIN_STEP, 0.7, 1.4))

    gains = np.array([gain_of(f) for f in stack], np.float32)
    # The local noise level, at half resolution (it is smoothed anyway).
    half_map = np.empty(((H + 1) // 2, (W + 1) // 2), np.float32)
    bands = np.linspace(0, half_map.shape[0], 5).astype(int)
    with ThreadPoolExecutor(max_workers=2) as pool:  # the kernel releases the GIL
        list(pool.map(lambda k: median_distance(stack, plate, gains, 2, bands[k],
                                                bands[k + 1], half_map),
                      range(len(bands) - 1)))
    noise_map = np.repeat(np.repeat(half_map, 2, axis=0), 2, axis=1)[:H, :W].copy()
    del half_map
    static = spec.kind != "running"
    grey = float(np.percentile(np.ptp(plate[::4, ::4], axis=-1), 99)) < GREY_CHROMA
    remove_shadows = shadows == "remove" and static and not grey
    shadow_params = np.array([*SHADOW_BRIGHTNESS, SHADOW_CD_RELATIVE, SHADOW_CD_LOOSE,
                              SHADOW_TEXTURE_NCC, SHADOW_TEXTURE_STD, SHADOW_REACH]
                             if remove_shadows else [0.0] * 7, np.float32)
    high2 = np.float32(STRONG_FACTOR ** 2)
    off = _COARSE // 2

    def thresholds(noise_map):
        """Global noise level, threshold map, and the kernels' squared maps."""
        noise = float(np.median(noise_map))
        if threshold is not None:
            tau_map = np.full((H, W), np.float32(threshold))
        else:
            # Per pixel: NOISE_FACTOR x the local noise (grass in the wind, a
            # flickering screen), never below the same factor of the global level.
            local = ndimage.maximum_filter(ndimage.uniform_filter(noise_map, 5), 5)
            tau_map = NOISE_FACTOR * np.maximum(local, noise)
            np.maximum(tau_map, np.float32(THRESHOLD_FLOOR), out=tau_map)
        tau2 = np.ascontiguousarray(tau_map * tau_map, dtype=np.float32)
        # A shadow's chromaticity may differ from the plate's by the noise alone.
        cd = SHADOW_CD_NOISE * np.maximum(noise_map, np.float32(0.5 * noise))
        cd2 = np.ascontiguousarray(cd * cd, dtype=np.float32)
        return noise, float(np.median(tau_map)), tau2, cd2

    mask = np.zeros((H, W), np.uint8)
    counts = np.zeros(((H + BLOCK - 1) // BLOCK, (W + BLOCK - 1) // BLOCK), np.int32)
    coarse = dict(min_cell_count=max(1, round(MIN_CELL_COUNT * (BLOCK // _COARSE) ** 2
                                              / BLOCK ** 2)),
                  cell_samples=(BLOCK // _COARSE) ** 2)

    def window_full(x0, y0, x1, y1):
        return mask[y0:y1, x0:x1] != 0

    state = {}

    def set_plate(noise_map):
        """Thresholds for the current plate; the coarse test reads the plate and
        threshold at the tested pixels only."""
        noise, tau, tau2, cd2 = thresholds(noise_map)
        state.update(noise=noise, tau=tau, tau2=tau2, cd2=cd2,
                     plate_coarse=np.ascontiguousarray(plate[off::_COARSE, off::_COARSE]),
                     tau2_coarse=np.ascontiguousarray(tau2[off::_COARSE, off::_COARSE]),
                     cd2_coarse=np.ascontiguousarray(cd2[off::_COARSE, off::_COARSE]))

    def blobs_static(rgb, g, cell_counts, max_blobs=objects):
        g32 = np.float32(g)
        st = state
        tau2, cd2 = st["tau2"], st["cd2"]
        # This frame's codec noise floor (the automatic threshold only).
        floor = 0.0
        if threshold is None:
            floor = NOISE_FACTOR * frame_noise(rgb, st["plate_coarse"], g32, _COARSE,
                                               _NOISE_STRIDE)
        floor2 = np.float32(floor * floor)

        def window(x0, y0, x1, y1):
            out = np.empty((y1 - y0, x1 - x0), np.bool_)
            foreground_window_strict(rgb, plate, g32, tau2, floor2, cd2, shadow_params, high2,
                                     STRONG_REACH, x0, y0, x1, y1, out)
            return out

        foreground_coarse_shadow(rgb, st["plate_coarse"], g32, st["tau2_coarse"], floor2,
                                 st["cd2_coarse"], shadow_params, BLOCK, _COARSE, cell_counts)
        found = find_blobs(rgb, cell_counts, window, min_area, feather, plate, g,
                           max(st["tau"], floor), max_blobs=max_blobs, shadow=shadow_params,
                           cd2=cd2, **coarse)
        if matte == "graphcut":
            found = [refine_blob(b, rgb, plate, g, max(st["tau"], floor), feather,
                                 shadow_params, cd2, window) for b in found]
        return found

    def calibration_blobs(max_blobs):
        # The calibration frames two at a time: the kernels release the GIL.
        with ThreadPoolExecutor(max_workers=2) as pool:
            return list(pool.map(lambda k: blobs_static(stack[k], float(gains[k]),
                                                        np.zeros_like(counts), max_blobs),
                                 range(n)))

    set_plate(noise_map)
    repair = PlateRepair()
    if spec.kind == "median":
        # Second pass (see _plate): ghosts found, the plate rebuilt from the
        # frames where each pixel is uncovered, then the blobs found again.
        found = calibration_blobs(objects + 2)
        for k, blobs in enumerate(found):
            for b in blobs:
                b.ghost = is_ghost(stack[k], plate, float(gains[k]), b)
        repair = rebuild_plate(stack, plate, gains, found, noise_map)
        plate_luma = np.ascontiguousarray(sparse_luma(plate, _GAIN_STEP))
        set_plate(noise_map)
        if repair.ghost_blobs:
            found = calibration_blobs(objects)
        else:
            found = [[b for b in blobs if not b.ghost][:objects] for blobs in found]
    else:
        found = calibration_blobs(objects)
    noise, tau, tau2 = state["noise"], state["tau"], state["tau2"]
    cal = [(b.area, b.bottom, b.radius) for blobs in found for b in blobs if not b.border]
    cal_x = [b.centroid[0] for blobs in found for b in blobs if not b.border]
    del found, stack, noise_map
    cal = np.array(cal, np.float64).reshape(-1, 3)
    plane_evidence = f"--plane {plane}"
    if plane == "auto":
        from ._plane import choose_plane

        choice = choose_plane(cal[:, 0], cal[:, 1], H, centre_x=cal_x, width=W)
        plane, plane_evidence = choice.plane, choice.message()
        if choice.level_horizon and horizon is None:
            # A floor seen from the side: a level camera, horizon at the centre
            # row (kept above the creatures' feet).
            horizon = min((H - 1) / 2.0, float(np.median(cal[:, 1])) - 2.0)
    depth_cue = depth_cue or ("row" if plane == "ground" else "area")
    geometry = Geometry(W, H, plane=plane, focal=(W / 2.0) / math.tan(math.radians(fov) / 2))
    model = DepthModel(cue=depth_cue,
                       area_ref=float(np.median(cal[:, 0])) if len(cal) else 1.0)
    if depth_cue in ("row", "fused"):
        model.horizon, model.row_ref = _fit_horizon(cal, horizon, H, path)
    tile_scale = None
    if len(cal):
        tile_scale = fit_tile_scale(cal[:, 2] * model.raw(cal[:, 0], cal[:, 1]), tile)

    # --- pass 2: every frame -------------------------------------------------------
    calibration_seconds = time.perf_counter() - clock
    clock = time.perf_counter()
    finisher = RunFinisher(geometry, model, tile, tile_scale, min_run)

    def new_run(track_id):
        run = Run(track=track_id)
        return run.keep_mattes() if return_mattes else run

    tracker = Tracker(objects, on_run_end=finisher.finish, on_sprite=finisher.progress,
                      new_run=new_run)
    stats = ExtractStats()
    running = spec.kind == "running"
    live_plate = plate.copy() if running else plate
    step = np.float32(RUNNING_STEP)
    frames = footage.frames(prefetch=_PREFETCH)
    # The decoding thread needs the GIL for a moment between FFmpeg calls; with
    # the default 5 ms switch interval it can wait that long each time this
    # thread runs Python code, which starves the decoder.
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(min(switch_interval, _SWITCH_INTERVAL))
    try:
        for index, rgb in _progress(frames, footage.frame_count, "extracting", progress):
            if running:
                foreground_running(rgb, live_plate, tau2, step, BLOCK, mask, counts)
                blobs = find_blobs(rgb, counts, window_full, min_area, feather, live_plate, 1.0,
                                   tau, max_blobs=objects)
            else:
                blobs = blobs_static(rgb, gain_of(rgb), counts)
            tracker.update(index, blobs)
            stats.frames_read += 1
    finally:
        sys.setswitchinterval(switch_interval)
        close = getattr(frames, "close", None)
        if close is not None:
            close()
    tracker.close()
    stats.calibration_seconds = calibration_seconds
    stats.extraction_seconds = time.perf_counter() - clock
    stats.dropped_runs = finisher.dropped_runs
    stats.merged_blobs = tracker.merged_blobs
    stats.border_blobs = tracker.border_blobs
    stats.dropped_sprites = finisher.dropped_sprites
    stats.dropped_fragments = finisher.dropped_fragments
    stats.dropped_merged = finisher.dropped_merged
    stats.ghost_blobs = repair.ghost_blobs
    stats.plate_repaired_px = repair.repaired_px
    stats.plate_unresolved_px = repair.unresolved_px
    if not finisher.records:
        raise VspriteError(_nothing_found(path, stats, tau, noise, threshold, tracker))
    arrays, meta_extra, mattes = _assemble(finisher, geometry, tile, mirror, stats)
    meta = dict(
        fps=footage.fps, tile=int(tile), frame_size=[W, H], frames_read=stats.frames_read,
        frames_with_sprites=stats.frames_with_sprites, plane=plane, depth_cue=depth_cue,
        plane_evidence=plane_evidence,
        threshold=round(tau, 4), noise_level=round(noise, 4), background=spec.label,
        source=os.fspath(path), start=footage.start, end=footage.end,
        producer=producer or _producer(), options=options or {}, runs=stats.runs,
        tracks=stats.tracks, dropped_runs=stats.dropped_runs, merged_blobs=stats.merged_blobs,
        border_blobs=stats.border_blobs, dropped_sprites=stats.dropped_sprites,
        dropped_fragments=stats.dropped_fragments, dropped_merged=stats.dropped_merged,
        ghost_blobs=stats.ghost_blobs, plate_repaired_px=stats.plate_repaired_px,
        plate_unresolved_px=stats.plate_unresolved_px,
        shadows="remove" if remove_shadows else ("keep" if shadows == "keep" or not static
                                                 else "keep (grey footage)"),
        matte=matte if static else "threshold",
        min_area=float(min_area), feather=float(feather),
        mirror=bool(mirror), image_centre=[geometry.cx, geometry.cy],
        reference_depth="median depth of the kept sprites",
    )
    if depth_cue in ("row", "fused"):
        meta["horizon_row"] = round(float(model.horizon), 3)
    if plane == "ground":
        meta["focal_px"] = round(geometry.focal, 4)
        meta["velocity_axes"] = "x right, y away from the camera along the ground"
    else:
        meta["velocity_axes"] = "x right, y up"
    meta.update(meta_extra)
    arrays["background"] = np.clip(plate + 0.5, 0, 255).astype(np.uint8)
    sprites = SpriteSet(meta, arrays)
    sprites.stats = stats
    if return_mattes:
        sprites.mattes = mattes
    return sprites


def _fit_horizon(cal, horizon, H, path):
    """Horizon row and reference row for the ground-plane depth cue.

    Under a pinhole camera over a floor, an upright creature's image size is
    proportional to ``v_bottom - v_horizon``; a robust line through (bottom row,
    sqrt(area)) of the calibration blobs gives the horizon where it crosses 0.
    """
    from scipy.stats import theilslopes

    bottom = cal[:, 1]
    row_ref = float(np.median(bottom)) if len(cal) else H / 2.0
    if horizon is not None:
        if horizon >= row_ref:
            raise VspriteError(f"--horizon {horizon}: must lie above the creatures (the median "
                               f"lowest point is at row {row_ref:.0f})")
        return float(horizon), row_ref
    if len(cal) < 5 or np.ptp(bottom) < 4:
        raise VspriteError(f"{path}: too few sprites at different rows to fit the horizon "
                           f"for --plane ground; give --horizon ROW")
    slope, intercept, _, _ = theilslopes(np.sqrt(cal[:, 0]), bottom)
    if slope <= 0:
        raise VspriteError(f"{path}: sprites do not grow towards the bottom of the frame, so "
                           f"the footage does not look like a floor seen obliquely; use "
                           f"--plane image or give --horizon ROW")
    v_h = -intercept / slope
    # A horizon implausibly close above the creatures would make depth explode.
    v_h = min(v_h, float(bottom.min()) - 0.25 * (row_ref - bottom.min()) - 1.0)
    return float(v_h), row_ref


def _nothing_found(path, stats, tau, noise, threshold, tracker) -> str:
    base = f"{path}: no usable moving foreground in {stats.frames_read} frames"
    if tracker.border_blobs or tracker.merged_blobs:
        why = (f" (every moving region touched the image border or merged: "
               f"{tracker.border_blobs} border, {tracker.merged_blobs} merged)")
        return base + why + f"; if the camera moves or the threshold {tau:.1f} is too low, " \
                            f"try a higher --threshold"
    how = "automatic threshold" if threshold is None else "threshold"
    return (base + f" ({how} {tau:.1f}, noise level {noise:.1f}); if something does move, "
                   f"try a lower --threshold or a smaller --min-area")


def _assemble(finisher: RunFinisher, geometry: Geometry, tile: int, mirror: bool,
              stats: ExtractStats):
    """Order runs, renumber, normalise depth to median 1, stack tiles, add mirrors."""
    records = sorted(finisher.records, key=lambda r: (int(r["frame"][0]), r["track"]))
    lengths = np.array([len(r["frame"]) for r in records], np.int64)
    N = int(lengths.sum())
    cat = {k: np.concatenate([r[k] for r in records]) for k in
           ("frame", "centroid", "bbox", "area", "depth", "motion")}
    run = np.repeat(np.arange(len(records), dtype=np.int64), lengths)
    track_ids = sorted({r["track"] for r in records})
    track_map = {t: i for i, t in enumerate(track_ids)}
    track = np.repeat(np.array([track_map[r["track"]] for r in records], np.int64), lengths)
    # Reference depth: the median of all kept sprites. Rescaling depth by 1/c
    # rescales world units by 1/c too; tile_scale * c keeps every tile's scale.
    c = float(np.median(cat["depth"]))
    depth = cat["depth"] / c
    tile_scale = finisher.tile_scale * c
    cx, cy = geometry.cx, geometry.cy
    X = (cat["centroid"][:, 0] - cx) * depth
    Y = -(cat["centroid"][:, 1] - cy) * depth
    velocity = np.empty((N, 2))
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    from ._runs import smooth_velocity

    for i in range(len(records)):  # one call per run, vectorised inside
        a, b = offsets[i], offsets[i + 1]
        velocity[a:b] = smooth_velocity(cat["motion"][a:b] / c)
    total = 2 * N if mirror else N
    positions = np.concatenate([r["tiles"] for r in records])
    tiles = finisher.store.gather(positions, total)
    arrays = dict(
        frame=cat["frame"], run=run, track=track, centroid=cat["centroid"], bbox=cat["bbox"],
        area=cat["area"], depth=depth, scale=tile_scale * depth,
        position=np.stack([X, Y, depth], axis=1), velocity=velocity,
        mirrored=np.zeros(N, np.uint8),
    )
    mattes = [m for r in records for m in (r["mattes"] or [])]
    stats.sprites = N
    stats.runs = len(records)
    stats.tracks = len(track_ids)
    stats.frames_with_sprites = int(np.unique(cat["frame"]).size)
    if mirror:
        W = geometry.width
        tiles[N:] = tiles[:N, :, ::-1]
        bbox = arrays["bbox"]
        m = dict(
            frame=arrays["frame"], run=arrays["run"] + len(records),
            track=arrays["track"] + len(track_ids),
            centroid=np.stack([W - 1 - arrays["centroid"][:, 0], arrays["centroid"][:, 1]], 1),
            bbox=np.stack([W - bbox[:, 2], bbox[:, 1], W - bbox[:, 0], bbox[:, 3]], 1),
            area=arrays["area"], depth=arrays["depth"], scale=arrays["scale"],
            position=arrays["position"] * np.array([-1.0, 1.0, 1.0]),
            velocity=arrays["velocity"] * np.array([-1.0, 1.0]),
            mirrored=np.ones(N, np.uint8),
        )
        arrays = {k: np.concatenate([arrays[k], m[k]]) for k in arrays}
        if mattes:
            mattes = mattes + [None] * N
    arrays["tiles"] = tiles
    meta = dict(tile_scale=float(tile_scale), sprites=int(total), mirrored_sprites=N if mirror else 0)
    return arrays, meta, mattes


def _producer() -> str:
    try:
        from importlib.metadata import version

        return f"vsprite {version('video-sprites')} extract"
    except Exception:
        return "vsprite extract"
