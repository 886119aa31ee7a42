"""`vsprite build NAME.sprites -o NAME.vsb`: learn the transition graph and steering tables."""

from __future__ import annotations

import argparse

HELP = "learn which sprite may follow which, and how to steer: .sprites -> .vsb bundle"

DESCRIPTION = f"""\
{HELP}.

Computes the windowed transition cost of every pair of sprites (image, alpha,
velocity and area terms), keeps the best --top-k successors of each sprite, prunes
them against the original transition, keeps the largest strongly connected
component (so no walk dead-ends), and solves the future-cost tables: free play,
one table per compass direction, and the blend-in tables for changing direction.
"""

# Defaults live in vsprite.precompute.graph.BuildOptions (a module without heavy imports);
# the flags read them from there.


def _defaults():
    from vsprite.precompute.costs import CostWeights
    from vsprite.precompute.graph import BuildOptions

    return BuildOptions(), CostWeights()


def _add(parser, *flags, **kwargs):
    """Add an option unless one of its flags is taken (``vsprite make`` shares options)."""
    taken = getattr(parser, "_option_string_actions", {})
    if any(flag in taken for flag in flags):
        return
    parser.add_argument(*flags, **kwargs)


def add_build_options(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``vsprite build`` (all but the input and ``-o``) to ``parser``.

    Options whose flag the parser already has (``--seed`` in ``vsprite make``) are
    shared rather than added twice.
    """
    from vsprite.cli.option_types import bounded, discount, seed, weight

    opts, weights = _defaults()
    group = parser.add_argument_group("build: transition costs")
    _add(group, "--image-weight", type=weight, default=weights.image, metavar="W",
         help=f"weight of the premultiplied RGB difference (default {weights.image})")
    _add(group, "--alpha-weight", type=weight, default=weights.alpha, metavar="W",
         help=f"weight of the alpha (silhouette) difference (default {weights.alpha})")
    _add(group, "--velocity-weight", type=weight, default=weights.velocity, metavar="W",
         help=f"weight of the velocity difference, in typical speeds (default "
              f"{weights.velocity})")
    _add(group, "--area-weight", type=weight, default=weights.area, metavar="W",
         help=f"weight of the relative area difference (default {weights.area})")
    _add(group, "--window", type=bounded(1, 16, integer=True), default=opts.window, metavar="M",
         help=f"dynamics window half-width: 1 = the two-tap C[i->j] = D[i,j-1]/2 + "
              f"D[i+1,j]/2, larger = binomial over 2M frames (default {opts.window})")
    _add(group, "--top-k", type=bounded(1, 1000, integer=True), default=opts.top_k, metavar="K",
         help=f"candidate successors kept per sprite (default {opts.top_k})")
    _add(group, "--exact", action="store_true",
         help="score every pair of sprites at full resolution (the all-pairs product) "
              "instead of a low-dimensional first pass with exact re-ranking: about 7x "
              "slower at 30,000 sprites, the same candidates up to a recall of >= 0.99")
    group = parser.add_argument_group("build: on a Dask cluster (pip install "
                                      "'video-sprites[distributed]')")
    _add(group, "--scheduler", metavar="ADDRESS", default=None,
         help="compute the transition costs on the Dask cluster whose scheduler is at "
              "ADDRESS (tcp://HOST:PORT); the bundle is the same as in-process")
    _add(group, "--workers", type=bounded(1, 1024, integer=True), default=None, metavar="N",
         help="compute the transition costs on a local Dask cluster of N worker processes "
              "(default: in-process, no Dask)")
    group = parser.add_argument_group("build: graph")
    _add(group, "--keep-ratio", type=bounded(0, 1, low_open=True), default=opts.keep_ratio,
         metavar="R",
         help=f"keep a jump if its probability is at least R times the original "
              f"transition's (default {opts.keep_ratio}; smaller keeps more)")
    _add(group, "--local-window", type=bounded(0, 1000, integer=True), default=opts.local_window,
         metavar="L",
         help=f"keep only jumps that are the best within +-L sprites of their run "
              f"(default {opts.local_window})")
    _add(group, "--sigma", type=bounded(0, 1000, low_open=True), default=opts.sigma, metavar="S",
         help=f"temperature of exp(-F/sigma), in mean candidate costs (default "
              f"{opts.sigma})")
    _add(group, "--power", type=bounded(1, 8), default=opts.power, metavar="P",
         help=f"edge cost is C**P; larger P penalises one bad jump more than several "
              f"mediocre ones (default {opts.power})")
    group = parser.add_argument_group("build: steering tables")
    _add(group, "--alpha", type=discount, default=opts.alpha, metavar="A",
         help=f"discount of the future cost, in (0, 1) (default {opts.alpha})")
    _add(group, "--directions", type=bounded(1, 64, integer=True), default=opts.directions,
         metavar="D",
         help=f"compass directions, at k*360/D degrees counter-clockwise from east "
              f"(default {opts.directions})")
    _add(group, "--blend-frames", type=bounded(0, 100, integer=True), default=opts.blend_frames,
         metavar="N",
         help=f"transitions after a change of direction that ignore the direction term "
              f"(default {opts.blend_frames})")
    _add(group, "--delta", type=bounded(0, 1000), default=opts.delta, metavar="X",
         help=f"direction cost per radian of heading error, in mean edge costs "
              f"(default {opts.delta})")
    _add(group, "--still-speed", type=bounded(0, 100), default=opts.still_speed, metavar="F",
         help=f"below F times the median speed a sprite's heading counts less "
              f"(default {opts.still_speed})")
    _add(group, "--tolerance", type=bounded(0, 1, low_open=True), default=opts.tolerance,
         metavar="T",
         help=f"value iteration stops at a Bellman residual of T mean edge costs "
              f"(default {opts.tolerance:g})")
    group = parser.add_argument_group("build: output")
    _add(group, "--seed", type=seed, default=opts.seed,
         help=f"seed of the sample rollouts in the bundle's statistics; the build itself "
              f"is deterministic (default {opts.seed})")
    _add(group, "--compress", action="store_true",
         help="deflate the tiles: about 8x smaller file, about 2x slower to load")


def options_from_args(args):
    """The :class:`~vsprite.precompute.graph.BuildOptions` given by parsed arguments."""
    from vsprite.precompute.costs import CostWeights
    from vsprite.precompute.graph import BuildOptions
    from vsprite.errors import VspriteError

    try:
        weights = CostWeights(image=args.image_weight, alpha=args.alpha_weight,
                              velocity=args.velocity_weight, area=args.area_weight)
    except ValueError as exc:
        raise VspriteError(f"invalid cost weight: {exc}") from None
    options = BuildOptions(
        weights=weights, window=args.window, top_k=args.top_k,
        local_window=args.local_window, keep_ratio=args.keep_ratio, sigma=args.sigma,
        power=args.power, alpha=args.alpha, directions=args.directions,
        blend_frames=args.blend_frames, delta=args.delta, still_speed=args.still_speed,
        tolerance=args.tolerance, seed=args.seed, compress=args.compress,
        exact=getattr(args, "exact", False))
    options.check()
    if options.exact and (getattr(args, "scheduler", None) or getattr(args, "workers", None)):
        raise VspriteError("--exact runs in-process; --scheduler and --workers distribute "
                           "the default candidate stage (leave out --exact)")
    return options


def producer_text(command: str, source) -> str:
    """``"vsprite 0.1.0 build NAME"``: what made a file (its options are in the metadata)."""
    try:
        from importlib.metadata import version

        release = version("video-sprites")
    except Exception:  # not installed (running from a checkout)
        release = "unknown version"
    return f"vsprite {release} {command} {source}"


def build_from_args(args, sprites, source: str | None = None, command: str = "build"):
    """Build a bundle from a :class:`SpriteSet` with the parsed build options.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments holding the options of :func:`add_build_options`.
    sprites : SpriteSet
        Loaded (``vsprite build``) or just extracted (``vsprite make``).
    source : str, optional
        The input's name, for messages and metadata.
    command : str
        The subcommand, for the ``producer`` metadata.

    Returns
    -------
    vsprite.precompute.graph.BuiltBundle
        ``.meta``, ``.arrays``; ``.save(path)`` writes it atomically.
    """
    from vsprite.precompute.graph import build_bundle, cluster

    options = options_from_args(args)
    scheduler, workers = getattr(args, "scheduler", None), getattr(args, "workers", None)
    with cluster(scheduler, workers) as chunks:
        return build_bundle(sprites, options, source=source, map_chunks=chunks,
                            producer=producer_text(command, source or "sprites"))


#: Limits on what a bundle's metadata derives from the .sprites file and the
#: options: a frame rate of 0 or a tile scale of 0 would write a bundle that
#: loads and then divides by zero at play time.
DERIVED_LIMITS = {
    "fps": (0.0, 1000.0),
    "tile_scale": (0.0, 1e6),
    "sigma": (0.0, 1e30),
}


def check_derived(meta: dict, source) -> None:
    """Refuse, in one line, a build whose derived values are not finite and sane.

    ``meta`` is the bundle's metadata (or the .sprites file's, before the build);
    ``source`` names the input file in the message.
    """
    import math

    from vsprite.errors import VspriteError

    for key, (low, high) in DERIVED_LIMITS.items():
        if key not in meta:
            continue
        value = meta[key]
        if not isinstance(value, (int, float)) or isinstance(value, bool) \
                or not math.isfinite(value) or not low < value <= high:
            raise VspriteError(f"{source}: {key} = {value!r} is not usable (must be in "
                               f"({low:g}, {high:g}])")
    for key in ("delta", "still_speed", "alpha", "p"):
        value = meta.get(key)
        if isinstance(value, float) and not math.isfinite(value):
            raise VspriteError(f"{source}: the build derived {key} = {value!r}; the input or "
                               f"the options are out of range")


def summary_line(built, path) -> str:
    stats = built.meta["stats"]
    return (f"{path}: {stats['sprites']} sprites ({100 * stats['scc_fraction']:.0f}% of "
            f"{stats['sprites_in']} kept), {stats['edges']} edges, "
            f"{stats['mean_successors']:.1f} successors per sprite")


def register(subparsers):
    p = subparsers.add_parser("build", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sprites", help="a .sprites file from `vsprite extract`")
    p.add_argument("-o", "--output", metavar="VSB",
                   help="output bundle, or - for standard output (default: the input name "
                        "with .vsb)")
    add_build_options(p)
    p.set_defaults(func=run)


def run(args):
    from pathlib import Path

    from vsprite.cli.stdout import check_output, file_or_stdout, result_line, shown
    from vsprite.precompute.extract import load_sprites

    source = Path(args.sprites)
    output = args.output or str(source.with_suffix(".vsb"))
    options_from_args(args)  # bad options fail before any work
    check_output({"SPRITES": source}, output, "a bundle")
    sprites = load_sprites(source)
    check_derived(sprites.meta, source)
    built = build_from_args(args, sprites, source=str(source))
    check_derived(built.meta, source)
    with file_or_stdout(output, "bundle.vsb") as path:
        built.save(path)
    # The result: stdout (messages go to stderr), unless stdout carries the bundle.
    result_line(summary_line(built, shown(output)), output)
    return 0
