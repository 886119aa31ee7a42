"""Argument types shared by every subcommand (argparse ``type=`` callables).

A bad value becomes argparse's usual one-line ``error: argument --x: ...``.

Every numeric option goes through :func:`bounded` (or one of the shortcuts built
on it): the value must be finite and inside limits chosen so that no option can
make memory or time explode (``--count 1000000000``, ``--seconds 1e9``). Each
type carries its limits as ``.limits`` text; the ``--help`` formatter of
:mod:`vsprite.cli` appends that text to the option's help, so the limits shown are
always the ones enforced.
"""

from __future__ import annotations

import argparse
import math

from ..limits import SEED, Limit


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


picture_size.limits = "each side 16..8192"


def footage_size(text: str) -> tuple[int, int]:
    """A synthetic clip's frame size: each side 64..4096."""
    return picture_size(text, 64, 4096)


footage_size.limits = "each side 64..4096"


def _fmt(value) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e9:
        return str(int(value))
    return f"{value:g}" if isinstance(value, float) else str(value)


def _limits_text(low, high, low_open: bool, high_open: bool, integer: bool) -> str:
    """``"1..1024"``, ``"(0, 1000]"``, ``"> 0"``: the limits as --help and errors show them."""
    if integer:
        lo = None if low is None else (low + 1 if low_open else low)
        hi = None if high is None else (high - 1 if high_open else high)
        if lo is not None and hi is not None:
            return f"{lo}..{hi}"
        return f">= {lo}" if lo is not None else f"<= {hi}"
    if low is not None and high is not None:
        return f"{'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {_fmt(low)}"
    if high is not None:
        return f"{'<' if high_open else '<='} {_fmt(high)}"
    return "finite"


def _rule(limits: str) -> str:
    return limits if limits[0] in "<>" or limits == "finite" else f"in {limits}"


def bounded(low=None, high=None, *, integer: bool = False, low_open: bool = False,
            high_open: bool = False, name: str | None = None):
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` if ``low_open``).

    Parameters
    ----------
    low, high : number or None
        The limits; ``None`` leaves that side open (``high=None`` is only for values
        that cannot cost memory or time).
    integer : bool
        Parse a whole number (``int``) instead of a ``float``.
    low_open, high_open : bool
        Exclude ``low`` (``fps > 0``) or ``high`` (a discount ``alpha < 1``) itself.
    name : str, optional
        The function's name, for argparse messages and tests.

    NaN and infinities are refused whatever the limits: comparisons with NaN are
    false, and ``inf`` would pass a one-sided bound.
    """
    cast, what = (int, "a whole number") if integer else (float, "a number")
    limits = _limits_text(low, high, low_open, high_open, integer)

    def parse(text: str):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        ok = math.isfinite(value)
        if ok and low is not None:
            ok = value > low if low_open else value >= low
        if ok and high is not None:
            ok = value < high if high_open else value <= high
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {_rule(limits)}, got {text}")
        return value

    parse.__name__ = name or ("int" if integer else "float")
    parse.limits = limits
    # For tests and tools: the limits as numbers.
    parse.low, parse.high, parse.low_open, parse.high_open = low, high, low_open, high_open
    parse.integer = integer
    return parse


#: Shortcuts used across subcommands. The upper limits are generous for real
#: use and small enough that no single option can exhaust memory or time.
positive_int = bounded(1, 10**6, integer=True, name="positive_int")
positive_float = bounded(0, 1e6, low_open=True, name="positive_float")
nonnegative_float = bounded(0, 1e6, name="nonnegative_float")
def within(limit: Limit, name: str | None = None):
    """:func:`bounded` by a limit declared in :mod:`vsprite.limits`."""
    return bounded(limit.low, limit.high, integer=limit.integer, low_open=limit.low_open,
                   name=name)


seed = within(SEED, name="seed")
#: A frame index of the footage (from 0); a day of footage at 240 fps fits.
frame_number = bounded(0, 10**8, integer=True, name="frame_number")
#: Frames per second of footage or of an output clip.
frame_rate = bounded(0, 1000, low_open=True, name="frame_rate")
#: Number of creatures in one scene: the simulation and the renderer hold every
#: sprite's state and instance data in memory, and 100,000 is already slow.
creature_count = bounded(1, 100_000, integer=True, name="creature_count")
#: Frames of one rendered clip: 10 minutes at 60 fps.
frame_count = bounded(1, 36_000, integer=True, name="frame_count")
#: Seconds of one rendered clip: an hour.
seconds = bounded(0, 3600, low_open=True, name="seconds")
#: Frame rate of a rendered output (players and encoders go no higher).
output_fps = bounded(0, 240, low_open=True, name="output_fps")
#: A discount factor of future costs.
discount = bounded(0, 1, low_open=True, high_open=True, name="discount")
#: A share or probability.
fraction = bounded(0, 1, name="fraction")
#: A weight or a cost factor (0 switches a term off).
weight = bounded(0, 1e6, name="weight")


def number_or_word(word: str, number):
    """A bounded ``number`` type that also takes one keyword (``--scale fit``).

    The result keeps the number's limits (for ``--help`` and tests), with the word.
    """
    def parse(text: str):
        return word if text.strip().lower() == word else number(text)

    parse.__name__ = f"{number.__name__}_or_{word}"
    for key in ("low", "high", "low_open", "high_open", "integer"):
        setattr(parse, key, getattr(number, key))
    parse.limits = f"{number.limits} or {word}"
    parse.word = word
    return parse
