"""`vsprite make VIDEO -o NAME.vsb`: extract and build in one go."""

from __future__ import annotations

import argparse

HELP = "footage -> sprite bundle in one go (vsprite extract, then vsprite build)"

DESCRIPTION = f"""\
{HELP}.

Accepts every option of `vsprite extract` and of `vsprite build`; see their --help.

input: a video file (.mp4 .mov .mkv .avi .webm ... anything FFmpeg reads), an
animated GIF, or a folder of numbered images (frame_0001.png, ...).

example:  vsprite make hamster.mp4 --mirror     # writes hamster.vsb beside it
"""


def register(subparsers):
    p = subparsers.add_parser("make", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("video", help="footage of the creature: a video file (any format FFmpeg "
                                 "reads), an animated GIF, or a folder of numbered images")
    p.add_argument("-o", "--output", metavar="VSB",
                   help="output bundle, or - for standard output (default: the video name "
                        "with .vsb)")
    p.add_argument("--keep-sprites", metavar="SPRITES",
                   help="also write the extracted sprites to this .sprites file")
    try:
        from vsprite.precompute.cli.extract import add_extract_options
    except ImportError:  # extraction not installed: `make` reports it when run
        add_extract_options = None
    if add_extract_options is not None:
        add_extract_options(p)
    from vsprite.precompute.cli.build import add_build_options

    add_build_options(p)
    p.set_defaults(func=run)


def run(args):
    from pathlib import Path

    from vsprite.cli.stdout import check_output, file_or_stdout, refuse_stdout, result_line
    from vsprite.cli.stdout import shown
    from vsprite.errors import VspriteError
    from vsprite.io import check_output_path
    from vsprite.precompute.cli.build import (build_from_args, check_derived, options_from_args,
                                      summary_line)

    try:
        from vsprite.precompute.cli.extract import extract_from_args
    except ImportError:
        raise VspriteError("vsprite make: sprite extraction is not available in this "
                           "installation") from None
    refuse_stdout("--keep-sprites", args.keep_sprites, "the kept sprites (-o - can carry the "
                  "bundle)")
    video = Path(args.video)
    output = args.output or str(video.with_suffix(".vsb"))
    options_from_args(args)  # bad build options fail before the extraction
    check_output({"VIDEO": video}, output, "a bundle", {"--keep-sprites": args.keep_sprites})
    if args.keep_sprites:
        check_output_path(args.keep_sprites)
    sprites = extract_from_args(args, video)
    if args.keep_sprites:
        from vsprite.precompute.extract import save_sprites

        save_sprites(args.keep_sprites, sprites.meta, sprites.arrays())
    built = build_from_args(args, sprites, source=str(video), command="make")
    check_derived(built.meta, video)
    with file_or_stdout(output, "bundle.vsb") as path:
        built.save(path)
    # The result: stdout (messages go to stderr), unless stdout carries the bundle.
    result_line(summary_line(built, shown(output)), output)
    return 0
