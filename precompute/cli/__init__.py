"""The ``vsprite`` command: every subcommand of precompute and engine."""

from __future__ import annotations

import sys

from engine.cli import ENGINE_COMMANDS, build_parser, dispatch

DESCRIPTION = """\
Turn video of a real animal into a steerable, real-time game character.

typical use:
  vsprite make my_hamster.mp4 -o hamster.vsb    # footage -> sprite bundle
  vsprite play hamster.vsb --control mouse      # the hamster follows the mouse
  vsprite play                                  # the fish that ships with vsprite

run `vsprite COMMAND --help` for the options of one command.
"""

#: Modules defining one subcommand each, in the order `vsprite --help` lists them.
#: The engine's own (play, render) come after make/inspect, before texture/animate.
PRECOMPUTE_COMMANDS = (
    "precompute.cli.synth",
    "precompute.cli.extract",
    "precompute.cli.build",
    "precompute.cli.make",
    "precompute.cli.inspect",
)
OFFLINE_COMMANDS = (
    "precompute.cli.texture",
    "precompute.cli.animate",
)


def main(argv=None) -> int:
    modules = PRECOMPUTE_COMMANDS + ENGINE_COMMANDS + OFFLINE_COMMANDS
    parser = build_parser("vsprite", DESCRIPTION, modules)
    return dispatch(parser, sys.argv[1:] if argv is None else argv, "vsprite")
