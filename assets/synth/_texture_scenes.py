"""``vsprite synth pendulum|periodic|backforth``: the clips with known structure for
video textures. Cheap to import (the rendering loads when a scene runs)."""

from __future__ import annotations

from vsprite.cli.option_types import bounded, footage_size, output_fps, positive_int, seed

#: These clips are made in memory before they are written: frames x height x width
#: x 3 bytes stay under this.
MAX_CLIP_BYTES = 2 * 2**30


def _common(p, frames: int, size: str, fps: float) -> None:
    p.add_argument("--frames", type=bounded(1, 10_000, integer=True), default=frames,
                   help=f"number of frames (default {frames}; frames x width x height x 3 "
                        f"must stay under 2 GiB)")
    p.add_argument("--size", type=footage_size, default=tuple(int(v) for v in size.split("x")),
                   metavar="WxH", help=f"frame size (default {size})")
    p.add_argument("--fps", type=output_fps, default=fps, help=f"frame rate (default {fps:g})")
    p.add_argument("--noise", type=bounded(0, 255), default=None,
                   help="sensor noise, grey levels (default: the scene's)")
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")


def _check_memory(args) -> None:
    from vsprite.errors import VspriteError

    w, h = args.size
    if args.frames * w * h * 3 > MAX_CLIP_BYTES:
        raise VspriteError(f"--frames {args.frames} at {w}x{h} would need "
                           f"{args.frames * w * h * 3 / 2**30:.1f} GiB in memory (at most "
                           f"{MAX_CLIP_BYTES / 2**30:g}); use fewer frames or a smaller size")


def pendulum_arguments(p) -> None:
    _common(p, 288, "160x120", 24.0)
    p.add_argument("--period", type=positive_int, default=24,
                   help="swing period, frames (default 24)")
    p.add_argument("--swing", type=positive_int, default=216,
                   help="frames of full swinging before it slows (default 216)")
    p.add_argument("--decay", type=positive_int, default=24,
                   help="frames over which it comes to rest (default 24)")


def periodic_arguments(p) -> None:
    _common(p, 160, "160x120", 24.0)
    p.add_argument("--period", type=positive_int, default=16, help="period, frames (default 16)")


def backforth_arguments(p) -> None:
    _common(p, 200, "160x120", 24.0)


def _noise(args, default):
    return default if args.noise is None else args.noise


def write_pendulum(args):
    from ._pendulum import pendulum_clip

    _check_memory(args)
    clip = pendulum_clip(frames=args.frames, size=args.size, period=args.period,
                         swing=args.swing, decay=args.decay, noise=_noise(args, 2.0),
                         fps=args.fps, seed=args.seed)
    return clip.write(args.output, progress=True)


def write_periodic(args):
    from ._periodic import periodic_clip

    _check_memory(args)
    clip = periodic_clip(frames=args.frames, size=args.size, period=args.period,
                         noise=_noise(args, 3.0), fps=args.fps, seed=args.seed)
    return clip.write(args.output, progress=True)


def write_backforth(args):
    from ._backforth import backforth_clip

    _check_memory(args)
    clip = backforth_clip(frames=args.frames, size=args.size, noise=_noise(args, 2.0),
                          fps=args.fps, seed=args.seed)
    return clip.write(args.output, progress=True)
