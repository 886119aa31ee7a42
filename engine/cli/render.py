"""`vsprite render`: the demo tank rendered headless to mp4, GIF or PNG frames."""

from __future__ import annotations

HELP = "render a bundle headless to mp4, GIF or a folder of PNGs"
DESCRIPTION = """\
Render the demo tank headless (no window needed) to a video file. The output
format follows the name: .mp4 (or .mov .mkv .webm .avi), .gif, or a folder name
for numbered PNGs; -o - streams a fragmented MP4 to standard output. The picture
is the footage's own, its size and aspect (1280x720 for the fish), unless --size
is given. Mouse and keyboard control are played by a seeded script: the pointer
visits the near and the far part of the tank in turn.

examples:  vsprite render --control flock --count 200 --frames 300 -o school.mp4
           vsprite render --frames 300 -o - | ffplay -
"""


def register(subparsers):
    import argparse

    from ._options import add_scene_options
    from .option_types import frame_count, output_fps

    p = subparsers.add_parser("render", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scene_options(p, default_control="flock")
    p.add_argument("-o", "--output", default=None,
                   help="output .mp4, .gif or folder, or - for an MP4 stream on standard "
                        "output (default: ./BUNDLE.mp4, named after the bundle: ./fish.mp4 "
                        "for the default)")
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
    from ..io import output_kind
    from .conventions import derived_output
    from ._options import bundle_inputs, bundle_path, make_player, render_clip
    from .stdout import check_output, result_line, shown

    if args.output is None:
        args.output = str(derived_output(bundle_path(args), ".mp4", here=True))
    # -o -: a fragmented MP4 on standard output
    check_output(bundle_inputs(args), args.output, "the video",
                 folder=output_kind(args.output) == "png")
    player = make_player(args)
    player.hud = args.hud
    render_clip(player, args.output, args.frames, fps=args.fps)
    result_line(f"wrote {shown(args.output)} ({args.frames} frames, "
                f"{args.size[0]}x{args.size[1]})", args.output)
    return 0
