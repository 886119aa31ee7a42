"""`vsprite play`: the creature in a window, steered by mouse, keyboard or flocking."""

from __future__ import annotations

import sys

HELP = "play a bundle in a window: a fish that follows the mouse, keyboard or flocking"
DESCRIPTION = """\
Play a sprite bundle in a window. With no bundle, plays the fish that ships with
vsprite, following the mouse pointer.

keys: Esc quits, Space pauses, F12 saves a screenshot, C cycles the controller
(mouse -> keyboard -> flock). Keyboard control: arrows or WASD, none = free play.

On a machine with no display, renders a short headless clip of the same demo
instead and says where it wrote it.
"""


def register(subparsers):
    import argparse

    from ._options import add_scene_options
    from ._types import frame_count, seconds

    p = subparsers.add_parser("play", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scene_options(p, default_control="mouse")
    p.add_argument("--frames", type=frame_count, default=None,
                   help="stop after this many frames (default: run until closed)")
    p.add_argument("--fallback-output", default="vsprite-play.mp4", metavar="PATH",
                   help="where the headless clip goes when there is no display "
                        "(default: ./vsprite-play.mp4)")
    p.add_argument("--fallback-seconds", type=seconds, default=10.0, metavar="S",
                   help="length of that clip (default: 10)")
    p.set_defaults(func=run)


def run(args):
    from ..app import NoDisplayError, Window
    from ..io import check_inputs_and_outputs
    from ..io._video_writer import output_kind
    from ._options import bundle_path, make_player, render_clip

    folder = output_kind(args.fallback_output) == "png"
    check_inputs_and_outputs({"BUNDLE": bundle_path(args)},
                             {"--fallback-output": args.fallback_output},
                             folders=("--fallback-output",) if folder else ())

    player = make_player(args)
    try:
        window = Window(size=args.size, title=f"vsprite: {player.bundle.path.name}")
    except NoDisplayError as exc:
        frames = args.frames or max(1, round(args.fallback_seconds * player.bundle.fps))
        print(f"vsprite: {exc}; rendering a {frames / player.bundle.fps:.0f} s headless clip "
              f"of the {args.control} demo instead", file=sys.stderr)
        path = render_clip(player, args.fallback_output, frames)
        print(f"wrote {path} ({frames} frames, {args.size[0]}x{args.size[1]})")
        return 0
    with window:
        player.resize(window.framebuffer_size)
        player.run_window(window, max_frames=args.frames)
    return 0
