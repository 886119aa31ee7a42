"""Declared schemas for ``meta.json``: the type, finiteness and range of every key read.

JSON gives a hostile file a lot of room: a string where a number belongs,
``Infinity``, ``10**400`` (Python's ``json`` reads it as an exact int that no
float can hold), a list nested a thousand deep. Every key that vsprite reads as
a value is declared here with a :class:`Field`, and :func:`check_meta` refuses
the first one that does not fit, so that ``float(meta["fps"])`` and friends can
neither raise nor hand NaN, infinity or zero to the runtime. Keys that are only
shown to the user as text (``source``, ``producer``) need no declaration.

Hand-written rather than a schema library: the rules are few, and the messages
name the file and the key in the project's own words.
"""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass
from typing import Mapping

import numpy as np

#: Deepest nesting of lists and objects accepted in ``meta.json`` (vsprite writes 3).
MAX_META_DEPTH = 32


@dataclass(frozen=True)
class Field:
    """What one metadata value must be.

    Parameters
    ----------
    type : str
        ``"number"`` (int or float, finite), ``"integer"`` (an int, or a float
        with an integral value), ``"string"``, ``"bool"``, ``"list"`` or ``"object"``.
    required : bool
        The key must be present.
    low, high : float, optional
        Inclusive bounds of a number or integer (or of a list's length).
    low_open : bool
        ``low`` itself is excluded (``value > low``).
    high_open : bool
        ``high`` itself is excluded (``value < high``).
    choices : tuple, optional
        The allowed values of a string.
    nullable : bool
        JSON ``null`` is accepted (the reader handles it); otherwise a null is
        refused like any value of the wrong type.
    items : Field, optional
        What every entry of a list must be.
    fields : mapping of str to Field, optional
        Declared keys of an object (others are kept and not checked).
    values : Field, optional
        What every value of an object must be.
    finite : bool
        A number must be finite. False only where the reader itself handles NaN
        and infinity (and only they pass outside the range).
    doc : str
        What the key means (for error messages and ``FORMAT.md``).
    """

    type: str
    required: bool = False
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    nullable: bool = False
    items: "Field | None" = None
    fields: "Mapping[str, Field] | None" = None
    values: "Field | None" = None
    finite: bool = True
    doc: str = ""


def number(low=None, high=None, *, required=False, low_open=False, high_open=False,
           nullable=False, finite=True, doc="") -> Field:
    return Field("number", required, low, high, low_open, high_open, nullable=nullable,
                 finite=finite, doc=doc)


def integer(low=None, high=None, *, required=False, nullable=False, doc="") -> Field:
    return Field("integer", required, low, high, nullable=nullable, doc=doc)


def choice(*options, required=False, doc="") -> Field:
    return Field("string", required, choices=tuple(options), doc=doc)


def _as_float(value) -> float | None:
    """``value`` as a float if it is a JSON (or NumPy) number that a float can hold."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except OverflowError:  # an int such as 10**400
        return None


def _range_text(spec: Field) -> str:
    lo = "" if spec.low is None else f"{'>' if spec.low_open else '>='} {spec.low:g}"
    hi = "" if spec.high is None else f"{'<' if spec.high_open else '<='} {spec.high:g}"
    return " and ".join(t for t in (lo, hi) if t)


def _in_range(x: float, spec: Field) -> bool:
    if spec.low is not None and (x <= spec.low if spec.low_open else x < spec.low):
        return False
    if spec.high is not None and (x >= spec.high if spec.high_open else x > spec.high):
        return False
    return True


def _shown(value) -> str:
    """A short rendering of a bad value for a one-line message."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10 ** 20:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def check_value(name: str, value, spec: Field) -> str | None:
    """The problem with ``value`` under ``spec`` as one line, or None if it fits."""
    if value is None:
        # Readers use meta.get(key, default): a null would get past the default.
        return None if spec.nullable else f"metadata {name} is null"
    kind = spec.type
    if kind in ("number", "integer"):
        x = _as_float(value)
        if x is None:
            if isinstance(value, int) and not isinstance(value, bool):
                return f"metadata {name} = {_shown(value)} is out of range"
            return f"metadata {name} = {_shown(value)} is not a number"
        if not math.isfinite(x):
            return None if not spec.finite else f"metadata {name} = {_shown(value)} is not finite"
        if kind == "integer" and x != math.floor(x):
            return f"metadata {name} = {_shown(value)} is not a whole number"
        if not _in_range(x, spec):
            return (f"metadata {name} = {_shown(value)} is out of range "
                    f"(must be {_range_text(spec)})")
        return None
    if kind == "string":
        if not isinstance(value, (str, os.PathLike)):
            return f"metadata {name} = {_shown(value)} is not a string"
        if spec.choices is not None and value not in spec.choices:
            return (f"metadata {name} = {_shown(value)} is not one of "
                    f"{', '.join(map(str, spec.choices))}")
        return None
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            return f"metadata {name} = {_shown(value)} is not true or false"
        return None
    if kind == "list":
        if isinstance(value, np.ndarray) and value.ndim == 1:  # a writer's array
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            return f"metadata {name} = {_shown(value)} is not a list"
        if not _in_range(len(value), spec):
            return f"metadata {name} has {len(value)} entries (must be {_range_text(spec)})"
        if spec.items is not None:
            for i, item in enumerate(value):
                problem = check_value(f"{name}[{i}]", item, spec.items)
                if problem:
                    return problem
        return None
    if kind == "object":
        if not isinstance(value, Mapping):
            return f"metadata {name} = {_shown(value)} is not an object"
        return check_meta(value, spec.fields or {}, prefix=f"{name}.", values=spec.values)
    raise ValueError(f"unknown metadata field type {kind!r}")  # a bug in a schema


def check_meta(meta: Mapping, fields: Mapping[str, Field], prefix: str = "",
               values: Field | None = None) -> str | None:
    """The first problem of ``meta`` against the declared ``fields``, or None."""
    for key, spec in fields.items():
        if key not in meta:
            if spec.required:
                return f"metadata key {prefix + key!r} is missing"
            continue
        problem = check_value(prefix + key, meta[key], spec)
        if problem:
            return problem
    if values is not None:
        for key, value in meta.items():
            if key not in fields:
                problem = check_value(f"{prefix}{key}", value, values)
                if problem:
                    return problem
    return None


def nesting_depth(value, limit: int = MAX_META_DEPTH) -> int:
    """Nesting depth of lists and objects in ``value``, counted up to ``limit + 1``.

    Iterative, so a hostile document cannot exhaust the interpreter's stack here.
    """
    deepest = 0
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (list, dict)):
            deepest = max(deepest, depth)
            if deepest > limit:
                return deepest
            children = item.values() if isinstance(item, dict) else item
            stack.extend((child, depth + 1) for child in children)
    return deepest
