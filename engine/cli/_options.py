"""Options shared by ``vsprite play`` and ``vsprite render``."""

from __future__ import annotations

import argparse
import sys

from .option_types import bounded, creature_count, number_or_word, picture_size, seed


def add_scene_options(parser: argparse.ArgumentParser, default_control: str,
                      play_note: str = "") -> None:
    """The bundle and the demo tank: what to play, who steers, how many
    (``play_note`` ends the ``--size`` help: how ``play`` fits it to the screen)."""
    from ..app import CONTROLS

    parser.add_argument("bundle", nargs="*", default=[], metavar="BUNDLE",
                        help="one or more .vsb sprite bundles sharing the tank (default, or "
                             "'default': the fish that ships with vsprite); the first sets "
                             "the background, camera and frame rate")
    parser.add_argument("--control", choices=CONTROLS, default=default_control,
                        help=f"who steers the creatures (default: {default_control})")
    parser.add_argument("--count", type=creature_count, action="append", default=None,
                        help="number of creatures; once per bundle, in order, for several "
                             "(default: 1, or 200 with --control flock)")
    parser.add_argument("--size", type=picture_size, default=None, metavar="WxH",
                        help="picture size in pixels (default: the first bundle's footage "
                             "size and aspect, 1280x720 for bundles that record none"
                             + play_note + ")")
    parser.add_argument("--seed", type=seed, default=0, help="random seed (default: 0)")
    parser.add_argument("--temperature", type=bounded(0, 100), default=0.0,
                        help="variety of frame choices: 0 always takes the cheapest "
                             "transition, ~0.3 adds variety (default: 0)")
    parser.add_argument("--identity", choices=("free", "similar", "character"),
                        default="similar",
                        help="on footage of several creatures: 'free' lets a creature "
                             "become another, 'similar' only a look-alike, 'character' "
                             "keeps each one itself where its footage covers every "
                             "direction (default: similar)")
    parser.add_argument("--scale", type=_creature_scale, default=1.0, metavar="S|fit",
                        help="creature size relative to the footage (default: 1, true "
                             "size); 'fit' shrinks a crowd to fit the view and prints the "
                             "factor")
    parser.add_argument("--foreground", metavar="MASK.png", default=None,
                        help="a mask of the footage's foreground objects (white where a "
                             "lamp post or a tripod stands): creatures pass behind them")
    parser.add_argument("--shadows", action="store_true",
                        help="soft shadows on the tank floor (always on for floor footage)")


#: ``--scale``: a size factor in (0, 100], or ``fit``.
_creature_scale = number_or_word("fit", bounded(0, 100, low_open=True, name="scale"))


def _read_mask(path):
    """``--foreground``: the mask image as an (H, W) uint8 array (one line if unreadable).

    A regular file only (not a FIFO or a device), read no further than its size,
    within the pixel budget, grey by its true range (16-bit by its high byte).
    """
    from ..io import read_image

    return read_image(path, "a mask image file (PNG)", grey=True)


def bundle_paths(args) -> list:
    """The bundle files the options name (the one that ships with vsprite by default)."""
    from .conventions import bundle_file

    return [bundle_file(name) for name in args.bundle or ["default"]]


def bundle_path(args):
    """The first bundle file the options name: the scene's."""
    return bundle_paths(args)[0]


def bundle_inputs(args) -> dict:
    """``{label: path}`` of the bundles, for :func:`~vsprite.io.check_inputs_and_outputs`."""
    paths = bundle_paths(args)
    return {("BUNDLE" if i == 0 else f"BUNDLE {i + 1}"): p for i, p in enumerate(paths)}


#: The picture of a bundle that records no footage size.
DEFAULT_SIZE = (1280, 720)
#: ``--size``'s limits (:func:`~vsprite.cli.option_types.picture_size`'s defaults):
#: a picture chosen for the user stays inside what the user may ask for.
_SMALLEST_SIDE, _LARGEST_SIDE = picture_size.__defaults__


def footage_picture(bundle) -> tuple[int, int]:
    """The picture ``render`` and ``play`` draw by default: the size of the footage
    the bundle was made from (meta ``frame_size``), so its plate is shown whole and
    the camera frames it as the footage did, at the detail it was filmed with (the
    fish that ships: 480x360); :data:`DEFAULT_SIZE` for a bundle that records none."""
    frame = bundle.meta.get("frame_size")
    return even_picture(frame) if frame else DEFAULT_SIZE


def even_picture(size, box=None) -> tuple[int, int]:
    """``size`` (w, h) scaled, keeping its aspect, down to fit ``box`` (w, h) if given
    and into ``--size``'s limits, with even sides: video encoders need them."""
    w, h = float(size[0]), float(size[1])
    scale = min(1.0, _LARGEST_SIDE / max(w, h))
    if box is not None:
        scale = min(scale, box[0] / w, box[1] / h)
    scale = max(scale, _SMALLEST_SIDE / min(w, h))  # a sliver of footage still shows

    def side(v: float) -> int:
        return int(min(_LARGEST_SIDE, max(_SMALLEST_SIDE, 2 * round(v * scale / 2))))

    return side(w), side(h)


def load_bundles(args) -> list:
    """The bundles the options name, loaded (a bad one is refused in one line)."""
    from ..bundle import load_bundle

    return [load_bundle(path) for path in bundle_paths(args)]


def make_player(args, bundle=None):
    """Load the bundles (unless given, already loaded: one or a list) and build the
    :class:`~vsprite.app.Player` the options describe. With no ``--size``, the
    picture is the first bundle's footage (:func:`footage_picture`), and
    ``args.size`` says so for the result line."""
    from ..app import Player

    if bundle is None:
        bundle = load_bundles(args)
    if args.size is None:
        args.size = footage_picture(bundle[0] if isinstance(bundle, list) else bundle)
    mask = None if args.foreground is None else _read_mask(args.foreground)
    player = Player(bundle, control=args.control, count=args.count, size=args.size,
                    seed=args.seed, temperature=args.temperature, shadows=args.shadows,
                    scale=args.scale, foreground=mask, identity=args.identity)
    if args.scale == "fit":
        print(f"--scale fit: creatures drawn at {player.scale:.2f}x their footage size",
              file=sys.stderr)
    return player


def render_clip(player, output, frames: int, fps: float | None = None,
                desc: str = "rendering") -> str:
    """Render ``frames`` headless frames of ``player`` to ``output`` (mp4/gif/folder)."""
    from ..io import progress as tqdm

    from ..io import open_video_writer
    from ..render import create_headless_context

    fps = player.bundle.fps if fps is None else fps
    ctx = create_headless_context()
    try:
        with open_video_writer(output, fps=fps) as writer:
            for frame in tqdm(player.frames(ctx, frames, fps), total=frames, desc=desc,
                              unit="frame", disable=None, leave=False):
                writer.write(frame)
    finally:
        ctx.release()
    return str(output)
