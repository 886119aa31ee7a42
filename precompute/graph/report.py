"""`vsprite inspect NAME.vsb`: summarise a sprite bundle; PNG diagnostics with --plots.

Plots are drawn with Pillow and numpy (no matplotlib):

- ``costs.png``: left, the sprite distance matrix of an evenly spaced sample (at
  most 400 sprites); right, every kept edge binned into a 400 x 400 grid over all
  sprites (cell = cheapest edge, black = none). Dark is cheap.
- ``coverage.png``: every sprite's velocity as a dot (x right, y up) and, per
  compass direction, a wedge whose length is the number of sprites moving within
  half a sector of it.
- ``rollouts.png``: for each direction, a greedy rollout (after the blend-in)
  from the same start sprites, integrated into a track on the motion plane.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

COMPASS = ("E", "ENE", "NE", "NNE", "N", "NNW", "NW", "WNW",
           "W", "WSW", "SW", "SSW", "S", "SSE", "SE", "ESE")
_SAMPLE = 400
_ROLLOUT_STEPS = 150


def direction_name(theta: float) -> str:
    """Compass name of an angle (radians CCW from east) if it is a 16-point one."""
    k = theta / (2 * np.pi) * 16
    if abs(k - round(k)) < 1e-3:
        return COMPASS[int(round(k)) % 16]
    return f"{np.degrees(theta):.0f}deg"


def summary(bundle) -> dict:
    """The facts ``vsprite inspect`` prints, as a JSON-ready dict."""
    from vsprite.precompute.graph._build import velocity_coverage

    meta = bundle.meta
    stats = meta.get("stats", {})
    directions = np.asarray(bundle.directions, dtype=np.float64)
    speed = np.hypot(bundle.velocity[:, 0], bundle.velocity[:, 1])
    still = float(meta.get("still_speed", 0.25 * float(np.median(speed)) if speed.size else 0))
    coverage = velocity_coverage(bundle.velocity, directions, still)
    n, e = bundle.n_sprites, bundle.n_edges
    sprites_in = stats.get("sprites_in")
    same_run = np.count_nonzero(bundle.run[1:] == bundle.run[:-1])
    return {
        "kind": "bundle",
        "path": str(bundle.path) if bundle.path else None,
        "version": meta.get("version"),
        "sprites": n,
        "sprites_in": sprites_in,
        "scc_fraction": (n / sprites_in) if sprites_in else None,
        "edges": e,
        "jump_edges": int(e - same_run),
        "mean_successors": e / max(n, 1),
        "max_successors": int(np.diff(bundle.edge_offsets).max()) if n else 0,
        "directions": int(directions.shape[0]),
        "direction_degrees": [round(float(np.degrees(t)), 3) for t in directions],
        "blend_frames": bundle.blend_frames,
        "coverage": {direction_name(t): int(c) for t, c in zip(directions, coverage)},
        "still_speed": still,
        "tile": bundle.tile_size,
        "fps": bundle.fps,
        "tile_scale": bundle.tile_scale,
        "alpha": bundle.alpha,
        "sigma": bundle.sigma,
        "p": meta.get("p"),
        "plane": meta.get("plane"),
        "background": bundle.background is not None,
        "rollout_heading_error_deg": stats.get("rollout_heading_error_deg"),
        "residual": stats.get("residual_direction_max"),
        "source": meta.get("source"),
        "producer": meta.get("producer"),
        **held_goals_summary(bundle),
        **identity_summary(bundle),
    }


def held_goals_summary(bundle) -> dict:
    """The goal headings of ``inspect --quality`` that the footage holds (within
    5 degrees for long enough to be steered there: ``vsprite.sim.footage_coverage``)."""
    from vsprite.sim import QUALITY_GOALS_DEG, footage_coverage

    _, held = footage_coverage(bundle)
    return {"held_goals_deg": [g for g, h in zip(QUALITY_GOALS_DEG, held) if h],
            "unheld_goals_deg": [g for g, h in zip(QUALITY_GOALS_DEG, held) if not h]}


def identity_summary(bundle) -> dict:
    """Individuals the bundle records and how many can stand alone as characters
    (``World(identity="character")``, ``vsprite.sim._identity``)."""
    from vsprite.sim import identity_graph

    if getattr(bundle, "individual", None) is None:
        return {"individuals": None, "stand_alone_individuals": None}
    graph = identity_graph(bundle, "free")
    return {"individuals": graph.individuals, "stand_alone_individuals": graph.stand_alone}


def describe(path, args) -> int:
    """Print a bundle summary (text or ``--json``); write ``--plots`` / ``--sheet``."""
    from vsprite.bundle import load_bundle

    bundle = load_bundle(path)
    info = summary(bundle)
    written = []
    if getattr(args, "plots", None):
        written += write_plots(bundle, args.plots)
    if getattr(args, "sheet", None):
        written.append(str(write_sheet(bundle, args.sheet)))
    if getattr(args, "json", False):
        if written:
            info["written"] = written
        print(json.dumps(info, indent=1))
        return 0
    lines = [f"{path}: sprite bundle (format version {info['version']})"]
    kept = (f" ({100 * info['scc_fraction']:.0f}% of {info['sprites_in']} in the largest "
            f"strongly connected component)" if info["scc_fraction"] is not None else "")
    lines.append(f"  sprites      {info['sprites']}{kept}")
    lines.append(f"  edges        {info['edges']} ({info['mean_successors']:.1f} successors "
                 f"per sprite, at most {info['max_successors']}; {info['jump_edges']} jumps)")
    lines.append(f"  tile         {info['tile']} px, {info['tile_scale']:g} px per world unit; "
                 f"{info['fps']:g} fps; plane {info['plane']}")
    lines.append(f"  tables       {info['directions']} directions, blend frames "
                 f"{info['blend_frames']}, alpha {info['alpha']:g}, sigma {info['sigma']:.4g}, "
                 f"p {info['p']}")
    half = 180.0 / max(info["directions"], 1)
    cov = ", ".join(f"{k} {v}" for k, v in info["coverage"].items())
    lines.append(f"  coverage     sprites moving within +-{half:g} deg: {cov}")
    if info["rollout_heading_error_deg"]:
        errs = ", ".join(f"{k} {v:.0f}" for k, v in
                         zip(info["coverage"], info["rollout_heading_error_deg"]))
        lines.append(f"  steering     mean heading error of greedy rollouts (deg): {errs}")
    held, unheld = info["held_goals_deg"], info["unheld_goals_deg"]
    line = f"  headings     the footage holds {len(held)} of {len(held) + len(unheld)} goal headings"
    if unheld:
        line += (f"; not {', '.join(f'{g:g}' for g in unheld)} deg (steered there, the creature "
                 f"alternates the nearest held ones)")
    lines.append(line)
    if info["individuals"] is None:
        lines.append("  identity     no individuals recorded (one creature)")
    else:
        lines.append(f"  identity     {info['individuals']} individual"
                     f"{'' if info['individuals'] == 1 else 's'}, "
                     f"{info['stand_alone_individuals']} can stand alone as characters "
                     f"(play --identity character)")
    if info["background"]:
        lines.append(f"  background   {bundle.background.shape[1]}x{bundle.background.shape[0]}")
    lines.append(f"  source       {info['source']}")
    lines.append(f"  producer     {info['producer']}")
    for name in written:
        lines.append(f"  wrote        {name}")
    print("\n".join(lines))
    return 0


# --------------------------------------------------------------------------- plots

def write_plots(bundle, folder) -> list[str]:
    """Write ``costs.png``, ``coverage.png`` and ``rollouts.png`` into ``folder``."""
    from vsprite.errors import VspriteError

    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise VspriteError(f"{folder}: --plots needs a folder, and a file of that name exists")
    if not folder.parent.is_dir():
        raise VspriteError(f"{folder}: cannot write plots, folder {folder.parent} does not exist")
    folder.mkdir(exist_ok=True)
    out = []
    for name, image in (("costs.png", plot_costs(bundle)),
                        ("coverage.png", plot_coverage(bundle)),
                        ("rollouts.png", plot_rollouts(bundle))):
        out.append(str(_save_png(image, folder / name)))
    return out


def _save_png(array, path) -> Path:
    from PIL import Image

    from vsprite.io import atomic_output

    with atomic_output(path) as tmp:
        Image.fromarray(np.ascontiguousarray(array)).save(tmp, format="PNG")
    return Path(path)


def _font(size=14):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: fixed-size bitmap font
        return ImageFont.load_default()


_LUT_ANCHORS = np.array([[13, 8, 135], [84, 2, 163], [139, 10, 165], [185, 50, 137],
                         [219, 92, 104], [244, 136, 73], [254, 188, 43], [240, 249, 33]],
                        dtype=np.float64)


def colour_map(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Map values to RGB (a plasma-like ramp: dark blue = low, yellow = high)."""
    t = np.clip((np.asarray(values, dtype=np.float64) - lo) / max(hi - lo, 1e-12), 0, 1)
    x = t * (len(_LUT_ANCHORS) - 1)
    i = np.minimum(x.astype(int), len(_LUT_ANCHORS) - 2)
    f = (x - i)[..., None]
    return np.round(_LUT_ANCHORS[i] * (1 - f) + _LUT_ANCHORS[i + 1] * f).astype(np.uint8)


