"""`vsprite texture VIDEO -o OUT --mode random|loop|symmetric|hybrid`: video textures."""

from __future__ import annotations

import argparse

HELP = "turn a short clip into an endless one (video textures): random play, loops, " \
       "symmetric or hybrid playback; -o mp4, gif, PNG folder or .vtx"

DESCRIPTION = f"""\
{HELP}.

Compares every pair of frames (L2, as matrix products), filters the distances
with a binomial dynamics window, keeps the good jumps (relative threshold plus
local minima), restricts playback to the largest strongly connected part, and
adds the future cost (value iteration) so that playback never runs into a dead
end. Then, by --mode:

  random     endless random play (Monte Carlo), rendered for --seconds
  loop       the best compound loop of at most --max-length frames, written as
             a clip that loops seamlessly in any video player
  symmetric  play forward and backward, reversing at time-symmetric frames
             (compares only mirrored pairs of frames: much faster)
  hybrid     symmetric playback with the ordinary jumps added at the
             symmetry points

With --save-graph (or an output ending in .vtx) the analysed texture is written
instead, frames included, for the engine to play on a quad in a 3D scene:
  vsprite texture fire.mp4 -o fire.vtx --save-graph --mode loop
  vsprite inspect fire.vtx --plots fire_plots/
"""


def _defaults():
    from vsprite.precompute.texture import TextureOptions

    return TextureOptions()


