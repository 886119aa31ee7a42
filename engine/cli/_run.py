"""Running a subcommand: errors become one line on stderr and a non-zero exit.

Three kinds of failure end a command cleanly, in one line:

* a :class:`~vsprite.VspriteError` (bad input, a bad option): exit 2;
* a fault of the system, an ``OSError`` from the operating system (a full disk,
  a file-size or quota limit, a read-only filesystem, no permission, a closed
  pipe or ``/dev/full`` on standard output): exit 2 as well, the line naming the
  file and the system's reason (``out.vsb: cannot write output (No space left on
  device)``). Outputs are written atomically, so nothing half-written is left;
* Ctrl-C: exit 130.

Anything else is a bug in vsprite and keeps its traceback.
"""

from __future__ import annotations

import errno
import io
import os
import re
import sys

from ..errors import VspriteError
# How an ``OSError`` names standard output (``sys.stdout.name``); the video writer
# tags the errors of a stream to ``-o -`` with it.
from ..io import STDOUT_NAME, finished_count, finished_outputs

EXIT_USER_ERROR = 2
#: A fault of the system (full disk, no permission, read-only filesystem, a closed
#: standard output). The same status as a user error: every error vsprite explains
#: in one line exits 2, and 1 stays what Python gives an uncaught exception (a bug,
#: with its traceback).
EXIT_SYSTEM_ERROR = 2
EXIT_INTERRUPTED = 130


#: Errors that only a write can give: the line says "cannot write" even when the
#: system did not say which file.
_WRITE_ERRORS = {errno.ENOSPC, errno.EFBIG, errno.EROFS, errno.EPIPE,
                 getattr(errno, "EDQUOT", errno.ENOSPC)}


def run_command(func, args, prog: str = "vsprite") -> int:
    """Call ``func(args)``; map errors, faults of the system and Ctrl-C to exit codes.

    ``VspriteError`` prints ``prog: error: MESSAGE`` and returns 2. An ``OSError``
    from the system prints ``prog: error: PATH: cannot write output (REASON)`` (or
    the file it concerns, or ``standard output``) and returns 2.
    ``KeyboardInterrupt`` prints one line and returns 130; outputs are written
    atomically, so nothing half-written is left behind, and the line names any
    output that was complete before the interrupt. Standard output is flushed
    before returning, so that a full or closed standard output is reported here
    rather than by the interpreter at exit. Any other exception is a bug and
    propagates.
    """
    mark = finished_count()
    original = sys.stdout
    named = sys.stdout = _NamedStdout(original) if original is not None else None
    stdout_fault = False
    try:
        code = int(func(args) or 0)
        _flush_stdout()
        return code
    except VspriteError as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        _error_line(prog, message)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        _error_line(prog, f"interrupted; {_what_was_written(mark)}", error=False)
        return EXIT_INTERRUPTED
    except OSError as exc:
        if exc.errno is None:  # raised by Python code, not by the system: a bug
            raise
        stdout_fault = report_fault(exc, prog, mark)
        return EXIT_SYSTEM_ERROR
    except Exception as exc:
        # Ctrl-C that lands inside a callback from C (numba loading or compiling a
        # kernel, say) surfaces as a SystemError chained to the KeyboardInterrupt.
        if _caused_by_interrupt(exc):
            _error_line(prog, f"interrupted; {_what_was_written(mark)}", error=False)
            return EXIT_INTERRUPTED
        raise
    finally:
        if named is not None and sys.stdout is named:
            sys.stdout = original
        settle_stdout(stdout_fault)


def report_fault(exc: OSError, prog: str, mark: int | None = None) -> bool:
    """Print the one line of a fault of the system; return whether it was stdout's.

    For callers outside :func:`run_command` (``--version > /dev/full`` fails while
    the options are parsed): print, then ``settle_stdout(fault)``, then exit with
    :data:`EXIT_SYSTEM_ERROR`.
    """
    line = describe_fault(exc, mark)
    _error_line(prog, line)
    return line.startswith("standard output:")


