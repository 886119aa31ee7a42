"""A fuzzing worker: reads ``{"kind", "path"}`` lines on stdin, answers one JSON line each.

Each file is loaded with the project's loader and then used as a program would
(see ``fuzz_kit``). The answer's ``outcome`` is ``loaded``, ``refused`` (a
one-line :class:`vsprite.VspriteError` naming the file), or a bug: ``unexpected``
(another exception, with its traceback's last lines in ``detail``),
``inspect_traceback`` (the same from ``vsprite inspect``'s code), ``nan`` (a
non-finite position, frame or pixel) or ``bad_message`` (a refusal of several
lines, or one that does not name the file). A segfault ends the process; the
pool sees it as a crash.

One headless GL context serves every file: creating one per file would cost
more than the whole check.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import traceback
from pathlib import Path

import numpy as np

STEPS = 300
SPRITES = 50
FRAMES = 3
SIZE = (64, 48)


class NotFinite(Exception):
    """A loaded file produced a NaN or infinite value at run time."""


def _finite(name, values):
    values = np.asarray(values)
    if values.dtype.kind == "f" and not np.isfinite(values).all():
        raise NotFinite(f"{name} holds NaN or infinity")


def exercise_bundle(bundle, ctx):
    """Step a World of 50 sprites with every controller, then render a few frames."""
    from vsprite import World
    from vsprite.app import camera_for
    from vsprite.render import Renderer

    world = World(bundle, seed=1, temperature=0.5)
    world.add(SPRITES // 2, controller="flock")
    ids = world.add(SPRITES - SPRITES // 2, controller="mouse")
    world.set_pointer(np.zeros(3))
    for step in range(STEPS):
        if step == STEPS // 2:
            world.set_controller(ids, "free")  # free play for the rest
        world.step(1)
    _finite("positions", world.position)
    _finite("positions", world.draw_positions(0.5))
    camera = camera_for(world, size=SIZE)
    renderer = Renderer(ctx, bundle, size=SIZE)
    try:
        for _ in range(FRAMES):
            world.step(1)
            renderer.render(camera, world.draw_positions(0.5), world.sprite, scale=world.scale)
            pixels = renderer.read_pixels()
            if pixels.shape[:2] != (SIZE[1], SIZE[0]):
                raise NotFinite(f"rendered {pixels.shape}, expected {SIZE}")
    finally:
        renderer.release()


def exercise_texture(texture, ctx):
    """Play every mode the texture offers, compose cross-faded frames, draw on a quad."""
    from vsprite.render import Camera
    from vsprite.texture import TexturePlayer, TextureQuad, compose_sequence

    for mode in texture.modes:
        player = TexturePlayer(texture, mode=mode, seed=1)
        for _ in range(100):
            player.step(1)
            if not 0 <= player.frame < texture.n_frames:
                raise NotFinite(f"mode {mode}: frame {player.frame} outside the clip")
        seq = player.take(20)
        for picture in compose_sequence(texture.frames, seq, texture.crossfade,
                                        texture.fade_cost):
            _finite("composed frame", picture)
    quad = TextureQuad(ctx, texture, center=(0, 0, 0), width=10)
    fbo = ctx.simple_framebuffer(SIZE)
    try:
        camera = Camera(position=(0, 0, 30), size=SIZE)
        player = TexturePlayer(texture, seed=2)
        for _ in range(FRAMES):
            player.step(1)
            quad.show(player)
            fbo.use()
            fbo.clear(0, 0, 0, 1, depth=1.0)
            quad.draw(camera, fbo)
    finally:
        fbo.release()
        quad.release()


def exercise_sprites(sprites, ctx, folder):
    """``vsprite build`` on the file, then load the bundle it wrote and use it."""
    from vsprite.bundle import load_bundle
    from vsprite.precompute.graph import BuildOptions, build_bundle

    out = Path(folder) / "built.vsb"
    build_bundle(sprites, BuildOptions(), progress=False).save(out)
    exercise_bundle(load_bundle(out), ctx)


def load(kind, path):
    if kind == "vsb":
        from vsprite.bundle import load_bundle

        return load_bundle(path)
    if kind == "vtx":
        from vsprite.texture import load_texture

        return load_texture(path)
    from vsprite.precompute.extract import load_sprites

    return load_sprites(path)


def inspect(path, plots=None):
    """``vsprite inspect FILE`` (text and ``--json``) through the command's own code;
    with ``plots`` (a folder), the text run also draws ``--plots`` of bundles and textures."""
    from vsprite.precompute.cli.inspect import run

    for as_json in (False, True):
        draw = plots if not as_json and not str(path).endswith(".sprites") else None
        args = argparse.Namespace(file=str(path), json=as_json, sheet=None, plots=draw,
                                  quality=False)
        with contextlib.redirect_stdout(io.StringIO()):
            run(args)


def _one_line_naming(exc, path) -> bool:
    text = str(exc)
    return "\n" not in text and str(path) in text


def _tail(exc) -> str:
    lines = traceback.format_exception(exc)
    return "".join(lines[-3:])[-1500:]


def check(kind, path, ctx, folder, do_inspect=True, plots=False) -> dict:
    from vsprite.errors import VspriteError

    result = {}
    try:
        obj = load(kind, path)
    except VspriteError as exc:
        result = {"outcome": "refused", "detail": str(exc)}
        if not _one_line_naming(exc, path):
            result["outcome"] = "bad_message"
    except Exception as exc:  # noqa: BLE001 -- the point is to see any other exception
        result = {"outcome": "unexpected", "detail": _tail(exc)}
    else:
        try:
            {"vsb": exercise_bundle, "vtx": exercise_texture}.get(
                kind, lambda o, c: exercise_sprites(o, c, folder))(obj, ctx)
            result = {"outcome": "loaded"}
        except NotFinite as exc:
            result = {"outcome": "nan", "detail": str(exc)}
        except VspriteError as exc:
            # Refused after loading (the build, or a World/Renderer check): the
            # right error, though the loader would ideally have said it first.
            result = {"outcome": "refused", "late": True, "detail": str(exc)}
            if "\n" in str(exc):
                result["outcome"] = "bad_message"
        except Exception as exc:  # noqa: BLE001
            result = {"outcome": "unexpected", "detail": "after loading: " + _tail(exc)}
    if do_inspect:
        try:
            inspect(path, str(Path(folder) / "plots") if plots else None)
        except VspriteError as exc:
            if "\n" in str(exc):
                result = {"outcome": "bad_message", "detail": "inspect: " + str(exc)}
        except Exception as exc:  # noqa: BLE001
            if result["outcome"] in ("loaded", "refused"):
                result = {"outcome": "inspect_traceback", "detail": _tail(exc)}
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-inspect", action="store_true")
    parser.add_argument("--plots", action="store_true", help="inspect with --plots too")
    args = parser.parse_args(argv)
    import warnings

    warnings.simplefilter("ignore")  # runtime warnings are not outcomes; NaN is checked
    from vsprite.render import create_headless_context

    ctx = create_headless_context()
    with tempfile.TemporaryDirectory(prefix="vsprite-fuzz-") as folder:
        for line in sys.stdin:
            job = json.loads(line)
            result = check(job["kind"], job["path"], ctx, folder, not args.no_inspect,
                           args.plots)
            sys.stdout.write(json.dumps(result) + "\n")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