def register(subparsers):
    from vsprite.cli.option_types import bounded, discount, fraction, seconds, seed
    from vsprite.precompute.footage import add_footage_options

    opts = _defaults()
    p = subparsers.add_parser("texture", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("video", help="the clip (a video file, an animated GIF or a folder of images)")
    p.add_argument("-o", "--output", default=None, metavar="OUT",
                   help="output: .mp4 (or .mov .mkv .avi .webm), .gif, a folder name for "
                        "PNGs, or NAME.vtx with --save-graph; - for standard output (an MP4 "
                        "stream, or the .vtx with --save-graph) (default: beside the input, "
                        "NAME-MODE.mp4, or NAME.vtx with --save-graph)")
    p.add_argument("--mode", choices=("random", "loop", "symmetric", "hybrid"),
                   default="random", help="playback mode (default random)")
    p.add_argument("--save-graph", action="store_true",
                   help="write the analysed texture (frames and graph) as a .vtx file")
    p.add_argument("--seconds", type=seconds, default=None, metavar="S",
                   help="length of the rendered output (default 10 s; loop mode: one "
                        "cycle, or whole cycles covering S seconds)")
    p.add_argument("--seed", type=seed, default=opts.seed,
                   help=f"random seed of the playback (default {opts.seed})")
    add_footage_options(p)

    g = p.add_argument_group("analysis")
    g.add_argument("--window", type=bounded(1, 16, integer=True), default=opts.window, metavar="M",
                   help=f"dynamics window half-width: 1 = C[i->j] = D[i,j-1]/2 + D[i+1,j]/2, "
                        f"larger = binomial weights over 2M frames, better dynamics, fewer "
                        f"jumps (default {opts.window})")
    g.add_argument("--top-k", type=bounded(1, 1000, integer=True), default=opts.top_k, metavar="K",
                   help=f"candidate successors per frame (default {opts.top_k})")
    g.add_argument("--power", "-p", type=bounded(1, 8), default=opts.power, metavar="P",
                   help=f"edge cost is C**P; larger P penalises one bad jump more than "
                        f"several mediocre ones (default {opts.power})")
    g.add_argument("--alpha", type=discount, default=opts.alpha, metavar="A",
                   help=f"discount of the future cost, in (0, 1) (default {opts.alpha})")
    g.add_argument("--sigma", type=bounded(0, 1000, low_open=True),
                   default=opts.sigma, metavar="S",
                   help=f"temperature of exp(-F/sigma), in mean non-zero candidate costs "
                        f"(default {opts.sigma:g})")
    g.add_argument("--keep-ratio", type=bounded(0, 1, low_open=True),
                   default=opts.keep_ratio, metavar="R",
                   help=f"pruning threshold: keep a jump if its probability is at least R "
                        f"times the original successor's (default {opts.keep_ratio})")
    g.add_argument("--local-window", type=bounded(0, 1000, integer=True),
                   default=opts.local_window, metavar="L",
                   help=f"keep only jumps that are the best within +-L frames (default "
                        f"{opts.local_window})")
    g.add_argument("--no-future-cost", action="store_true",
                   help="draw jumps by their own cost only (dead ends are not anticipated)")
    g.add_argument("--no-scc", action="store_true",
                   help="do not restrict playback to the largest strongly connected component")

    g = p.add_argument_group("loops (--mode loop)")
    g.add_argument("--max-length", type=bounded(2, 5000, integer=True),
                   default=opts.max_length, metavar="L",
                   help=f"longest loop, frames (default {opts.max_length})")
    g.add_argument("--loop-candidates", type=bounded(1, 10_000, integer=True),
                   default=opts.loop_candidates, metavar="N",
                   help=f"primitive loops (backward jumps) searched, cheapest first "
                        f"(default {opts.loop_candidates})")

    g = p.add_argument_group("symmetric playback (--mode symmetric, hybrid)")
    g.add_argument("--symmetry-filter", type=bounded(1, 64, integer=True),
                   default=opts.symmetry_filter, metavar="N",
                   help=f"mirrored frame pairs compared around each frame (default "
                        f"{opts.symmetry_filter})")
    g.add_argument("--symmetry-threshold", type=fraction, default=opts.symmetry_threshold,
                   metavar="T", help=f"least symmetry value in [0, 1] of a reversal point "
                                     f"(default {opts.symmetry_threshold})")
    g.add_argument("--symmetry-window", type=bounded(0, 1000, integer=True),
                   default=opts.symmetry_window, metavar="W",
                   help=f"a reversal point is the most symmetric frame within +-W "
                        f"(default {opts.symmetry_window})")
    g.add_argument("--reversal-increment", type=fraction, default=opts.reversal_increment,
                   metavar="X", help=f"a visit lowers a point's reversal probability by X if "
                                     f"it reversed, raises it if not (default "
                                     f"{opts.reversal_increment})")

    g = p.add_argument_group("output")
    g.add_argument("--crossfade", type=bounded(0, 100, integer=True),
                   default=opts.crossfade, metavar="K",
                   help=f"frames blended after a weak jump; 0 = hard cuts (default "
                        f"{opts.crossfade})")
    g.add_argument("--fade-above", type=bounded(0, 1000), default=opts.fade_above, metavar="X",
                   help=f"a jump is weak (cross-faded) if it costs more than X sigma "
                        f"(default {opts.fade_above:g}: every jump)")
    p.set_defaults(func=run)


def options_from_args(args):
    """The :class:`~vsprite.precompute.texture.TextureOptions` of parsed arguments."""
    from vsprite.precompute.texture import TextureOptions

    options = TextureOptions(
        window=args.window, top_k=args.top_k, local_window=args.local_window,
        keep_ratio=args.keep_ratio, sigma=args.sigma, power=args.power, alpha=args.alpha,
        future_cost=not args.no_future_cost, restrict_scc=not args.no_scc,
        symmetry_filter=args.symmetry_filter, symmetry_threshold=args.symmetry_threshold,
        symmetry_window=args.symmetry_window, reversal_increment=args.reversal_increment,
        crossfade=args.crossfade, fade_above=args.fade_above, max_length=args.max_length,
        loop_candidates=args.loop_candidates, seed=args.seed)
    options.check()
    return options


def read_clip(footage, progress: bool | None = None):
    """All frames of an opened clip as one ``(N, H, W, 3)`` uint8 array."""
    import numpy as np
    from vsprite.io import progress as tqdm

    total = footage.frame_count
    frames = [rgb for _, rgb in tqdm(footage.frames(prefetch=8), total=total, desc="reading",
                                     unit="frame", leave=False,
                                     disable=None if progress is None else not progress)]
    if not frames:
        return np.zeros((0, footage.height, footage.width, 3), dtype=np.uint8)
    return np.stack(frames)


def run(args):
    import shlex
    import sys
    from pathlib import Path

    from vsprite.errors import VspriteError
    from vsprite.io import output_kind
    from vsprite.precompute.footage import footage_from_args
    from vsprite.precompute.texture import analyse, build_texture, output_sequence, write_video

    from vsprite.cli.stdout import check_output, file_or_stdout, is_stdout, result_line, shown
    from vsprite.cli.conventions import derived_output

    options = options_from_args(args)
    if args.output is None:
        suffix = ".vtx" if args.save_graph else f"-{args.mode}.mp4"
        args.output = str(derived_output(args.video, suffix))
    output = args.output
    save_graph = args.save_graph or Path(output).suffix.lower() == ".vtx"
    if save_graph:
        if Path(output).suffix.lower() != ".vtx" and not is_stdout(output):
            raise VspriteError(f"{output}: --save-graph writes a video texture; name the "
                               f"output NAME.vtx")
        check_output({"VIDEO": args.video}, output, "a video texture")
    else:  # -o -: a fragmented MP4 on standard output
        check_output({"VIDEO": args.video}, output, "the video",
                     folder=output_kind(output) == "png")

    footage = footage_from_args(args, args.video)
    frames = read_clip(footage)
    name = str(args.video)
    analysis = analyse(frames, footage.fps, args.mode, options, name=name)
    producer = "vsprite " + " ".join(shlex.quote(a) for a in sys.argv[1:]) \
        if sys.argv[1:] else "vsprite texture"
    texture = build_texture(analysis, source=name, producer=producer,
                            frame_offset=footage.start)
    stats = analysis.statistics()
    # The result line: stdout, unless stdout carries the output itself (then stderr).
    if save_graph:
        with file_or_stdout(output, "texture.vtx") as path:
            texture.save(path)
        result_line(f"{shown(output)}: video texture, {stats['frames']} frames, "
                    f"{stats['edges']} edges ({stats['jumps']} jumps), mode {args.mode}"
                    + _mode_note(stats), output)
        return 0
    seq, cyclic = output_sequence(texture, args.seconds, seed=options.seed)
    written = write_video(texture, output, seq, cyclic=cyclic)
    cuts = len(seq.cuts())
    if cyclic and int(seq.frames[0]) != int(seq.frames[-1]) + 1:
        cuts += 1  # the jump from the last frame back to the first
    result_line(f"{shown(output)}: {written} frames ({written / texture.fps:.1f} s at "
                f"{texture.fps:g} fps) from {stats['frames']} source frames, mode "
                f"{args.mode}, {cuts} jumps" + _mode_note(stats), output)
    return 0


def _mode_note(stats) -> str:
    if "loop_length" in stats:
        return (f"; loop of {stats['loop_length']} frames with {stats['loop_jumps']} "
                f"jump(s), cost {stats['loop_cost']:.4g}")
    if "symmetry_points" in stats:
        return f"; {stats['symmetry_points']} reversal points"
    return ""
