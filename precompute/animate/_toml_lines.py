"""Line numbers of TOML keys, found by scanning the source text.

``tomllib`` reports the line of a syntax error but not the line of each key, and a
scene error should say where the offending key is (``scene.toml:12:
constraints[1].type: ...``). :func:`key_lines` maps every key path of a file that
``tomllib`` accepts to the line it is on: table headers (``[camera]``, the n-th
``[[constraints]]``), ``key = value`` lines, dotted keys, keys inside inline
tables and the elements of arrays. It is a scanner for valid TOML, not a
validator: run it after ``tomllib`` has parsed the text.
"""

from __future__ import annotations

import re

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


class _Scanner:
    def __init__(self, text: str):
        self.text = text
        self.i = 0
        self.line = 1
        self.lines: dict[tuple, int] = {}

    # -- characters ---------------------------------------------------------------
    def peek(self, k: int = 0) -> str:
        j = self.i + k
        return self.text[j] if j < len(self.text) else ""

    def advance(self, k: int = 1) -> None:
        for _ in range(k):
            if self.i < len(self.text):
                if self.text[self.i] == "\n":
                    self.line += 1
                self.i += 1

    def skip_blank(self, newlines: bool) -> None:
        """Skip spaces, tabs, comments and (if ``newlines``) line breaks."""
        while self.i < len(self.text):
            c = self.text[self.i]
            if c in " \t\r" or (newlines and c == "\n"):
                self.advance()
            elif c == "#":
                while self.i < len(self.text) and self.text[self.i] != "\n":
                    self.i += 1
            else:
                return

    def skip_to_eol(self) -> None:
        while self.i < len(self.text) and self.text[self.i] != "\n":
            self.i += 1

    # -- tokens -------------------------------------------------------------------
    def string(self) -> str:
        """Read one string (basic, literal, or multi-line) and return its text."""
        quote = self.peek()
        if self.text.startswith(quote * 3, self.i):
            end = quote * 3
            self.advance(3)
            start = self.i
            while self.i < len(self.text) and not self.text.startswith(end, self.i):
                if quote == '"' and self.text[self.i] == "\\":
                    self.advance()
                self.advance()
            value = self.text[start:self.i]
            self.advance(3)
            # A multi-line string may end with up to two extra quotes.
            while self.peek() == quote:
                self.advance()
            return value
        self.advance()
        start = self.i
        while self.i < len(self.text) and self.text[self.i] not in (quote, "\n"):
            if quote == '"' and self.text[self.i] == "\\":
                self.advance()
            self.advance()
        value = self.text[start:self.i]
        self.advance()
        return value

    def key(self) -> list[str]:
        """Read a (possibly dotted, possibly quoted) key."""
        parts = []
        while True:
            self.skip_blank(newlines=False)
            c = self.peek()
            if c in ('"', "'"):
                parts.append(self.string())
            else:
                m = _BARE_KEY.match(self.text, self.i)
                if not m:
                    break
                parts.append(m.group(0))
                self.i = m.end()
            self.skip_blank(newlines=False)
            if self.peek() == ".":
                self.advance()
                continue
            break
        return parts

    def value(self, path: tuple) -> None:
        """Skip one value, recording the lines of array elements and inline-table keys."""
        self.skip_blank(newlines=False)
        c = self.peek()
        if c in ('"', "'"):
            self.string()
        elif c == "[":
            self.advance()
            index = 0
            while True:
                self.skip_blank(newlines=True)
                if self.peek() in ("]", ""):
                    self.advance()
                    return
                self.lines.setdefault(path + (index,), self.line)
                self.value(path + (index,))
                index += 1
                self.skip_blank(newlines=True)
                if self.peek() == ",":
                    self.advance()
        elif c == "{":
            self.advance()
            while True:
                self.skip_blank(newlines=True)
                if self.peek() in ("}", ""):
                    self.advance()
                    return
                line = self.line
                parts = self.key()
                if not parts:  # not valid TOML; stop rather than loop
                    self.advance()
                    continue
                self.lines.setdefault(path + tuple(parts), line)
                self.skip_blank(newlines=False)
                if self.peek() == "=":
                    self.advance()
                self.value(path + tuple(parts))
                self.skip_blank(newlines=True)
                if self.peek() == ",":
                    self.advance()
        else:
            # number, boolean, date: up to a delimiter
            while self.i < len(self.text) and self.text[self.i] not in ",]}\n#":
                self.i += 1


def key_lines(text: str) -> dict[tuple, int]:
    """Map each key path of a TOML document to its 1-based line number.

    Paths are tuples of keys and indices as the parsed document is indexed:
    ``("constraints", 1, "type")`` for the ``type`` key of the second
    ``[[constraints]]`` table, ``("constraints", 1, "points", 0)`` for the first
    element of its ``points`` array, ``("constraints", 1)`` for the table header.

    Parameters
    ----------
    text : str
        A document that ``tomllib`` accepts.
    """
    s = _Scanner(text)
    table: tuple = ()
    array_counts: dict[tuple, int] = {}

    def resolve(parts):
        path: tuple = ()
        for part in parts:
            path += (part,)
            if path in array_counts:
                path += (array_counts[path] - 1,)
        return path

    while s.i < len(text):
        s.skip_blank(newlines=True)
        if s.i >= len(text):
            break
        line = s.line
        if s.peek() == "[":
            double = s.peek(1) == "["
            s.advance(2 if double else 1)
            parts = s.key()
            s.advance(2 if double else 1)
            if double:
                prefix = resolve(parts[:-1]) + (parts[-1],)
                array_counts[prefix] = array_counts.get(prefix, 0) + 1
                table = prefix + (array_counts[prefix] - 1,)
                s.lines.setdefault(prefix, line)
            else:
                table = resolve(parts)
            s.lines.setdefault(table, line)
            s.skip_to_eol()
            continue
        parts = s.key()
        if not parts:
            s.skip_to_eol()
            continue
        path = table + tuple(parts)
        s.lines.setdefault(path, line)
        s.skip_blank(newlines=False)
        if s.peek() == "=":
            s.advance()
        s.value(path)
        s.skip_to_eol()
    return s.lines


def line_of(lines: dict[tuple, int], path: tuple) -> int | None:
    """Line of ``path``, or of its longest prefix that has one (None if none has)."""
    path = tuple(path)
    while path:
        if path in lines:
            return lines[path]
        path = path[:-1]
    return None


def format_path(path: tuple) -> str:
    """``("constraints", 1, "type")`` -> ``"constraints[1].type"``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out