def _error_line(prog: str, message: str, error: bool = True) -> None:
    """``prog: error: message`` on stderr; a stderr that cannot be written is let be."""
    try:
        print(f"{prog}: error: {message}" if error else f"{prog}: {message}",
              file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


# ----------------------------------------------------------------- standard output

class _NamedStdout:
    """``sys.stdout`` while a command runs: the same stream, whose write errors name it.

    A ``print()`` to a full disk or a closed pipe raises an ``OSError`` that names
    no file; this one carries :data:`STDOUT_NAME`, so the line can say "standard
    output". Everything else is the stream's own.
    """

    def __init__(self, stream):
        self._stream = stream

    def write(self, text):
        try:
            return self._stream.write(text)
        except OSError as exc:
            raise _naming_stdout(exc)

    def writelines(self, lines):
        try:
            return self._stream.writelines(lines)
        except OSError as exc:
            raise _naming_stdout(exc)

    def flush(self):
        try:
            return self._stream.flush()
        except OSError as exc:
            raise _naming_stdout(exc)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _naming_stdout(exc: OSError) -> OSError:
    if not exc.filename:
        try:
            exc.filename = STDOUT_NAME
        except (AttributeError, TypeError):
            pass
    return exc


class _StdoutFault(OSError):
    """A write to standard output failed (raised from :func:`_flush_stdout`)."""


def _flush_stdout() -> None:
    """Flush standard output now, while a failure can still be reported in one line."""
    out = sys.stdout
    if out is None:
        return
    try:
        out.flush()
    except (OSError, ValueError) as exc:
        if isinstance(exc, ValueError) or exc.errno is None:  # closed by the command
            return
        raise _StdoutFault(exc.errno, exc.strerror, STDOUT_NAME) from exc


def _stdout_broken() -> bool:
    """Whether standard output refuses what is waiting in it (after a nameless error)."""
    out = sys.stdout
    if out is None:
        return False
    try:
        out.flush()
    except (OSError, ValueError):
        return True
    return False


def settle_stdout(fault: bool = False) -> None:
    """Make the interpreter's last flush of standard output harmless.

    If standard output is full (``> /dev/full``) or its reader has gone
    (``| head -c1``), the bytes still in its buffer would fail again at exit and
    Python would print "Exception ignored ...". As Python's documentation advises
    for ``SIGPIPE``, standard output is pointed at ``os.devnull`` instead: the
    error has been reported, and those bytes have nowhere to go.
    """
    out = sys.stdout
    if out is None or not (_stdout_broken() or fault):
        return
    try:
        fd = out.fileno()
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        return  # not a file descriptor (a test's capture): nothing flushes it at exit
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, fd)
        finally:
            os.close(devnull)
    except OSError:
        pass


# ----------------------------------------------------------------- faults of the system

def describe_fault(exc: OSError, mark: int | None = None) -> str:
    """One line for an ``OSError`` of the system: the file it concerns and why.

    ``mark`` (a :func:`~vsprite.io.finished_count`): name the outputs completed
    since, which the fault did not undo.

    The file is the one the error names; a temporary of an atomic output is named
    as that output. Where the system named no file (a write to a full disk), it is
    the file the failing code held open for writing, else standard output if that
    is what refuses its bytes.
    """
    reason = (exc.strerror or os.strerror(exc.errno)) if exc.errno else str(exc)
    target, writing = _fault_target(exc)
    if target == STDOUT_NAME:
        return f"standard output: cannot write ({reason})"
    if target is None:
        verb = "cannot write" if exc.errno in _WRITE_ERRORS else "the system refused"
        return f"{verb} ({reason}){_written_note(mark)}"
    if writing is _OUTPUT:
        return f"{target}: cannot write output ({reason}){_written_note(mark)}"
    if writing or exc.errno in _WRITE_ERRORS:
        return f"{target}: cannot write ({reason}){_written_note(mark)}"
    return f"{target}: {reason}"


_OUTPUT = "output"  # _fault_target: the file is one of the command's outputs


def _fault_target(exc: OSError):
    """``(name, writing)``: what the error concerns, and whether it was being written
    (:data:`_OUTPUT` if it is one of the command's outputs)."""
    if isinstance(exc, _StdoutFault):
        return STDOUT_NAME, True
    names = [_fspath(exc.filename), _fspath(getattr(exc, "filename2", None))]
    writing = None
    if not any(names) and exc.errno in _WRITE_ERRORS:
        names, writing = [_file_being_written(exc)], True
    for name in names:
        if name is None:
            continue
        if name == STDOUT_NAME:
            return STDOUT_NAME, True
        output = _output_of(name)
        return (output, _OUTPUT) if output is not None else (name, writing)
    if isinstance(exc, BrokenPipeError) or _stdout_broken():
        return STDOUT_NAME, True
    return None, None


