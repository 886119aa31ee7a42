"""Command-line options shared by every command that reads footage."""

from __future__ import annotations


def add_footage_options(parser) -> None:
    """Add ``--start``, ``--end`` and ``--fps`` (an argument group ``footage``).

    The positional input is the caller's. Read the options back with
    :func:`footage_from_args`.
    """
    from engine.cli._types import frame_number, frame_rate

    g = parser.add_argument_group("footage", "input: a video (any format FFmpeg reads), "
                                             "an animated GIF, or a folder of numbered images")
    g.add_argument("--start", type=frame_number, default=None, metavar="FRAME",
                   help="first frame to read (frames count from 0)")
    g.add_argument("--end", type=frame_number, default=None, metavar="FRAME",
                   help="stop before this frame (exclusive)")
    g.add_argument("--fps", type=frame_rate, default=None,
                   help="frame rate of the footage (default: the video's own; 30 for "
                        "image folders)")


def footage_from_args(args, path):
    """Open ``path`` with the options :func:`add_footage_options` added."""
    from ._open import open_footage

    return open_footage(path, start=getattr(args, "start", None), end=getattr(args, "end", None),
                        fps=getattr(args, "fps", None))
