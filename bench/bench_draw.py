"""Drawing benchmark: vsprite's billboard renderer against arcade's SpriteList.

Both draw the same scene headless at the same resolution: COUNT moving, animated
sprites (the tile index changes every frame) with TILE-pixel tiles, 1:1 on screen.
Per frame each side computes the same positions and tile indices (vectorised numpy),
hands them to its renderer (vsprite: one upload of numpy arrays; arcade: its public
Sprite API, which is a Python loop), draws, and waits for the GPU (``ctx.finish()``),
so the time is the honest frame time. Each renderer runs in its own subprocess of
this script (its own GL context); the two alternate for ROUNDS rounds and each
number is the median over rounds of the mean frame time, so that a change in the
machine's load during the run hits both sides alike.

    python bench/bench_draw.py                     # 1,000 and 10,000 sprites
    python bench/bench_draw.py --counts 500 --frames 30   # quick check
    python bench/bench_draw.py --counts 10000 --pages 2 --baseline /tmp/old-checkout
                # tiles on 2 texture pages, against another checkout of vsprite too

arcade is optional (``pip install -e '.[bench]'``); it runs headless through
``ARCADE_HEADLESS=1``, which this script sets. Goal: vsprite at most half of arcade's
frame time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


# -- the shared scene ---------------------------------------------------------------
def make_tiles(n_tiles: int, t: int) -> np.ndarray:
    """Animated fish-like tiles: a body whose tail beats over the cycle (premultiplied)."""
    yy, xx = (np.mgrid[:t, :t] + 0.5) / t - 0.5
    tiles = np.zeros((n_tiles, t, t, 4), np.uint8)
    for k in range(n_tiles):
        phase = 2 * np.pi * k / n_tiles
        beat = 0.12 * np.sin(phase)
        body = (xx / 0.30) ** 2 + ((yy - beat * (xx + 0.3)) / 0.16) ** 2 <= 1.0
        tail = (xx < -0.22) & (xx > -0.46) & (np.abs(yy - beat) < 0.55 * (-0.22 - xx) + 0.02)
        shape = body | tail
        shade = np.clip(0.55 + 0.45 * np.cos(3 * xx + phase) * (yy < 0), 0, 1)
        tiles[k, ..., 0] = (255 * shade * shape).astype(np.uint8)
        tiles[k, ..., 1] = (150 * shade * shape).astype(np.uint8)
        tiles[k, ..., 2] = (40 * shape).astype(np.uint8)
        tiles[k, ..., 3] = 255 * shape
    return tiles


class Motion:
    """The same motion for both renderers: sprites drift with wrap-around, bobbing."""

    def __init__(self, count: int, n_tiles: int, size, seed: int = 0):
        rng = np.random.default_rng(seed)
        w, h = size
        self.size = size
        self.start = rng.uniform([0, 0], [w, h], (count, 2))
        self.velocity = rng.uniform(-3, 3, (count, 2))
        self.bob = rng.uniform(0, 2 * np.pi, count)
        self.phase = rng.integers(0, n_tiles, count)
        self.n_tiles = n_tiles

    def at(self, frame: int):
        """Screen positions (pixels, origin bottom-left, y up) and tile indices."""
        w, h = self.size
        pos = self.start + self.velocity * frame
        pos[:, 1] += 8.0 * np.sin(self.bob + 0.1 * frame)
        pos[:, 0] %= w
        pos[:, 1] %= h
        ids = (self.phase + frame) % self.n_tiles
        return pos, ids


def timed_frames(frames: int, warmup: int, draw) -> dict:
    """Time ``draw(frame)``, which returns the moment its per-sprite updates ended."""
    times, updates = [], []
    for f in range(warmup + frames):
        t0 = time.perf_counter()
        t_updated = draw(f)
        t1 = time.perf_counter()
        if f >= warmup:
            times.append(t1 - t0)
            updates.append(t_updated - t0)
    ms = np.array(times) * 1000
    update_ms = np.array(updates) * 1000
    return {"ms_mean": float(ms.mean()), "ms_median": float(np.median(ms)),
            "ms_p90": float(np.percentile(ms, 90)), "update_ms": float(update_ms.mean()),
            "draw_ms": float((ms - update_ms).mean())}


# -- vsprite ------------------------------------------------------------------------
def _runtime(root):
    """``(bundle, render)`` modules of the runtime in checkout ``root`` (default: the
    installed one). A checkout from before the one import name holds it as
    ``engine``; a later one is imported as ``vsprite`` through a link, ahead of the
    installed package."""
    import importlib

    name = "vsprite"
    if root is not None:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _checkout import runtime_path

        folder, name = runtime_path(root)
        sys.path.insert(0, str(folder))
    return (importlib.import_module(f"{name}.bundle"), importlib.import_module(f"{name}.render"))


def run_vsprite(args) -> dict:
    bundle_mod, render_mod = _runtime(Path(args.root) if args.root else None)
    BUNDLE_SCHEMA, Bundle, validate = bundle_mod.BUNDLE_SCHEMA, bundle_mod.Bundle, bundle_mod.validate
    Camera, Renderer = render_mod.Camera, render_mod.Renderer
    create_headless_context = render_mod.create_headless_context

    w, h = args.size
    tiles = make_tiles(args.n_tiles, args.tile)
    n = len(tiles)
    alpha = tiles[..., 3] > 0
    bounds = np.zeros((n, 4), np.uint16)
    for i in range(n):
        ys, xs = np.nonzero(alpha[i])
        bounds[i] = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
    arrays = {
        "tiles": tiles, "tile_bounds": bounds,
        "velocity": np.zeros((n, 2), np.float32), "depth": np.ones(n, np.float32),
        "scale": np.ones(n, np.float32), "run": np.zeros(n, np.int32),
        "frame": np.arange(n, dtype=np.int32), "mirrored": np.zeros(n, np.uint8),
        "source_index": np.arange(n, dtype=np.int32),
        "edge_offsets": np.arange(n + 1, dtype=np.int64),
        "edge_target": ((np.arange(n) + 1) % n).astype(np.int32),
        "edge_cost": np.zeros(n, np.float32),
        "directions": (np.arange(8) * np.pi / 4).astype(np.float32),
        "direction_cost": np.zeros((8, n), np.float32),
        "value_direction": np.zeros((8, 2, n), np.float32),
        "value_free": np.zeros(n, np.float32),
    }
    meta = {"fps": 30.0, "tile": args.tile, "tile_scale": 1.0, "alpha": 0.9, "sigma": 1.0,
            "blend_frames": 1}
    validate("<bench bundle>", meta, arrays, BUNDLE_SCHEMA)
    bundle = Bundle(meta, arrays)

    ctx = create_headless_context()
    # --pages: split the tiles over that many texture pages (layers per page).
    renderer = Renderer(ctx, bundle, size=(w, h), clear_color=(0.1, 0.3, 0.5),
                        crop=not args.no_crop, max_layers=-(-n // args.pages))
    assert renderer.atlas.n_pages == min(args.pages, n)
    # Camera on +z looking at the z = 0 plane, one world unit = one pixel there, so a
    # tile (tile_scale 1) is TILE pixels wide, as in arcade. World coordinates are
    # arcade's screen coordinates (origin bottom-left, y up).
    fov = 40.0
    distance = (h / 2) / np.tan(np.radians(fov / 2))
    cam = Camera(position=(w / 2, h / 2, distance), target=(w / 2, h / 2, 0), fov_y=fov,
                 near=distance / 10, far=distance * 10, size=(w, h))
    motion = Motion(args.count, n, (w, h), args.seed)
    # A small fixed depth offset per sprite, so that the back-to-front sort is real work.
    z = np.random.default_rng(args.seed + 1).uniform(-1.0, 1.0, args.count).astype(np.float32)
    positions = np.empty((args.count, 3), np.float32)
    positions[:, 2] = z
    mirror = (motion.velocity[:, 0] < 0).astype(np.float32)  # face the way they swim

    def draw(f):
        pos, ids = motion.at(f)
        positions[:, :2] = pos
        t_updated = time.perf_counter()  # sort, pack and upload happen inside render()
        renderer.render(cam, positions, ids, mirror=mirror)
        ctx.finish()
        return t_updated

    result = timed_frames(args.frames, args.warmup, draw)
    result["renderer"] = ctx.info["GL_RENDERER"]
    if args.save:
        from PIL import Image

        Image.fromarray(renderer.read_pixels()).save(Path(args.save) / f"vsprite_{args.count}.png")
    renderer.release()
    ctx.release()
    return result


# -- arcade -------------------------------------------------------------------------
def run_arcade(args) -> dict:
    os.environ["ARCADE_HEADLESS"] = "1"
    import arcade
    from PIL import Image

    w, h = args.size
    window = arcade.Window(w, h, "bench", visible=False)
    tiles = make_tiles(args.n_tiles, args.tile)
    # arcade blends straight alpha: un-premultiply (alpha is 0 or 255 here).
    straight = tiles.copy()
    textures = [arcade.Texture(Image.fromarray(t, "RGBA"), hash=f"bench-tile-{i}")
                for i, t in enumerate(straight)]
    motion = Motion(args.count, len(tiles), (w, h), args.seed)
    sprites = arcade.SpriteList(use_spatial_hash=False, capacity=args.count)
    pos0, ids0 = motion.at(0)
    for (x, y), k in zip(pos0, ids0):
        sprites.append(arcade.Sprite(textures[k], center_x=float(x), center_y=float(y)))
    for sprite, vx in zip(sprites, motion.velocity[:, 0]):
        if vx < 0:  # face the way they swim, like the vsprite side
            sprite.scale_x = -1.0
    background = (int(0.1 * 255), int(0.3 * 255), int(0.5 * 255), 255)
    ctx = window.ctx

    def draw(f):
        pos, ids = motion.at(f)
        for sprite, xy, k in zip(sprites, pos.tolist(), ids.tolist()):
            sprite.position = xy
            sprite.texture = textures[k]
        t_updated = time.perf_counter()
        window.clear(color=background)
        sprites.draw()  # uploads the changed sprite data, then draws
        ctx.finish()
        return t_updated

    result = timed_frames(args.frames, args.warmup, draw)
    result["renderer"] = ctx.info.RENDERER
    result["arcade"] = arcade.version.VERSION
    if args.save:
        data = ctx.screen.read(components=3)
        img = np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]
        Image.fromarray(img).save(Path(args.save) / f"arcade_{args.count}.png")
    window.close()
    return result


# -- driver -------------------------------------------------------------------------
def worker_cmd(args, which: str, count: int) -> list[str]:
    root = []
    if which == "baseline":
        which, root = "vsprite", ["--root", args.baseline]
    cmd = [sys.executable, __file__, "--worker", which, "--count", str(count), *root,
           "--pages", str(args.pages),
           "--frames", str(args.frames), "--warmup", str(args.warmup), "--tile", str(args.tile),
           "--n-tiles", str(args.n_tiles), "--size", f"{args.size[0]}x{args.size[1]}",
           "--seed", str(args.seed)]
    if args.save:
        cmd += ["--save", args.save]
    if args.no_crop:
        cmd += ["--no-crop"]
    return cmd


def run_worker(args, which: str, count: int) -> dict | str:
    env = dict(os.environ, ARCADE_HEADLESS="1")
    proc = subprocess.run(worker_cmd(args, which, count), capture_output=True, text=True,
                          env=env)
    if proc.returncode != 0:
        return (proc.stderr.strip().splitlines() or ["failed"])[-1]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def summarise(rounds: list[dict]) -> dict:
    """Median over rounds of each timing; the other fields from the first round."""
    out = dict(rounds[0])
    for key in ("ms_mean", "ms_median", "ms_p90", "update_ms", "draw_ms"):
        out[key] = float(np.median([r[key] for r in rounds]))
    return out


def arcade_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("arcade") is not None


def size_arg(text: str):
    w, h = text.lower().split("x")
    return int(w), int(h)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--counts", type=int, nargs="+", default=[1000, 10000])
    p.add_argument("--frames", type=int, default=60, help="timed frames per round")
    p.add_argument("--warmup", type=int, default=10, help="untimed frames per round")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds per renderer")
    p.add_argument("--tile", type=int, default=48, help="tile size in pixels")
    p.add_argument("--n-tiles", type=int, default=64, help="animation tiles")
    p.add_argument("--size", type=size_arg, default=(1280, 720), help="WxH")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-arcade", action="store_true", help="time vsprite only")
    p.add_argument("--no-crop", action="store_true", help="draw whole tiles (no opaque crop)")
    p.add_argument("--save", help="folder to write the last frame of each run as PNG")
    p.add_argument("--pages", type=int, default=1, help="texture pages the tiles are split over")
    p.add_argument("--baseline", metavar="DIR",
                   help="another checkout of vsprite, timed in the same rounds")
    p.add_argument("--root", help=argparse.SUPPRESS)
    p.add_argument("--worker", choices=["vsprite", "arcade"], help=argparse.SUPPRESS)
    p.add_argument("--count", type=int, help=argparse.SUPPRESS)
    args = p.parse_args(argv)

    if args.worker:
        result = (run_vsprite if args.worker == "vsprite" else run_arcade)(args)
        print(json.dumps(result))
        return 0

    if args.save:
        Path(args.save).mkdir(parents=True, exist_ok=True)
    with_arcade = not args.no_arcade and arcade_available()
    if not args.no_arcade and not with_arcade:
        print("arcade is not installed (pip install -e '.[bench]'): timing vsprite alone")
    w, h = args.size
    print(f"draw benchmark: {args.tile}px tiles ({args.n_tiles} animation frames on "
          f"{args.pages} texture page(s)), {w}x{h}, "
          f"{args.frames} frames after {args.warmup} warm-up, headless, ctx.finish() per frame")
    print(f"{args.rounds} alternating rounds per renderer; median of the rounds' means")
    renderer_name = None
    for count in args.counts:
        rounds = {"vsprite": [], "arcade": [], "baseline": []}
        errors = {}
        sides = ["vsprite"] + (["baseline"] if args.baseline else []) + \
            (["arcade"] if with_arcade else [])
        for _ in range(args.rounds):
            for which in sides:
                if which in errors:
                    continue
                result = run_worker(args, which, count)
                if isinstance(result, str):
                    errors[which] = result
                else:
                    rounds[which].append(result)
        if "vsprite" in errors:
            print(f"{count:>7} sprites  vsprite failed: {errors['vsprite']}")
            continue
        ours = summarise(rounds["vsprite"])
        renderer_name = renderer_name or ours["renderer"]
        line = (f"{count:>7} sprites  vsprite {ours['ms_mean']:8.2f} ms/frame "
                f"({ours['update_ms']:.2f} motion + {ours['draw_ms']:.2f} sort/upload/draw)")
        if args.baseline:
            if "baseline" in errors:
                line += f"\n{'':>15} baseline failed: {errors['baseline']}"
            else:
                base = summarise(rounds["baseline"])
                line += (f"\n{'':>15} baseline {base['ms_mean']:7.2f} ms/frame ({args.baseline})"
                         f"\n{'':>15} ratio vsprite/baseline {ours['ms_mean'] / base['ms_mean']:5.3f}")
        if with_arcade:
            if "arcade" in errors:
                line += f"\n{'':>15} arcade failed: {errors['arcade']}"
            else:
                theirs = summarise(rounds["arcade"])
                ratio = ours["ms_mean"] / theirs["ms_mean"]
                line += (f"\n{'':>15} arcade  {theirs['ms_mean']:8.2f} ms/frame "
                         f"({theirs['update_ms']:.2f} motion + sprite updates + "
                         f"{theirs['draw_ms']:.2f} upload/draw)"
                         f"\n{'':>15} ratio vsprite/arcade {ratio:5.3f} "
                         f"({'meets' if ratio <= 0.5 else 'misses'} the <= 0.5 goal)")
                if theirs["renderer"] != ours["renderer"]:
                    line += f"  [arcade GL_RENDERER: {theirs['renderer']}]"
        print(line, flush=True)
    if renderer_name:
        print(f"GL_RENDERER: {renderer_name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