def _fspath(name):
    if name is None:
        return None
    try:
        name = os.fspath(name)
    except TypeError:
        return None
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    return name or None


def _frames(exc: BaseException):
    """The frames the exception passed through, innermost first."""
    frames = []
    tb = exc.__traceback__
    while tb is not None:
        frames.append(tb.tb_frame)
        tb = tb.tb_next
    return frames[::-1]


#: A temporary of an atomic output: ``.NAME.vsprite-PID-TOKEN.tmp[.SUFFIX]`` (or
#: ``.old``, a replaced folder parked mid-swap); see :mod:`vsprite.io._atomic`.
_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.vsprite-\d+-[A-Za-z0-9_]+\.(tmp|old)")


def _output_of(name: str) -> str | None:
    """The output whose temporary ``name`` is (or lies in), or None.

    Named as the command line gave it where it did (relative, ``./out.vsb`` ...),
    else in full.
    """
    parts = os.path.abspath(name).split(os.sep)
    for i, part in enumerate(parts):
        match = _TEMPORARY.match(part)
        if match:
            output = os.sep.join(parts[:i] + [match.group("name")])
            for given in sys.argv[1:]:
                if given and given[0] != "-" and os.path.abspath(given).rstrip(os.sep) == output:
                    return given
            return output
    return None


def _file_being_written(exc: BaseException) -> str | None:
    """The name of a file open for writing in the innermost frame that holds one.

    A write to a full disk fails with no file name (``f.write(data)``); the file
    object the failing code was writing still names it, directly or through the
    object that wraps it (a zip member's archive file, say), or failing that the
    temporary of an atomic output that the frame holds.
    """
    streams = {id(s) for s in (sys.__stdout__, getattr(sys.__stdout__, "buffer", None))
               if s is not None}
    if isinstance(sys.stdout, _NamedStdout):
        inner = sys.stdout._stream
        streams |= {id(inner), id(getattr(inner, "buffer", None))}
    for frame in _frames(exc):
        if frame.f_code.co_filename == __file__:  # run_command's own frame holds stdout
            continue
        values = list(frame.f_locals.values())
        for value in values:
            for candidate in _files_in(value):
                if id(candidate) in streams:
                    return STDOUT_NAME
                name, mode = getattr(candidate, "name", None), getattr(candidate, "mode", "")
                if isinstance(name, str) and isinstance(mode, str) and set(mode) & set("wax+"):
                    return name
        for value in values:  # the temporary of an atomic output, by its name
            if isinstance(value, (str, os.PathLike)):
                name = _fspath(value)
                if isinstance(name, str) and _TEMPORARY.match(os.path.basename(name)):
                    return name
    return None


def _files_in(value):
    """``value`` if it is a file object, and the file objects it wraps (one level)."""
    found = [value] if isinstance(value, io.IOBase) else []
    if isinstance(value, (str, bytes, int, float, type(None))):
        return found
    for attr in ("_fileobj", "fileobj", "fp", "_fp", "raw", "buffer"):
        try:
            inner = getattr(value, attr, None)
        except Exception:  # a property that cannot answer now
            inner = None
        if isinstance(inner, io.IOBase):
            found.append(inner)
    return found


def _written_note(mark: int) -> str:
    """After a fault: the outputs that were complete before it, if any."""
    done = [] if mark is None else _still_there(finished_outputs(mark))
    if not done:
        return ""
    return f"; {', '.join(str(p) for p in done)} had been written before"


def _what_was_written(mark: int) -> str:
    """The truth after Ctrl-C: outputs already complete stay, nothing else changed."""
    done = _still_there(finished_outputs(mark))
    if not done:
        return "no output was written (existing files are unchanged)"
    names = ", ".join(str(p) for p in done)
    return f"wrote {names} before the interrupt; no other output was written"


def _still_there(paths) -> list:
    """Finished outputs that still exist (not the temporary copy of a ``-o -``)."""
    return [p for p in paths if os.path.lexists(p)]


def _caused_by_interrupt(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
