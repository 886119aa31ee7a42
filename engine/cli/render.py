"""`vsprite render`: the demo tank rendered headless to mp4, GIF or PNG frames."""

from __future__ import annotations

HELP = "render a bundle headless to mp4, GIF or a folder of PNGs"
DESCRIPTION = """\
Render the demo tank headless (no window needed) to a video file. The output
format follows the name: .mp4 (or .mov .mkv .webm .avi), .gif, or a folder name
for numbered PNGs. Mouse and keyboard control are played by a seeded script.

example:  vsprite render --control flock --count 200 --frames 300 -o school.mp4
"""


def register(subparsers):
    import argparse

    from ._options import add_scene_options
    from .option_types import frame_count, output_fps

    p = subparsers.add_parser("render", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scene_options(p, default_control="flock")
    p.add_argument("-o", "--output", default=None,
                   help="output .mp4, .gif or folder (default: ./BUNDLE.mp4, named after "
                        "the bundle: ./fish.mp4 for the default)")
    p.add_argument("--hud", action=argparse.BooleanOptionalAction, default=False,
                   help="draw the fps / sprites / controller readout into the video "
                        "(default: off, a clean picture)")
    p.add_argument("--frames", type=frame_count, default=300,
                   help="number of frames (default: 300)")
    p.add_argument("--fps", type=output_fps, default=None,
                   help="output frame rate (default: the footage's); the simulation "
                        "still steps at the footage's rate")
    p.set_defaults(func=run)


def run(args):
    from ..io import check_inputs_and_outputs, check_output_path
    from ..io import output_kind
    from .conventions import derived_output, result
    from ._options import bundle_inputs, bundle_path, make_player, render_clip

    if args.output is None:
        args.output = str(derived_output(bundle_path(args), ".mp4", here=True))
    folder = output_kind(args.output) == "png"
    check_inputs_and_outputs(bundle_inputs(args), {"-o": args.output},
                             folders=("-o",) if folder else ())
    check_output_path(args.output, directory=folder)
    player = make_player(args)
    player.hud = args.hud
    path = render_clip(player, args.output, args.frames, fps=args.fps)
    result(f"wrote {path} ({args.frames} frames, {args.size[0]}x{args.size[1]})")
    return 0
