"""`vsprite inspect FILE.sprites`: summary, JSON, and a contact sheet."""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from vsprite.errors import VspriteError


def summarise(sprites) -> dict:
    """The numbers ``vsprite inspect`` shows, as a JSON-able dict."""
    meta = sprites.meta
    n = len(sprites)
    # Counted per distinct id, never by bincount: an array sized by the largest
    # run id read from the file would let one id of 2**31-1 reserve 16 GiB.
    run_lengths = np.unique(sprites.run, return_counts=True)[1] if n else np.zeros(0, np.int64)
    speed = np.hypot(sprites.velocity[:, 0], sprites.velocity[:, 1]) if n else np.zeros(0)
    frames_read = int(meta.get("frames_read", 0))
    with_sprites = int(meta.get("frames_with_sprites", 0))

    def stats(values):
        if values.size == 0:
            return None
        return {"min": round(float(values.min()), 4), "median": round(float(np.median(values)), 4),
                "max": round(float(values.max()), 4)}

    return {
        "kind": "sprites",
        "version": meta.get("version"),
        "sprites": n,
        "mirrored_sprites": int(sprites.mirrored.sum()) if n else 0,
        "runs": int(len(run_lengths)),
        "tracks": int(np.unique(sprites.track).size) if n else 0,
        "tile": sprites.tile_size,
        "tile_scale": meta.get("tile_scale"),
        "fps": meta.get("fps"),
        "frame_size": meta.get("frame_size"),
        "frames_read": frames_read,
        "frames_with_sprites": with_sprites,
        "frames_without_sprites": frames_read - with_sprites,
        "coverage": round(with_sprites / frames_read, 4) if frames_read else 0.0,
        "run_length": stats(run_lengths.astype(float)),
        "depth": stats(sprites.depth),
        "speed": stats(speed),
        "plane": meta.get("plane"),
        "depth_cue": meta.get("depth_cue"),
        "background": meta.get("background"),
        "threshold": meta.get("threshold"),
        "noise_level": meta.get("noise_level"),
        "shadows": meta.get("shadows"),
        "dropped_fragments": int(meta.get("dropped_fragments", 0) or 0),
        "dropped_merged": int(meta.get("dropped_merged", 0) or 0),
        "dropped_short": int(meta.get("dropped_sprites", 0) or 0),
        "ghost_blobs": int(meta.get("ghost_blobs", 0) or 0),
        "plate_repaired_px": int(meta.get("plate_repaired_px", 0) or 0),
        "plate_unresolved_px": int(meta.get("plate_unresolved_px", 0) or 0),
        "warnings": _warnings(sprites),
        "source": meta.get("source"),
        "producer": meta.get("producer"),
    }


def _warnings(sprites) -> list:
    from ._quality import quality_warnings

    return quality_warnings(sprites)


def _text(path, s: dict) -> str:
    def fmt(d, unit=""):
        return "-" if d is None else f"{d['min']:g} / {d['median']:g} / {d['max']:g}{unit}"

    w, h = (s["frame_size"] or [0, 0])
    lines = [
        f"{path}: sprites (format version {s['version']})",
        f"  sprites        {s['sprites']}" + (f" ({s['mirrored_sprites']} mirrored)"
                                              if s["mirrored_sprites"] else ""),
        f"  runs           {s['runs']} of {s['tracks']} track(s); run length min/median/max "
        f"{fmt(s['run_length'])}",
        f"  tiles          {s['tile']}x{s['tile']} px, {s['tile_scale']:.4g} tile px per world unit",
        f"  footage        {s['source']} ({w}x{h} @ {s['fps']:g} fps)",
        f"  frames         {s['frames_read']} read, {s['frames_with_sprites']} with sprites, "
        f"{s['frames_without_sprites']} without ({100 * s['coverage']:.1f}% coverage)",
        f"  depth          {fmt(s['depth'])} (relative; reference 1)",
        f"  speed          {fmt(s['speed'])} world units per frame",
        f"  plane          {s['plane']} (depth cue: {s['depth_cue']})",
        f"  background     {s['background']}, threshold {s['threshold']}, noise level "
        f"{s['noise_level']}" + (f", shadows {s['shadows']}" if s["shadows"] else ""),
        f"  dropped        {s['dropped_fragments']} fragment(s), {s['dropped_merged']} merged, "
        f"{s['dropped_short']} in short runs",
        f"  plate          {s['plate_repaired_px']} px rebuilt from uncovered frames, "
        f"{s['ghost_blobs']} ghost blob(s), {s['plate_unresolved_px']} px never uncovered",
    ]
    lines += [f"  warning        {w}" for w in s["warnings"]]
    return "\n".join(lines)


