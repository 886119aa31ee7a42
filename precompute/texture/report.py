"""`vsprite inspect NAME.vtx`: summarise a video texture; plot its distances and jumps.

``--json`` prints one object (``kind`` is ``"texture"``; ``frames``, ``edges``,
``jumps`` and the rest below). ``--plots DIR`` writes, drawn with Pillow:

``distance_matrix.png``
    The frame distance matrix ``D`` (recomputed from the stored frames; dark =
    alike), with every jump ``i -> j`` of the graph marked at row ``i``,
    column ``j`` (red) and the loop's jumps (blue).
``jumps.png``
    The frames on a line, each jump an arc (forward jumps above, backward below,
    darker = costlier), the loop's jumps in blue and the reversal points of
    symmetric playback as green bars (height = reversal probability).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: Largest clip whose distance matrix ``--plots`` recomputes (N x N float32).
MAX_PLOT_FRAMES = 4000


def summary(texture) -> dict:
    """The facts ``vsprite inspect`` prints, as plain JSON-ready values."""
    src = np.repeat(np.arange(texture.n_frames), np.diff(texture.edge_offsets))
    original = texture.edge_target == src + 1
    w, h = texture.size
    meta = texture.meta
    out = {
        "kind": "texture",
        "path": str(texture.path) if texture.path else None,
        "frames": texture.n_frames,
        "width": w,
        "height": h,
        "fps": texture.fps,
        "seconds": texture.n_frames / texture.fps,
        "edges": texture.n_edges,
        "original_edges": int(original.sum()),
        "jumps": int((~original).sum()),
        "mean_successors": float(texture.n_edges / texture.n_frames),
        "mode": texture.mode,
        "modes": list(texture.modes),
        "start": texture.start,
        "sigma": texture.sigma,
        "alpha": texture.alpha,
        "p": float(meta.get("p", 1.0)),
        "future_cost": bool(meta.get("future_cost", True)),
        "crossfade": texture.crossfade,
        "value_range": [float(texture.value.min()), float(texture.value.max())],
        "source": meta.get("source"),
        "frame_offset": int(meta.get("frame_offset", 0)),
        "producer": meta.get("producer"),
    }
    if texture.loop_frames is not None:
        out["loop_length"] = int(texture.loop_frames.shape[0])
        out["loop_jumps"] = _loop_jumps(texture).tolist()
        out["loop_cost"] = float(texture.loop_cost.sum())
    if texture.symmetry is not None:
        q = texture.symmetry
        points = np.flatnonzero(q > 0)
        points = points[(points > 0) & (points < texture.n_frames - 1)]
        out["symmetry_points"] = [int(i) for i in points]
        out["reversal_probability"] = [round(float(q[i]), 4) for i in points]
    if "stats" in meta:
        out["stats"] = meta["stats"]
    return out


def _text(info: dict, path) -> str:
    lines = [f"{path}: video texture"]
    src = info.get("source")
    where = f", from {src} frame {info['frame_offset']} on" if src else ""
    lines.append(f"  frames     {info['frames']} at {info['width']}x{info['height']}, "
                 f"{info['fps']:g} fps ({info['seconds']:.1f} s){where}")
    lines.append(f"  graph      {info['edges']} edges: {info['original_edges']} original "
                 f"successors, {info['jumps']} jumps ({info['mean_successors']:.2f} per frame)")
    lines.append(f"  playback   mode {info['mode']} (can play: {', '.join(info['modes'])}); "
                 f"starts at frame {info['start']}")
    if "loop_length" in info:
        jumps = ", ".join(f"{a}->{b}" for a, b in info["loop_jumps"])
        lines.append(f"  loop       {info['loop_length']} frames, jumps {jumps}, "
                     f"cost {info['loop_cost']:.4g}")
    if "symmetry_points" in info:
        pts = ", ".join(f"{i} ({q:.2f})" for i, q in zip(info["symmetry_points"],
                                                       info["reversal_probability"]))
        lines.append(f"  symmetry   {len(info['symmetry_points'])} reversal points"
                     + (f": {pts}" if pts else ""))
    lines.append(f"  costs      sigma {info['sigma']:.4g}, p {info['p']:g}, alpha "
                 f"{info['alpha']:g}, future cost {'on' if info['future_cost'] else 'off'}; "
                 f"values {info['value_range'][0]:.4g} .. {info['value_range'][1]:.4g}")
    lines.append(f"  crossfade  {info['crossfade']} frames" if info["crossfade"]
                 else "  crossfade  off (hard cuts)")
    if info.get("producer"):
        lines.append(f"  producer   {info['producer']}")
    return "\n".join(lines)


def describe(path, args) -> int:
    """Print a summary of the ``.vtx`` at ``path`` (``args.json``, ``args.plots``)."""
    from vsprite.errors import VspriteError
    from vsprite.texture import load_texture

    texture = load_texture(path)
    if getattr(args, "sheet", None):
        raise VspriteError(f"{path}: --sheet is for sprites and bundles; use --plots for a "
                           f"video texture")
    info = summary(texture)
    plots = getattr(args, "plots", None)
    written = write_plots(texture, plots) if plots else []
    if written:
        info["plots"] = [str(p) for p in written]
    if getattr(args, "json", False):
        print(json.dumps(info, sort_keys=True))
    else:
        print(_text(info, path))
        for p in written:
            print(f"  wrote      {p}")
    return 0


# -- plots --------------------------------------------------------------------------

def _jump_edges(texture):
    src = np.repeat(np.arange(texture.n_frames), np.diff(texture.edge_offsets))
    jump = texture.edge_target != src + 1
    return src[jump], texture.edge_target[jump].astype(np.int64), texture.edge_cost[jump]


def _loop_jumps(texture):
    if texture.loop_frames is None:
        return np.zeros((0, 2), dtype=np.int64)
    f = texture.loop_frames.astype(np.int64)
    nxt = np.roll(f, -1)
    cuts = np.flatnonzero(nxt != f + 1)
    return np.stack([f[cuts], nxt[cuts]], axis=1)


def distance_plot(texture, size: int = 512):
    """The distance matrix with the jumps marked, as a PIL image (module notes)."""
    from PIL import Image, ImageDraw

    from vsprite.precompute.costs import distance_matrix, frame_features

    n = texture.n_frames
    d = distance_matrix(frame_features(texture.frames), progress=False)
    top = float(np.percentile(d, 99)) or 1.0
    grey = (255 * np.clip(d / top, 0, 1)).astype(np.uint8)
    scale = max(1, size // n)
    side = n * scale
    image = Image.fromarray(grey).convert("RGB").resize((side, side), Image.NEAREST)
    margin = 24
    canvas = Image.new("RGB", (side + 2 * margin, side + 2 * margin), "white")
    canvas.paste(image, (margin, margin))
    draw = ImageDraw.Draw(canvas)
    r = max(1.5, scale * 0.45)

    def mark(i, j, colour):
        x = margin + (j + 0.5) * scale
        y = margin + (i + 0.5) * scale
        draw.ellipse([x - r, y - r, x + r, y + r], outline=colour, width=max(1, scale // 4))

    src, tgt, _ = _jump_edges(texture)
    for i, j in zip(src, tgt):
        mark(i, j, (230, 30, 30))
    for i, j in _loop_jumps(texture):
        mark(i, j, (30, 80, 230))
    draw.text((margin, 4), f"D[i, j], {n} frames (dark = alike); jumps i->j red, loop blue",
              fill=(0, 0, 0))
    draw.text((margin, side + margin + 6), "j ->", fill=(0, 0, 0))
    return canvas


def jumps_plot(texture, width: int = 900, height: int = 360):
    """Arc diagram of the jumps, the loop and the reversal points (module notes)."""
    from PIL import Image, ImageDraw

    n = texture.n_frames
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    margin = 30
    axis = height // 2
    span = width - 2 * margin

    def x_of(i):
        return margin + span * (i + 0.5) / n

    draw.line([(margin, axis), (width - margin, axis)], fill=(0, 0, 0), width=2)
    for k in range(0, n, max(1, n // 10)):
        draw.line([(x_of(k), axis - 4), (x_of(k), axis + 4)], fill=(0, 0, 0))
        draw.text((x_of(k) - 6, axis + 6), str(k), fill=(0, 0, 0))
    # Half-ellipses whose height is scaled so the longest possible jump fits.
    squash = (axis - 26) / (span / 2)

    def arc(a, b, above, colour, width=1):
        xa, xb = x_of(a), x_of(b)
        r = abs(xb - xa) / 2
        box = [min(xa, xb), axis - r * squash, max(xa, xb), axis + r * squash]
        draw.arc(box, 180 if above else 0, 360 if above else 180, fill=colour, width=width)

    src, tgt, cost = _jump_edges(texture)
    top = float(cost.max()) if cost.size else 1.0
    for e in np.argsort(-cost):  # cheapest drawn last, on top
        shade = int(200 - 170 * (cost[e] / top if top > 0 else 0))
        # Forward jumps arc above the axis, backward ones below.
        arc(src[e], tgt[e], tgt[e] > src[e], (255, shade, shade))
    for a, b in _loop_jumps(texture):
        arc(a, b, b > a, (30, 80, 230), width=3)
    if texture.symmetry is not None:
        q = texture.symmetry
        for i in np.flatnonzero(q > 0):
            if 0 < i < n - 1:
                x = x_of(i)
                draw.rectangle([x - 2, axis - 4 - 60 * q[i], x + 2, axis - 4],
                               fill=(30, 160, 60))
    draw.text((margin, 6), f"{n} frames: jumps forward (above) and backward (below), darker = "
                           f"costlier; loop jumps blue; reversal points green", fill=(0, 0, 0))
    return image


def write_plots(texture, folder) -> list[Path]:
    """Write the PNG plots into ``folder`` (created if needed); return their paths."""
    from vsprite.errors import VspriteError
    from vsprite.io import atomic_output

    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise VspriteError(f"{folder}: --plots needs a folder, and a file of that name exists")
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    plots = [("jumps.png", jumps_plot)]
    if texture.n_frames <= MAX_PLOT_FRAMES:
        plots.insert(0, ("distance_matrix.png", distance_plot))
    for name, make in plots:
        path = folder / name
        with atomic_output(path) as tmp:
            make(texture).save(tmp, format="PNG")
        written.append(path)
    return written
