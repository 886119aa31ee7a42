"""The argument parser every subcommand uses: one-line errors, limits in ``--help``."""

from __future__ import annotations

import argparse
import sys


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: ``vsprite X: error: ...``.

    argparse prints the whole usage before its error line; for ``vsprite make``
    that is twenty lines burying the one that matters. ``--help`` still shows it.
    Sub-parsers inherit the class (``add_subparsers`` uses the parent's type).
    """

    def error(self, message: str):
        message = " ".join(str(message).split())
        self.exit(2, f"{self.prog}: error: {message}\n")

    def format_help(self) -> str:
        # The formatter of each parser is chosen where it is made (raw descriptions
        # or not); the limits are added on top of whichever it is.
        base = self.formatter_class
        if not issubclass(base, _LimitsInHelp):
            self.formatter_class = type("LimitsIn" + base.__name__, (_LimitsInHelp, base), {})
        return super().format_help()


class _LimitsInHelp(argparse.HelpFormatter):
    """Appends an option's limits (``type.limits``, see ``_types.bounded``) to its help."""

    def _get_help_string(self, action):
        text = super()._get_help_string(action) or ""
        limits = getattr(action.type, "limits", None)
        if limits and action.help is not argparse.SUPPRESS:
            text = f"{text}; limits {limits}" if text else f"limits {limits}"
        return text


def print_interrupted(prog: str, message: str) -> int:
    print(f"{prog}: interrupted; {message}", file=sys.stderr)
    return 130
