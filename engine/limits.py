"""Numeric limits that more than one reader enforces, each declared once.

A value can reach vsprite from a command line option, a scene file or an options
object; each of those readers takes its limits from here, so that a scene cannot
ask for what the command line refuses (``iterations = 2^63-1``), and a test can
check that they agree. A :class:`Limit` is a closed or half-open interval of
whole or real numbers.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Limit", "MAX_SEED", "SEED"]


class Limit(NamedTuple):
    """``low <= value <= high`` (``low < value`` where ``low_open``); whole numbers
    only where ``integer``. ``None`` leaves a side open."""

    low: float | None
    high: float | None
    integer: bool = False
    low_open: bool = False

    def holds(self, value) -> bool:
        """Whether ``value`` (an int or a finite float) lies inside."""
        if self.integer and not float(value).is_integer():
            return False
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return self.high is None or value <= self.high

    def text(self) -> str:
        """``[0, 4294967295]`` or ``(0, 86400]``, as help and errors show it."""
        fmt = (lambda v: str(int(v))) if self.integer else (lambda v: f"{v:g}")
        lo = "-inf" if self.low is None else fmt(self.low)
        hi = "inf" if self.high is None else fmt(self.high)
        return f"{'(' if self.low_open else '['}{lo}, {hi}]"


#: Largest seed any command or file accepts (numpy's SeedSequence takes any int >=
#: 0; the bound keeps the value a plain 32-bit number in every file's metadata).
MAX_SEED = 2**32 - 1
SEED = Limit(0, MAX_SEED, integer=True)
