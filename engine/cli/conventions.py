"""The conventions every ``vsprite`` subcommand holds, in one place.

* ``--version`` and ``-q/--quiet`` on every subcommand (:func:`add_common_options`,
  added by :func:`vsprite.cli.build_parser` to each one, so none can miss them);
* ``-o`` optional, its default derived from the input's name (:func:`derived_output`);
* ``default`` wherever a bundle is read (:func:`bundle_file`);
* results (what was written, a report) on stdout, messages (progress, notes,
  warnings) on stderr (:func:`result`, :func:`vsprite.io.note`);
* times as seconds, ``[HH:]MM:SS[.s]`` or ``#FRAME`` (:func:`time_position`).

Errors are one line ``vsprite CMD: error: ...`` (argparse, see ``_parser``) or
``vsprite: error: ...`` (:func:`vsprite.cli._run.run_command`).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

#: Where ``vsprite play`` writes what it writes without being asked for a path
#: (F12 screenshots, the headless clip without a display), unless
#: ``VSPRITE_OUTPUT_DIR`` says otherwise: the current folder, printed in full.
OUTPUT_DIR_VARIABLE = "VSPRITE_OUTPUT_DIR"


def version_text() -> str:
    try:
        from importlib.metadata import version

        release = version("video-sprites")
    except Exception:  # running from a checkout that was never installed
        release = "unknown version"
    return f"vsprite {release}"


class VersionAction(argparse.Action):
    """``--version``: the version is looked up when asked for (importlib.metadata
    costs tens of milliseconds at every start otherwise)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print the version and exit"):
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0,
                         help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())  # stdout, as argparse's own version action
        parser.exit(0)


def add_common_options(parser: argparse.ArgumentParser) -> None:
    """``--version`` and ``-q/--quiet``, unless the parser has them already."""
    taken = parser._option_string_actions
    if "--version" not in taken:
        parser.add_argument("--version", action=VersionAction)
    if "-q" not in taken and "--quiet" not in taken:
        parser.add_argument("-q", "--quiet", action="store_true",
                            help="no progress bars or notes on stderr (results, warnings "
                                 "and errors still print)")


def command_parsers(parser: argparse.ArgumentParser, prefix: str = ""):
    """``[(name, parser)]`` for every runnable subcommand under ``parser``, nested
    ones (``synth fishtank``) included: the leaves that parse a command line."""
    found = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            seen = set()
            for name, sub in action.choices.items():
                if id(sub) in seen:  # an alias
                    continue
                seen.add(id(sub))
                full = f"{prefix} {name}".strip()
                nested = command_parsers(sub, full)
                found.extend(nested if nested else [(full, sub)])
    return found


def apply_common_options(args) -> None:
    """Act on the common options before the command runs."""
    from ..io import compile_notice, set_quiet

    set_quiet(bool(getattr(args, "quiet", False)))
    compile_notice()


def result(message: str) -> None:
    """A result line (what was written, a summary): stdout, even with ``-q``."""
    print(message, flush=True)


def is_default_bundle(name) -> bool:
    return name is None or str(name) == "default"


def bundle_file(name) -> Path:
    """A bundle argument as a path: ``default`` (or none) is the fish that ships."""
    from ..bundle import default_bundle_path

    return default_bundle_path() if is_default_bundle(name) else Path(name)


def derived_output(source, suffix: str, here: bool = False) -> Path:
    """The default ``-o``: the input's name with ``suffix``.

    Beside the input (``clips/hamster.mp4`` -> ``clips/hamster.vsb``), or in the
    current folder with ``here`` (outputs made from ``default`` or a scene name).
    A folder of images names the output after the folder.
    """
    source = Path(os.path.normpath(str(source)))
    name = (source.name if source.is_dir() else source.stem) or "vsprite"
    folder = Path(".") if here else source.parent
    return folder / f"{name}{suffix}"


def output_dir() -> Path:
    """The folder for outputs nobody named (screenshots, the no-display clip):
    ``$VSPRITE_OUTPUT_DIR`` if set, else the current folder; always absolute."""
    return Path(os.environ.get(OUTPUT_DIR_VARIABLE) or os.getcwd()).absolute()


class TimePosition:
    """A point in footage: ``seconds`` or ``frame`` (one of them is set)."""

    __slots__ = ("seconds", "frame", "text")

    def __init__(self, seconds=None, frame=None, text=""):
        self.seconds, self.frame, self.text = seconds, frame, text

    def to_frame(self, fps: float) -> int:
        if self.frame is not None:
            return self.frame
        return int(round(self.seconds * float(fps)))

    def __repr__(self):
        return f"TimePosition({self.text!r})"


#: Longest footage position accepted: a day.
_MAX_SECONDS = 86_400.0


def time_position(text: str) -> TimePosition:
    """``--start``/``--end``: ``12.5`` (seconds), ``1:02.5`` or ``00:01:02.5``
    (``[HH:]MM:SS.s``, as FFmpeg's ``-ss``), or ``#300`` (frame 300, counting from 0)."""
    from .option_types import frame_number

    raw = text.strip()
    if raw.startswith("#"):
        return TimePosition(frame=frame_number(raw[1:]), text=raw)
    parts = raw.split(":")
    if len(parts) > 3:
        raise argparse.ArgumentTypeError(f"expected seconds, [HH:]MM:SS.s or #FRAME, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected seconds (12.5), [HH:]MM:SS.s (1:02.5) or #FRAME (#300), "
            f"got {text!r}") from None
    if len(values) > 1 and not all(0 <= v < 60 for v in values[1:]):
        raise argparse.ArgumentTypeError(f"minutes and seconds must be 0..59.99, got {text!r}")
    seconds = 0.0
    for v in values:
        seconds = seconds * 60 + v
    if not math.isfinite(seconds) or seconds < 0 or seconds > _MAX_SECONDS:
        raise argparse.ArgumentTypeError(f"must be in [0, {_MAX_SECONDS:.0f}] seconds, "
                                         f"got {text}")
    return TimePosition(seconds=seconds, text=raw)


time_position.limits = "[0, 86400] s, or #0..#100000000"
# The limits as numbers, as :func:`vsprite.cli.option_types.bounded` gives them (for tests).
time_position.low, time_position.high = 0.0, _MAX_SECONDS
time_position.low_open = time_position.high_open = time_position.integer = False


def frame_range(start, end, fps: float):
    """``(start, end)`` as frame numbers (``None`` kept) at ``fps``."""
    def one(value):
        if value is None or isinstance(value, int):
            return value
        return value.to_frame(fps)

    return one(start), one(end)


def stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False
