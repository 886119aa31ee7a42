"""Progress for every long step: a bar on a terminal, a line every few seconds elsewhere.

:func:`progress` takes tqdm's arguments and is used where tqdm was. Differences:

* the ETA starts after warm-up. The first item of a loop often pays for numba
  compiling its kernels (seconds, where the next items take milliseconds), so the
  rate is measured from the end of the first item on, and until a second item is
  done the bar says ``warming up`` instead of a two-hour estimate;
* when stderr is not a terminal (a log file, a pipe, CI) it prints a plain line
  every :data:`LINE_INTERVAL` seconds and one when the loop ends, rather than
  nothing (tqdm's ``disable=None``) or a bar full of carriage returns;
* ``vsprite -q`` (:func:`set_quiet`) hides every bar and line.

:func:`compile_notice` says once, on a terminal's stderr, when numba starts
compiling a kernel (a cache miss: the first run on this machine, or after an
upgrade), so that the first ``vsprite make`` or ``play`` is not a silent wait.
"""

from __future__ import annotations

import os
import sys
import threading
import time

#: Seconds between two progress lines when stderr is not a terminal
#: (``VSPRITE_PROGRESS_INTERVAL`` overrides it: 60 for a quieter log, 0 for every item).
LINE_INTERVAL = 5.0


def _line_interval() -> float:
    try:
        return max(0.0, float(os.environ["VSPRITE_PROGRESS_INTERVAL"]))
    except (KeyError, ValueError):
        return LINE_INTERVAL

_state = {"quiet": False, "compile_notice": False, "compiling": False}
_lock = threading.Lock()


def set_quiet(quiet: bool) -> None:
    """Hide progress bars, progress lines and notes (``-q``); errors still print."""
    _state["quiet"] = bool(quiet)


def is_quiet() -> bool:
    return _state["quiet"]


def note(message: str) -> None:
    """A message for the user (not a result): ``vsprite: MESSAGE`` on stderr unless quiet."""
    if not _state["quiet"]:
        print(f"vsprite: {message}", file=sys.stderr, flush=True)


def _on_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def progress(iterable=None, total=None, desc: str = "", unit: str = "it", disable=None,
             leave: bool = False, file=None, **kwargs):
    """A progress bar (terminal) or progress lines (anything else) around ``iterable``.

    Takes tqdm's arguments. ``disable=True`` hides it; ``None`` (the default) and
    ``False`` show it, as a bar on a terminal and as lines elsewhere.
    """
    stream = sys.stderr if file is None else file
    if total is None and iterable is not None:
        try:
            total = len(iterable)
        except TypeError:
            total = None
    if disable is True or _state["quiet"]:
        return _Lines(iterable, total, desc, unit, stream, silent=True)
    if not _on_terminal(stream) and os.environ.get("VSPRITE_PROGRESS") != "bar":
        return _Lines(iterable, total, desc, unit, stream)
    return _bar_class()(iterable, total=total, desc=desc, unit=unit, leave=leave, file=stream,
                        **kwargs)


_BAR = []


