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


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:  # also refuses NaN
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value
