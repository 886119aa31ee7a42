"""`vsprite extract VIDEO -o NAME.sprites`: cut the creature out of every frame.

``add_extract_options`` and ``extract_from_args`` are shared with ``vsprite make``
(extract and build in one go).
"""

from __future__ import annotations

HELP = "footage -> .sprites: alpha-matted, perspective-corrected sprites with velocities"

DESCRIPTION = """\
Cut the moving creature(s) out of footage filmed by a fixed camera and write
alpha-matted tiles with depth and velocity (the input of `vsprite build`).

The background is the per-pixel median of a subsample of frames by default;
pixels farther than a threshold from it (automatic: 4x the local noise level)
are foreground. Masks are cleaned (opening, closing, holes filled), creatures
are tracked by position, and a run of consecutive sprites ends where a creature
touches the border, merges with another, or disappears.
"""


def add_extract_options(parser) -> None:
    """Add every extraction option, the footage options included.

    Not added: the positional input and ``-o`` (each command has its own).
    """
    from vsprite.cli.option_types import bounded, positive_float, positive_int
    from vsprite.precompute.footage import add_footage_options

    add_footage_options(parser)
    g = parser.add_argument_group("extraction")
    g.add_argument("--background", default="median", metavar="MODEL",
                   help="median (default: per-pixel median of a subsample), running (running "
                        "median, for slow lighting drift), an image file of the empty scene, "
                        "or a key colour such as '#00ff00'")
    g.add_argument("--threshold", type=bounded(0, 442, low_open=True), default=None,
                   help="colour distance (0..441) above which a pixel is foreground "
                        "(default: automatic, 4x the local noise level)")
    g.add_argument("--objects", type=bounded(1, 64, integer=True), default=1, metavar="N",
                   help="creatures to track at once (default 1)")
    g.add_argument("--min-area", type=positive_float, default=None, metavar="PX",
                   help="smallest blob kept, in pixels (default 0.05%% of the frame, >= 30)")
    g.add_argument("--tile", type=bounded(8, 1024, integer=True), default=64, metavar="PX",
                   help="tile size in pixels (default 64)")
    g.add_argument("--plane", choices=("auto", "image", "ground"), default="auto",
                   help="motion plane: auto (default: a floor when the creatures grow "
                        "towards the bottom of the picture or walk on one line, else a "
                        "side view; prints why), image (side view) or ground (a floor "
                        "seen at an angle: depth from the row of the feet)")
    g.add_argument("--depth-cue", choices=("area", "row", "fused"), default=None,
                   help="depth from 1/sqrt(area), from the image row of the lowest point, or "
                        "both fused (default: area for --plane image, row for ground)")
    g.add_argument("--horizon", type=bounded(-1e5, 1e5), default=None, metavar="ROW",
                   help="horizon row for the row cue (default: fitted from the footage)")
    g.add_argument("--fov", type=bounded(1, 179, low_open=True, high_open=True), default=60.0,
                   metavar="DEG",
                   help="horizontal field of view, for the ground plane's forward axis "
                        "(default 60)")
    g.add_argument("--feather", type=bounded(0, 64), default=1.0, metavar="PX",
                   help="softness of the alpha edge, px (default 1)")
    g.add_argument("--min-run", type=positive_int, default=4, metavar="N",
                   help="drop runs shorter than N frames (default 4)")
    g.add_argument("--mirror", action="store_true",
                   help="add horizontally mirrored sprites (velocity x negated) as extra runs")
    g.add_argument("--shadows", choices=("remove", "keep"), default="remove",
                   help="remove (default: cast shadows on the background, darker with the "
                        "same colour, stay out of the matte; colour footage) or keep")
    g.add_argument("--matte", choices=("threshold", "graphcut"), default="threshold",
                   help="threshold (default) or graphcut: refine each mask with a min cut "
                        "(needs PyMaxflow; about 3 ms more per creature and frame)")


def extract_options(args) -> dict:
    """The extraction options of ``args`` as a JSON-able dict (for the file's metadata)."""
    names = ("start", "end", "fps", "background", "threshold", "objects", "min_area", "tile",
             "plane", "depth_cue", "horizon", "fov", "feather", "min_run", "mirror",
             "shadows", "matte")
    return {n: getattr(args, n, None) for n in names}


def extract_from_args(args, input_path):
    """Run extraction with the options of :func:`add_extract_options`.

    Shows progress bars and prints the closing summary to stderr; returns the
    :class:`~vsprite.precompute.extract.SpriteSet` without writing it.
    """
    import sys

    from vsprite.io import note
    from vsprite.precompute.extract import extract_sprites
    from vsprite.precompute.footage import resolve_range

    resolve_range(args, input_path)  # --start 12.5 / 1:02 / #300 -> frame numbers
    options = extract_options(args)
    sprites = extract_sprites(
        input_path, background=args.background, threshold=args.threshold,
        objects=args.objects, min_area=args.min_area, tile=args.tile, plane=args.plane,
        depth_cue=args.depth_cue, horizon=args.horizon, fov=args.fov, feather=args.feather,
        mirror=args.mirror, min_run=args.min_run, shadows=args.shadows, matte=args.matte,
        start=args.start, end=args.end,
        fps=args.fps, progress=True, options=options,
        producer=f"vsprite extract {input_path}")
    mirrored = int(sprites.meta.get("mirrored_sprites", 0))
    if str(sprites.meta.get("plane_evidence", "")).startswith("--plane auto"):
        note(sprites.meta["plane_evidence"])
    note(sprites.stats.summary(mirrored))
    from vsprite.precompute.extract import quality_warnings

    for line in quality_warnings(sprites):
        print(f"vsprite: warning: {line}", file=sys.stderr)
    return sprites


def register(subparsers):
    import argparse

    p = subparsers.add_parser("extract", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", help="video file, animated GIF, or folder of numbered images")
    p.add_argument("-o", "--output", default=None, metavar="NAME.sprites",
                   help="output sprites file, or - for standard output (default: the input "
                        "name with .sprites, beside it)")
    add_extract_options(p)
    p.set_defaults(func=run)


def run(args):
    from vsprite.cli.stdout import check_output, file_or_stdout, result_line, shown
    from vsprite.cli.conventions import derived_output
    from vsprite.precompute.extract import save_sprites

    if args.output is None:
        args.output = str(derived_output(args.input, ".sprites"))
    check_output({"VIDEO": args.input}, args.output, "a .sprites file")  # before the work
    sprites = extract_from_args(args, args.input)
    with file_or_stdout(args.output, "sprites.sprites") as path:
        save_sprites(path, sprites.meta, sprites.arrays())
    result_line(f"wrote {shown(args.output)}", args.output)
    return 0
