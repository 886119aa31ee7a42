"""Every numeric option of every subcommand is bounded: finite, inside limits that keep
memory and time in check, documented in --help, and refused in argparse's one line.

The options are collected from the real parser, so a new option (or a new
subcommand) with a bare ``type=int`` or ``type=float`` fails here.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from vsprite.cli import ENGINE_COMMANDS, build_parser
from vsprite.precompute.cli import OFFLINE_COMMANDS, PRECOMPUTE_COMMANDS


def _parser():
    return build_parser("vsprite", "", PRECOMPUTE_COMMANDS + ENGINE_COMMANDS + OFFLINE_COMMANDS)


def _subcommands(parser, words=()):
    """``(words, parser)`` of every leaf subcommand (``synth fishtank`` included)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if words and not subs:
        yield words, parser
    for action in subs:
        for name, sub in action.choices.items():
            yield from _subcommands(sub, words + (name,))


def _base_argv(words, parser):
    """A command line the parser accepts: a word for each positional, -o if required."""
    argv = list(words)
    for action in parser._actions:
        if not action.option_strings and not isinstance(action, argparse._SubParsersAction):
            argv.append("input.bin")
        elif action.required:
            argv += [action.option_strings[0], "output.mp4"]
    return argv


def _numeric_options():
    out = []
    for words, parser in _subcommands(_parser()):
        for action in parser._actions:
            if action.option_strings and action.type is not None:
                out.append(pytest.param(words, action.option_strings[0],
                                        id=" ".join(words) + " " + action.option_strings[0]))
    return out


NUMERIC = _numeric_options()


def _find(words, option):
    for w, parser in _subcommands(_parser()):
        if w == words:
            return parser, next(a for a in parser._actions if option in a.option_strings)
    raise LookupError(words)


def _out_of_range(t):
    """Values just outside the limits of a bounded type, and the non-finite ones."""
    values = ["nan", "inf", "-inf", "1e400"]
    if t.low is not None:
        values.append(str(t.low if t.low_open else (t.low - 1 if t.integer else
                                                   t.low - abs(t.low) * 0.01 - 1e-3)))
    if t.high is not None:
        values.append(str(t.high if t.high_open else (t.high + 1 if t.integer else
                                                     t.high * 1.01 + 1e-3)))
    if t.integer:
        values.append("1.5")
    return values


def _within(t):
    """Values at (or, for open limits, just inside) the limits."""
    values = []
    if t.low is not None and not t.low_open:
        values.append(str(t.low))
    if t.high is not None and not t.high_open:
        values.append(str(t.high))
    if t.low is not None and t.high is not None and not t.integer:
        values.append(str((t.low + t.high) / 2))
    return values


def test_every_subcommand_is_covered():
    commands = {words[0] for words, _ in _subcommands(_parser())}
    assert commands >= {"synth", "extract", "build", "make", "inspect", "play", "render",
                        "texture", "animate"}
    assert len(NUMERIC) > 80


@pytest.mark.parametrize("words, option", NUMERIC)
def test_numeric_option_is_bounded_and_documented(words, option, capsys):
    parser, action = _find(words, option)
    t = action.type
    if t.__name__ in ("picture_size", "footage_size"):
        values, good = ["0x0", "100000x100", "nanxnan", "axb"], []
    else:
        assert hasattr(t, "limits") and hasattr(t, "low"), (
            f"{' '.join(words)} {option} uses type={getattr(t, '__name__', t)}; use a bounded "
            f"type from vsprite.cli.option_types")
        # A limit on each side: an option that can cost memory or time has an upper one.
        assert t.high is not None, f"{option} has no upper limit"
        values, good = _out_of_range(t), _within(t)
    base = _base_argv(words, parser)
    root = _parser()
    for value in values:
        with pytest.raises(SystemExit) as exc:
            root.parse_args(base + [f"{option}={value}"])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        lines = err.splitlines()
        assert len(lines) == 1, err  # no usage block: one line
        assert lines[0].startswith(f"vsprite {' '.join(words)}: error: argument "), lines[0]
        assert option in lines[0]
    for value in good:
        root.parse_args(base + [f"{option}={value}"])
    help_text = " ".join(parser.format_help().split())
    assert f"limits {t.limits}" in help_text, f"{option}: limits not in --help"


@pytest.mark.parametrize("argv, needle", [
    (["render", "--count", "1000000000"], "argument --count: must be in 1..100000"),
    (["texture", "in.mp4", "-o", "out.mp4", "--seconds", "1e9"], "argument --seconds"),
    (["texture", "in.mp4", "-o", "out.mp4", "--fps", "0"], "argument --fps"),
    (["synth", "fishtank", "-o", "t.mp4", "--fps", "0"], "argument --fps"),
    (["synth", "fishtank", "-o", "t.mp4", "--fps", "nan"], "argument --fps"),
    (["make", "in.mp4", "--tile", "-1"], "argument --tile"),
    (["build", "in.sprites", "--sigma", "inf"], "argument --sigma"),
    (["build", "in.sprites", "--power", "inf"], "argument --power"),
])
def test_the_reported_command_lines_are_one_line(tmp_path, argv, needle):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[3])}
    result = subprocess.run([sys.executable, "-m", "vsprite.precompute", *argv], cwd=tmp_path,
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and needle in result.stderr, result.stderr
    assert list(tmp_path.iterdir()) == []
