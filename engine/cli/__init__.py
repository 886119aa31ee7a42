"""The engine's subcommands (``play``, ``render``), usable without ``precompute``.

``vsprite`` (in ``vsprite.precompute.cli``) registers these next to the precompute ones;
``python -m vsprite`` offers them alone, for a game that ships only the runtime.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ._parser import OneLineParser, print_interrupted
from ._run import (EXIT_INTERRUPTED, EXIT_SYSTEM_ERROR, report_fault, run_command,
                   settle_stdout)
from ..io import STDOUT_NAME

#: Modules defining one subcommand each: ``register(subparsers)`` adds a parser
#: whose default ``func`` runs it. Keep imports in these modules cheap.
ENGINE_COMMANDS = (
    "vsprite.cli.play",
    "vsprite.cli.render",
)


def run_script(main, prog: str | None = None):
    """Run a script's ``main()`` the way vsprite's commands run: a
    :class:`~vsprite.VspriteError` (a bad bundle, no display ...) prints
    ``prog: error: MESSAGE`` and exits 2, Ctrl-C prints one line and exits 130,
    with no traceback. ``prog`` defaults to the script's file name::

        if __name__ == "__main__":
            vsprite.run_script(main)
    """
    from pathlib import Path

    prog = Path(sys.argv[0]).stem if prog is None else prog
    sys.exit(run_command(lambda _args: main(), None, prog=prog))


def add_commands(subparsers, modules) -> None:
    for name in modules:
        importlib.import_module(name).register(subparsers)


def build_parser(prog: str, description: str, modules) -> argparse.ArgumentParser:
    parser = OneLineParser(prog=prog, description=description,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    add_commands(sub, modules)
    # One set of conventions for all: every subcommand gets --version and -q here,
    # so a new one cannot miss them (tests/engine/cli/test_conventions.py checks).
    from .conventions import VersionAction, add_common_options, command_parsers

    parser.add_argument("--version", action=VersionAction)
    for name, command in command_parsers(parser):
        add_common_options(command)
        command.set_defaults(command_name=name)
    return parser


def dispatch(parser: argparse.ArgumentParser, argv, prog: str) -> int:
    try:
        args, extras = parser.parse_known_args(argv)
        if extras:
            # argparse reports these from the top parser ("vsprite: error:"); every
            # other option error names the subcommand, so this one does too.
            from .conventions import command_parsers

            commands = dict(command_parsers(parser))
            owner = commands.get(getattr(args, "command_name", None), parser)
            owner.error(f"unrecognized arguments: {' '.join(extras)}")
    except KeyboardInterrupt:  # e.g. while a sub-parser's defaults import numpy
        print_interrupted(prog, "nothing was written")
        return EXIT_INTERRUPTED
    except SystemExit as exc:  # a bad option (its line is printed) or --help:
        # main() returns the exit status rather than raising, for callers in Python.
        # --help and --version have printed: flushed here, so that a full or closed
        # standard output is one line too, not Python's complaint at exit.
        fault = _flush_stdout(prog)
        if fault is not None:
            return fault
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except OSError as exc:  # --version or --help printing to a full or closed stdout
        return _fault(exc, prog)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0
    from .conventions import apply_common_options

    apply_common_options(args)
    # Errors of the run read like argparse's: "vsprite make: error: ...".
    name = getattr(args, "command_name", None)
    return run_command(func, args, prog=f"{prog} {name}" if name else prog)


def _flush_stdout(prog: str) -> int | None:
    """Flush standard output; on a fault of the system, its one line and exit status."""
    try:
        if sys.stdout is not None:
            sys.stdout.flush()
    except OSError as exc:
        return _fault(exc, prog)
    return None


def _fault(exc: OSError, prog: str) -> int:
    """A fault of the system while the options were parsed (``--version > /dev/full``):
    one line, as :func:`run_command` gives one during the work."""
    if exc.errno is None:  # raised by Python code, not the system: a bug
        raise exc
    # Parsing only prints: a write error that names no file is standard output's.
    exc.filename = exc.filename or STDOUT_NAME
    report_fault(exc, prog)
    settle_stdout(True)
    return EXIT_SYSTEM_ERROR


def main(argv=None) -> int:
    return run_main(lambda: build_parser("python -m vsprite", "Play and render vsprite "
                                         "bundles.", ENGINE_COMMANDS),
                    sys.argv[1:] if argv is None else argv, "vsprite")


def run_main(make_parser, argv, prog: str) -> int:
    """Build the parser (each subcommand imports what its options need) and dispatch.

    Ctrl-C while the imports run (numpy, numba: a second or more on a cold start) is
    one line and exit 130, like Ctrl-C during the work itself.
    """
    try:
        parser = make_parser()
    except KeyboardInterrupt:
        print_interrupted(prog, "nothing was written")
        return EXIT_INTERRUPTED
    return dispatch(parser, argv, prog)
