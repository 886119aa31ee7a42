"""Argument types shared by every subcommand (argparse ``type=`` callables).

A bad value becomes argparse's usual one-line ``error: argument --x: ...``.
"""

from __future__ import annotations

import argparse


def picture_size(text: str, low: int = 16, high: int = 8192) -> tuple[int, int]:
    """``"1280x720"`` -> ``(1280, 720)``; each side within ``low..high``."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}") from None
    if not (low <= w <= high and low <= h <= high):
        raise argparse.ArgumentTypeError(f"size {text} out of range ({low}..{high} each)")
    return w, h


def footage_size(text: str) -> tuple[int, int]:
    """A synthetic clip's frame size: each side 64..4096."""
    return picture_size(text, 64, 4096)


def _number(text: str, cast, what: str, ok, rule: str):
    """``cast(text)``, or argparse's error ``expected WHAT`` / ``RULE, got TEXT``."""
    try:
        value = cast(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not ok(value):  # comparisons are False for NaN: it is refused too
        raise argparse.ArgumentTypeError(f"{rule}, got {text}")
    return value


def positive_int(text: str) -> int:
    return _number(text, int, "a whole number", lambda v: v >= 1, "must be at least 1")


def positive_float(text: str) -> float:
    return _number(text, float, "a number", lambda v: v > 0, "must be positive")


def nonnegative_float(text: str) -> float:
    return _number(text, float, "a number", lambda v: v >= 0, "must be >= 0")


def frame_number(text: str) -> int:
    """A frame index of the footage (from 0)."""
    return _number(text, int, "a frame number", lambda v: v >= 0, "frame numbers start at 0")


def frame_rate(text: str) -> float:
    return _number(text, float, "frames per second", lambda v: v > 0,
                   "frame rate must be positive")