def sample_indices(sprites, count: int) -> np.ndarray:
    """Up to ``count`` sprites spread evenly over the file (originals first)."""
    original = np.flatnonzero(sprites.mirrored == 0)
    pool = original if original.size else np.arange(len(sprites))
    if pool.size <= count:
        return pool
    return pool[np.round(np.linspace(0, pool.size - 1, count)).astype(np.int64)]


def contact_sheet(sprites, count: int = 48, columns: int = 8, zoom: int | None = None):
    """A PIL image of sample tiles over a checkerboard, each with its velocity arrow.

    The arrow starts at the tile centre (the centroid) and points along the
    velocity (y up in the motion plane is up on the sheet); its length is the
    speed relative to the 95th percentile speed of the file. The label is
    ``frame/run``.
    """
    from PIL import Image, ImageDraw

    idx = sample_indices(sprites, count)
    T = sprites.tile_size
    zoom = zoom or max(1, 128 // T)
    cell = T * zoom
    label_h = 12
    rows = max(1, math.ceil(len(idx) / columns))
    sheet = Image.new("RGB", (columns * cell, rows * (cell + label_h)), (40, 40, 40))
    yy, xx = np.mgrid[0:cell, 0:cell]
    checker = np.where(((yy // 8) + (xx // 8)) % 2 == 0, 150, 110).astype(np.float32)[..., None]
    speed = np.hypot(sprites.velocity[:, 0], sprites.velocity[:, 1])
    ref = float(np.percentile(speed, 95)) if speed.size else 1.0
    ref = ref if ref > 0 else 1.0
    draw = ImageDraw.Draw(sheet)
    for n, i in enumerate(idx):
        r, c = divmod(n, columns)
        tile = sprites.tiles[i].astype(np.float32)
        if zoom > 1:
            tile = np.repeat(np.repeat(tile, zoom, axis=0), zoom, axis=1)
        a = tile[..., 3:] / 255.0
        rgb = tile[..., :3] + checker * (1.0 - a)  # premultiplied "over"
        x0, y0 = c * cell, r * (cell + label_h)
        sheet.paste(Image.fromarray(np.clip(rgb + 0.5, 0, 255).astype(np.uint8)), (x0, y0))
        vx, vy = sprites.velocity[i]
        length = min(1.0, float(np.hypot(vx, vy)) / ref) * 0.42 * cell
        ang = math.atan2(vy, vx)
        cx, cy = x0 + cell / 2, y0 + cell / 2
        ex, ey = cx + length * math.cos(ang), cy - length * math.sin(ang)
        draw.line([(cx, cy), (ex, ey)], fill=(255, 40, 40), width=2)
        if length > 4:
            for side in (-1, 1):
                back = ang + math.pi + side * 0.5
                draw.line([(ex, ey), (ex + 6 * math.cos(back), ey - 6 * math.sin(back))],
                          fill=(255, 40, 40), width=2)
        draw.ellipse([cx - 2, cy - 2, cx + 2, cy + 2], fill=(255, 255, 0))
        draw.text((x0 + 2, y0 + cell), f"{int(sprites.frame[i])}/{int(sprites.run[i])}",
                  fill=(220, 220, 220))
    return sheet


def write_sheet(sprites, path) -> None:
    from vsprite.io import atomic_output

    image = contact_sheet(sprites)
    with atomic_output(path) as tmp:
        image.save(tmp, format="PNG")


def describe(path, args) -> int:
    """Print a summary of a ``.sprites`` file (``--json``: one JSON object);
    ``--sheet PNG`` also writes a contact sheet."""
    from ._sprites_file import load_sprites

    if getattr(args, "plots", None):
        raise VspriteError(f"{path}: --plots is for bundles and video textures; "
                           f"use --sheet for a sprites file")
    sheet = getattr(args, "sheet", None)
    if sheet:
        from vsprite.io import check_output_path

        check_output_path(sheet)
    sprites = load_sprites(path)
    s = summarise(sprites)
    if sheet:
        write_sheet(sprites, sheet)
        s["sheet"] = str(sheet)
    if getattr(args, "json", False):
        print(json.dumps(s, sort_keys=True))
    else:
        print(_text(path, s))
        if sheet:
            print(f"  sheet          {sheet}")
    sys.stdout.flush()
    return 0
