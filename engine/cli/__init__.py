"""The engine's subcommands (``play``, ``render``), usable without ``precompute``.

``vsprite`` (in ``precompute.cli``) registers these next to the precompute ones;
``python -m engine`` offers them alone, for a game that ships only the runtime.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ._run import run_command

#: Modules defining one subcommand each: ``register(subparsers)`` adds a parser
#: whose default ``func`` runs it. Keep imports in these modules cheap.
ENGINE_COMMANDS = (
    "engine.cli.play",
    "engine.cli.render",
)


def add_commands(subparsers, modules) -> None:
    for name in modules:
        importlib.import_module(name).register(subparsers)


def build_parser(prog: str, description: str, modules) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    add_commands(sub, modules)
    return parser


def dispatch(parser: argparse.ArgumentParser, argv, prog: str) -> int:
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0
    return run_command(func, args, prog=prog)


def main(argv=None) -> int:
    parser = build_parser("python -m engine", "Play and render vsprite bundles.",
                          ENGINE_COMMANDS)
    return dispatch(parser, sys.argv[1:] if argv is None else argv, "vsprite")
