"""Numeric limits that more than one reader enforces, each declared once.

A value can reach vsprite from a command line option, a scene file or an options
object; each of those readers takes its limits from here, so that a scene cannot
ask for what the command line refuses (``iterations = 2^63-1``), and a test can
check that they agree. A :class:`Limit` is a closed or half-open interval of
whole or real numbers.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Limit", "MAX_SEED", "SEED", "SEARCH_LIMITS"]


class Limit(NamedTuple):
    """``low <= value <= high`` (``low < value`` where ``low_open``); whole numbers
    only where ``integer``. ``None`` leaves a side open."""

    low: float | None
    high: float | None
    integer: bool = False
    low_open: bool = False


#: Largest seed any command or file accepts (numpy's SeedSequence takes any int >=
#: 0; the bound keeps the value a plain 32-bit number in every file's metadata).
MAX_SEED = 2**32 - 1
SEED = Limit(0, MAX_SEED, integer=True)

#: The numbers of a scene's ``[search]`` table, which ``vsprite animate``'s options
#: of the same names override.
SEARCH_LIMITS = {
    "beam_width": Limit(1, 4096, integer=True),
    "iterations": Limit(0, 10**7, integer=True),
    "turn": Limit(1, 10**6, integer=True),
    "patience": Limit(1, 10**7, integer=True),
    "time_budget": Limit(0, 86400, low_open=True),
    "seed": SEED,
    "table_size": Limit(2, 4096, integer=True),
    "samples": Limit(1, 100000, integer=True),
}