def _bar_class():
    """tqdm with the ETA measured from the end of the first item (built on first use:
    importing tqdm costs a few tens of milliseconds)."""
    if _BAR:
        return _BAR[0]
    from tqdm import tqdm

    class WarmBar(tqdm):
        _warm_n = None
        _warm_t = None

        def update(self, n=1):
            shown = super().update(n)
            if self._warm_t is None and self.n > 0:
                self._warm_n, self._warm_t = self.n, self._time()
            return shown

        @property
        def format_dict(self):
            d = super().format_dict
            if self._warm_t is None or self.n <= self._warm_n:
                d["rate"] = None
                if d.get("total"):
                    d["bar_format"] = ("{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, "
                                       "warming up]")
                else:
                    d["bar_format"] = "{l_bar}{n_fmt} [{elapsed}, warming up]"
                return d
            dt = self._time() - self._warm_t
            if dt > 0:
                # rate since the warm-up, so the first item's compile time is no part of it
                d["rate"] = (self.n - self._warm_n) / dt
            return d

    _BAR.append(WarmBar)
    return WarmBar


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class _Lines:
    """The tqdm interface the project uses (iterate, ``update``, ``close``, ``with``),
    printed as one line every :data:`LINE_INTERVAL` seconds and one at the end."""

    def __init__(self, iterable, total, desc, unit, stream, silent=False):
        self.iterable = iterable
        self.total = total
        self.desc = desc or "working"
        self.unit = unit
        self.stream = stream
        self.silent = silent
        self.n = 0
        self.start_t = time.monotonic()
        self._last_t = self.start_t
        self._warm_n = None
        self._warm_t = None
        self._closed = False
        self.interval = _line_interval()

    def __iter__(self):
        try:
            for item in self.iterable:
                yield item
                self.update(1)
        finally:
            self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __len__(self):
        return self.total or 0

    def set_postfix(self, *args, **kwargs):
        pass

    def set_description(self, desc=None, refresh=True):
        self.desc = desc or self.desc

    def refresh(self):
        pass

    def update(self, n=1):
        self.n += n
        if self.silent:
            return
        now = time.monotonic()
        if self._warm_t is None:
            self._warm_n, self._warm_t = self.n, now
        if now - self._last_t >= self.interval:
            self._last_t = now
            self._print(self.line(now))

    def line(self, now=None) -> str:
        """``rendering: 120/300 frames (40%), 9.8 frames/s, about 0:18 left``."""
        now = time.monotonic() if now is None else now
        done = f"{self.n}/{self.total}" if self.total else f"{self.n}"
        text = f"{self.desc}: {done} {self.unit}s"
        if self.total:
            text += f" ({100 * self.n / self.total:.0f}%)"
        if self._warm_t is not None and self.n > self._warm_n and now > self._warm_t:
            rate = (self.n - self._warm_n) / (now - self._warm_t)
            text += f", {rate:.3g} {self.unit}s/s"
            if self.total:
                text += f", about {_clock((self.total - self.n) / rate)} left"
        else:
            text += ", warming up"
        return text

    def close(self):
        if self._closed:
            return
        self._closed = True
        if self.silent or self.n == 0:
            return
        elapsed = time.monotonic() - self.start_t
        if elapsed >= self.interval:  # short steps stay silent, as a bar would vanish
            done = f"{self.n}/{self.total}" if self.total else f"{self.n}"
            self._print(f"{self.desc}: {done} {self.unit}s in {_clock(elapsed)}")

    def _print(self, text):
        try:
            print(f"vsprite: {text}", file=self.stream, flush=True)
        except (OSError, ValueError):
            pass


def compile_notice(estimate: str = "about 20 s") -> None:
    """Say once, on stderr, when numba compiles a kernel (a cache miss).

    Installed by the ``vsprite`` entry point. Loading a kernel from numba's cache
    fires no ``numba:compile`` event, so the message appears only on a first run
    (or after the cache was cleared, numba upgraded, or the CPU changed).
    """
    if _state["compile_notice"]:
        return
    _state["compile_notice"] = True
    # On a terminal only: a log or a pipe gets the progress lines, and scripts
    # that read stderr line by line are not handed a line that depends on the
    # state of numba's cache. (Importing numba's event API imports numba: a
    # quarter second that a pipe's reader then does not pay either.)
    if _state["quiet"] or not _on_terminal(sys.stderr):
        return
    try:
        from numba.core import event
    except ImportError:  # numba without the event API: no notice, nothing breaks
        return

    class _FirstCompile(event.Listener):
        def on_start(self, ev):
            if _state["quiet"] or not _on_terminal(sys.stderr):
                return
            with _lock:
                if _state["compiling"]:
                    return
                _state["compiling"] = True
            note(f"compiling numba kernels for this CPU (first run only, {estimate}; "
                 f"cached in {_cache_dir()})")

        def on_end(self, ev):
            pass

    _state["listener"] = _FirstCompile()
    event.register("numba:compile", _state["listener"])


def _cache_dir() -> str:
    configured = os.environ.get("NUMBA_CACHE_DIR")
    if configured:
        return configured
    return "__pycache__ beside the package"