def _panel(title, body: np.ndarray, pad=28):
    """Put a title above an RGB image."""
    from PIL import Image, ImageDraw

    h, w = body.shape[:2]
    canvas = Image.new("RGB", (w, h + pad), (255, 255, 255))
    canvas.paste(Image.fromarray(body), (0, pad))
    ImageDraw.Draw(canvas).text((4, 6), title, fill=(0, 0, 0), font=_font(14))
    return np.asarray(canvas)


def plot_costs(bundle, size: int = _SAMPLE) -> np.ndarray:
    """Heat maps: sampled sprite distances, and all kept edges binned (see module)."""
    from PIL import Image

    from vsprite.precompute.costs import CostWeights, distance_matrix, sprite_features

    n = bundle.n_sprites
    sample = np.unique(np.linspace(0, n - 1, min(n, size)).round().astype(np.int64))
    weights = bundle.meta.get("options", {}).get("weights", {})
    try:
        w = CostWeights(**{k: float(v) for k, v in weights.items()})
    except (TypeError, ValueError):
        w = CostWeights()
    area = bundle.tiles[sample, ..., 3].reshape(sample.size, -1).sum(axis=1) / 255.0
    feats = sprite_features(bundle.tiles[sample], bundle.velocity[sample], area, w)
    dist = distance_matrix(feats, progress=False)
    hi = float(np.quantile(dist, 0.95)) if dist.size else 1.0
    left = colour_map(dist, 0.0, hi)

    # Every edge, binned: the cheapest edge cost in each cell.
    bins = min(n, size)
    src = np.repeat(np.arange(n), np.diff(bundle.edge_offsets))
    cell = (src * bins // n) * bins + (bundle.edge_target.astype(np.int64) * bins // n)
    grid = np.full(bins * bins, np.inf)
    np.minimum.at(grid, cell, bundle.edge_cost.astype(np.float64))
    grid = grid.reshape(bins, bins)
    finite = np.isfinite(grid)
    costs = bundle.edge_cost[bundle.edge_cost > 0]
    chi = float(np.quantile(costs, 0.95)) if costs.size else 1.0
    right = colour_map(np.where(finite, grid, 0), 0.0, chi)
    right[~finite] = 0
    target = 400
    left = np.asarray(Image.fromarray(left).resize((target, target), Image.NEAREST))
    right = np.asarray(Image.fromarray(right).resize((target, target), Image.NEAREST))
    a = _panel(f"distance D, {sample.size} of {n} sprites", left)
    b = _panel(f"kept edges C^p, {bundle.n_edges} over {n} sprites", right)
    gap = np.full((a.shape[0], 12, 3), 255, dtype=np.uint8)
    bar = _colour_bar(a.shape[0])
    return np.concatenate([a, gap, b, gap, bar], axis=1)


def _colour_bar(height):
    from PIL import Image, ImageDraw

    ramp = colour_map(np.linspace(1, 0, height - 60)[:, None].repeat(16, axis=1), 0, 1)
    img = Image.new("RGB", (70, height), (255, 255, 255))
    img.paste(Image.fromarray(ramp), (4, 30))
    draw = ImageDraw.Draw(img)
    font = _font(12)
    draw.text((24, 30), "dear", fill=(0, 0, 0), font=font)
    draw.text((24, height - 44), "cheap", fill=(0, 0, 0), font=font)
    return np.asarray(img)


def _direction_colours(count):
    hues = np.arange(count) / max(count, 1)
    from colorsys import hsv_to_rgb

    return [tuple(int(255 * c) for c in hsv_to_rgb(h, 0.85, 0.85)) for h in hues]


def plot_coverage(bundle, size: int = 520) -> np.ndarray:
    """Polar plot of velocity coverage (see module)."""
    from PIL import Image, ImageDraw

    from vsprite.precompute.graph._build import velocity_coverage

    info_dirs = np.asarray(bundle.directions, dtype=np.float64)
    v = bundle.velocity.astype(np.float64)
    speed = np.hypot(v[:, 0], v[:, 1])
    still = float(bundle.meta.get("still_speed", 0.25 * np.median(speed)))
    coverage = velocity_coverage(v, info_dirs, still)
    margin = 60  # room for the direction labels
    width = size + 2 * margin
    img = Image.new("RGB", (width, size + 40), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    font = _font(13)
    c = width / 2
    top = 40 + size / 2 - width / 2
    radius = size * 0.40
    vmax = max(float(np.quantile(speed, 0.99)) if speed.size else 1.0, 1e-6)
    # Rings at quarter speeds, and the "still" circle.
    for q in (0.25, 0.5, 0.75, 1.0):
        r = radius * q
        draw.ellipse([c - r, top + c - r, c + r, top + c + r], outline=(210, 210, 210))
    r = radius * min(still / vmax, 1.0)
    draw.ellipse([c - r, top + c - r, c + r, top + c + r], outline=(160, 160, 160))
    # Sector wedges scaled by coverage.
    colours = _direction_colours(len(info_dirs))
    half = 180.0 / len(info_dirs)
    peak = max(int(coverage.max()), 1)
    for theta, count, colour in zip(info_dirs, coverage, colours):
        r = radius * count / peak
        deg = -np.degrees(theta)  # PIL angles run clockwise in image space
        box = [c - r, top + c - r, c + r, top + c + r]
        pale = tuple(int(0.35 * x + 0.65 * 255) for x in colour)
        if r > 0:
            draw.pieslice(box, deg - half, deg + half, fill=pale, outline=colour)
    # Velocity dots.
    px = c + radius * np.clip(v[:, 0] / vmax, -1.2, 1.2)
    py = top + c - radius * np.clip(v[:, 1] / vmax, -1.2, 1.2)
    canvas = np.asarray(img).copy()
    ix = np.clip(px.round().astype(int), 0, width - 1)
    iy = np.clip(py.round().astype(int), 0, size + 39)
    canvas[iy, ix] = (20, 20, 20)
    img = Image.fromarray(canvas)
    draw = ImageDraw.Draw(img)
    for theta, count, colour in zip(info_dirs, coverage, colours):
        lx = c + (radius + 42) * np.cos(theta)
        ly = top + c - (radius + 30) * np.sin(theta)
        label = f"{direction_name(theta)} {int(count)}"
        draw.text((lx - 22, ly - 7), label, fill=tuple(int(0.7 * x) for x in colour), font=font)
    draw.text((6, 4), f"velocity coverage of {bundle.n_sprites} sprites: dots = velocities "
                      f"(outer ring {vmax:.2g} units/frame),", fill=(0, 0, 0), font=font)
    draw.text((6, 20), f"wedges = sprites moving within +-{half:g} deg of each direction",
              fill=(0, 0, 0), font=font)
    return np.asarray(img)


def plot_rollouts(bundle, size: int = 520, starts: int = 3,
                  steps: int = _ROLLOUT_STEPS) -> np.ndarray:
    """Greedy rollouts per direction, drawn as tracks (see module)."""
    from PIL import Image, ImageDraw

    from vsprite.precompute.graph._rollout import greedy_rollouts

    n = bundle.n_sprites
    d_count = len(bundle.directions)
    rng = np.random.default_rng(int(bundle.meta.get("options", {}).get("seed", 0)))
    start = rng.integers(0, n, size=starts)
    direction = np.repeat(np.arange(d_count), starts)
    paths = greedy_rollouts(bundle.arrays(), bundle.alpha, bundle.blend_frames, direction,
                            np.tile(start, d_count), steps)
    v = bundle.velocity.astype(np.float64)[paths[:, 1:]]            # (W, steps, 2)
    track = np.concatenate([np.zeros((paths.shape[0], 1, 2)), np.cumsum(v, axis=1)], axis=1)
    extent = max(float(np.abs(track).max()), 1e-6)
    img = Image.new("RGB", (size, size + 40), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    font = _font(13)
    c = size / 2
    top = 40
    scale = size * 0.42 / extent
    colours = _direction_colours(d_count)
    for d, theta in enumerate(bundle.directions):
        # The goal direction, as a faint spoke.
        ex, ey = c + size * 0.45 * np.cos(theta), top + c - size * 0.45 * np.sin(theta)
        pale = tuple(int(0.25 * x + 0.75 * 255) for x in colours[d])
        draw.line([(c, top + c), (ex, ey)], fill=pale, width=1)
        draw.text((ex - 14, ey - 7), direction_name(float(theta)), fill=colours[d], font=font)
    for w in range(paths.shape[0]):
        d = direction[w]
        pts = [(c + scale * x, top + c - scale * y) for x, y in track[w]]
        draw.line(pts, fill=colours[d], width=2)
        blend = min(bundle.blend_frames, steps)
        bx, by = pts[blend]
        draw.ellipse([bx - 2, by - 2, bx + 2, by + 2], fill=(0, 0, 0))
    draw.text((6, 4), f"greedy rollouts per direction: {steps} steps from {starts} starts "
                      f"(dot: end of the blend-in)", fill=(0, 0, 0), font=font)
    draw.text((6, 20), f"tracks integrate sprite velocities; longest reach {extent:.0f} world "
                       f"units", fill=(0, 0, 0), font=font)
    return np.asarray(img)


# --------------------------------------------------------------------------- sheet

def write_sheet(bundle, path, count: int = 48, columns: int = 8) -> Path:
    """Contact sheet of evenly spaced sprites with velocity arrows (``--sheet``)."""
    from PIL import Image, ImageDraw

    n = bundle.n_sprites
    pick = np.unique(np.linspace(0, n - 1, min(n, count)).round().astype(np.int64))
    t = bundle.tile_size
    cell = max(t, 64)
    rows = int(np.ceil(pick.size / columns))
    sheet = Image.new("RGB", (columns * cell, rows * (cell + 14)), (255, 255, 255))
    yy, xx = np.mgrid[0:t, 0:t]
    checker = np.where(((yy // 8 + xx // 8) % 2)[..., None] == 0, 200, 160).astype(np.float64)
    font = _font(11)
    draw = ImageDraw.Draw(sheet)
    vmax = max(float(np.hypot(*bundle.velocity.T).max()), 1e-6)
    for k, i in enumerate(pick):
        tile = bundle.tiles[i].astype(np.float64)
        rgb = tile[..., :3] + checker * (1 - tile[..., 3:] / 255.0)
        img = Image.fromarray(np.clip(rgb, 0, 255).astype(np.uint8)).resize((cell, cell))
        x0, y0 = (k % columns) * cell, (k // columns) * (cell + 14)
        sheet.paste(img, (x0, y0))
        vx, vy = bundle.velocity[i]
        cx, cy = x0 + cell / 2, y0 + cell / 2
        ex, ey = cx + vx / vmax * cell * 0.45, cy - vy / vmax * cell * 0.45
        draw.line([(cx, cy), (ex, ey)], fill=(0, 160, 255), width=2)
        draw.ellipse([ex - 2, ey - 2, ex + 2, ey + 2], fill=(0, 160, 255))
        draw.text((x0 + 2, y0 + cell), f"#{i} run {bundle.run[i]}", fill=(0, 0, 0), font=font)
    return _save_png(np.asarray(sheet), path)

