"""The ``vsprite`` command: every subcommand of precompute and engine."""

from __future__ import annotations

import sys

# No import of engine (numpy, a tenth of a second) at module level: the console
# script imports this module before main() runs, and a Ctrl-C during an import
# there would be a traceback. main() does the imports where Ctrl-C is handled.

DESCRIPTION = """\
Turn video of a real animal into a steerable, real-time game character.

typical use:
  vsprite make my_hamster.mp4 -o hamster.vsb    # footage -> sprite bundle
  vsprite play hamster.vsb --control mouse      # the hamster follows the mouse
  vsprite play                                  # the fish that ships with vsprite

run `vsprite COMMAND --help` for the options of one command. Every command takes
-q (no progress or notes), --version, and an optional -o named after its input.
"""

#: Modules defining one subcommand each, in the order `vsprite --help` lists them.
#: The engine's own (play, render) come after make/inspect, before texture/animate.
PRECOMPUTE_COMMANDS = (
    "vsprite.precompute.cli.synth",
    "vsprite.precompute.cli.extract",
    "vsprite.precompute.cli.build",
    "vsprite.precompute.cli.make",
    "vsprite.precompute.cli.inspect",
)
OFFLINE_COMMANDS = (
    "vsprite.precompute.cli.texture",
    "vsprite.precompute.cli.animate",
)


def make_parser():
    """The ``vsprite`` parser with every subcommand (tests walk it for the conventions)."""
    from vsprite.cli import ENGINE_COMMANDS, build_parser

    modules = PRECOMPUTE_COMMANDS + ENGINE_COMMANDS + OFFLINE_COMMANDS
    return build_parser("vsprite", DESCRIPTION, modules)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    with _StartupInterrupt() as startup:
        parser = make_parser()
    if startup.interrupted:
        print("vsprite: interrupted; nothing was written", file=sys.stderr)
        return 130
    from vsprite.cli import dispatch

    return dispatch(parser, argv, "vsprite")


class _StartupInterrupt:
    """Ctrl-C while the imports run (numpy, numba: a second or more on a cold start)
    is noted, whatever it surfaces as: a KeyboardInterrupt, or an ImportError of the
    extension module whose import it cut short (numpy's do that)."""

    def __init__(self):
        self.interrupted = False

    def _on_sigint(self, signum, frame):
        self.interrupted = True
        raise KeyboardInterrupt

    def __enter__(self):
        import signal

        self._previous = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, kind, exc, tb):
        import signal

        signal.signal(signal.SIGINT, self._previous)
        if kind is not None and (self.interrupted or issubclass(kind, KeyboardInterrupt)):
            self.interrupted = True
            return True  # swallowed: main() says so in one line
        return False
