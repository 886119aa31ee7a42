"""Command-line options shared by every command that reads footage."""

from __future__ import annotations


def add_footage_options(parser) -> None:
    """Add ``--start``, ``--end`` and ``--fps`` (an argument group ``footage``).

    The positional input is the caller's. Read the options back with
    :func:`footage_from_args`.
    """
    from vsprite.cli.conventions import time_position
    from vsprite.cli.option_types import frame_rate

    g = parser.add_argument_group("footage", "input: a video (any format FFmpeg reads), "
                                             "an animated GIF, or a folder of numbered images")
    g.add_argument("--start", type=time_position, default=None, metavar="TIME",
                   help="where to start reading: seconds (12.5), [HH:]MM:SS.s (1:02.5) "
                        "or a frame number after '#' (#300, frames count from 0)")
    g.add_argument("--end", type=time_position, default=None, metavar="TIME",
                   help="where to stop reading (exclusive), written as --start")
    g.add_argument("--fps", type=frame_rate, default=None,
                   help="frame rate of the footage (default: the video's own; 30 for "
                        "image folders)")


def resolve_range(args, path) -> None:
    """Turn ``args.start``/``args.end`` (seconds, timecodes or ``#FRAME``) into frame
    numbers, at the footage's frame rate (``--fps``, or read from ``path``)."""
    from vsprite.cli.conventions import TimePosition, frame_range

    start, end = getattr(args, "start", None), getattr(args, "end", None)
    if not any(isinstance(v, TimePosition) for v in (start, end)):
        return
    fps = getattr(args, "fps", None)
    if fps is None and any(isinstance(v, TimePosition) and v.frame is None
                           for v in (start, end)):
        from ._open import open_footage

        fps = open_footage(path).fps
    args.start, args.end = frame_range(start, end, fps or 1.0)


def footage_from_args(args, path):
    """Open ``path`` with the options :func:`add_footage_options` added."""
    from ._open import open_footage

    resolve_range(args, path)
    return open_footage(path, start=getattr(args, "start", None), end=getattr(args, "end", None),
                        fps=getattr(args, "fps", None))
