"""Inputs are read only from regular files, and never past the size they declare.

``vsprite inspect FIFO`` used to wait forever for a writer, ``inspect /dev/zero``
read endlessly, and ``render /dev/zero`` grew to 21 GB before the kernel stopped
it. Every loader of a user-given file now goes through this module:

- :func:`check_input_file` looks at the path with ``os.stat`` (which never opens
  it, so a FIFO does not block and a device is not touched) and refuses, in one
  line, anything that is not a regular file: a FIFO, a character or block device,
  a socket, or a folder (unless the caller accepts folders);
- :func:`open_input` then opens it with ``O_NONBLOCK`` (so a FIFO swapped in after
  the check still cannot block), checks the opened file again with ``fstat``, and
  returns a binary reader that ends at the size ``fstat`` reported: a file that
  grows while it is read, or one whose size is a lie, yields no more than that;
- :func:`read_input` reads a whole file that way, optionally refusing one larger
  than a limit before reading a byte.
"""

from __future__ import annotations

import io
import os
import stat
from ..errors import VspriteError

#: What to call each kind of file that is not a regular file.
_TYPES = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISDIR, "a folder"))


def file_type(mode: int) -> str:
    """``"a regular file"``, ``"a FIFO"``, ``"a socket"``, ... for an ``st_mode``."""
    if stat.S_ISREG(mode):
        return "a regular file"
    for test, name in _TYPES:
        if test(mode):
            return name
    return "a special file"


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def _refusal(path, mode: int, expected: str, folders: bool) -> str | None:
    """The one-line refusal for a file of ``mode``, or None if it may be read."""
    if stat.S_ISREG(mode) or (folders and stat.S_ISDIR(mode)):
        return None
    if stat.S_ISDIR(mode):
        return f"{path}: is a folder, not a file; give {expected}"
    return f"{path}: not a regular file ({file_type(mode)}); give {expected}"


def check_input_file(path, expected: str = "a regular file", *, folders: bool = False,
                     missing: str = "no such file", error=VspriteError) -> os.stat_result:
    """Refuse, in one line, an input that is not a regular file; never opens it.

    Parameters
    ----------
    path : path-like
        The input as the user gave it (symbolic links are followed).
    expected : str
        What the command wants, for the message: ``"a .vsb bundle file"``.
    folders : bool
        Accept a folder too (a folder of frames, where the command takes one).
    missing : str
        The message for a path that does not exist (``"no such scene file"``).
    error : type
        The :class:`~vsprite.errors.VspriteError` subclass raised.

    Returns
    -------
    os.stat_result
        Of the regular file (or folder).

    Raises
    ------
    VspriteError
        ``PATH: not a regular file (a FIFO); give a .vsb bundle file``, ``PATH: is a
        folder, not a file; give ...``, ``PATH: no such file``, ``PATH: cannot read
        (Permission denied)``.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: {missing}") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        reason = _reason(exc) if isinstance(exc, OSError) else str(exc)
        raise error(f"{path}: cannot read ({reason})") from None
    problem = _refusal(path, st.st_mode, expected, folders)
    if problem:
        raise error(problem)
    return st


class _Bounded(io.RawIOBase):
    """A read-only, seekable view of an open regular file that ends at ``size``."""

    def __init__(self, raw: io.FileIO, size: int, name: str):
        super().__init__()
        self._raw = raw
        self._size = int(size)
        self.name = name

    @property
    def size(self) -> int:
        """The size the file had when it was opened: no read goes past it."""
        return self._size

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def fileno(self) -> int:
        return self._raw.fileno()

    def readinto(self, buffer) -> int:
        room = self._size - self._raw.tell()
        if room <= 0:
            return 0
        with memoryview(buffer) as view, view.cast("B") as flat:
            return self._raw.readinto(flat[:room]) or 0

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        if whence == io.SEEK_END:  # the end is the declared size, not the file's now
            offset, whence = self._size + offset, io.SEEK_SET
        return self._raw.seek(offset, whence)

    def tell(self) -> int:
        return self._raw.tell()

    def close(self) -> None:
        if not self.closed:
            self._raw.close()
        super().close()


def open_input(path, expected: str = "a regular file", *, missing: str = "no such file",
               error=VspriteError) -> io.BufferedReader:
    """Open a user-given input for reading, if and only if it is a regular file.

    Checks the path first (:func:`check_input_file`), opens it without blocking,
    checks what was opened, and returns a buffered binary reader (seekable; use it
    as a context manager) whose reads end at the file's size when it was opened.

    Raises
    ------
    VspriteError
        One line, as :func:`check_input_file`; or ``PATH: cannot read (REASON)``.
    """
    check_input_file(path, expected, missing=missing, error=error)
    flags = (os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
             | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:  # removed since the check
        raise error(f"{path}: {missing}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read ({_reason(exc)})") from None
    try:
        st = os.fstat(fd)
        problem = _refusal(path, st.st_mode, expected, folders=False)
        if problem:  # swapped for something else between the check and the open
            raise error(problem)
        _set_blocking(fd)
        raw = io.FileIO(fd, "rb", closefd=True)
    except BaseException:
        os.close(fd)
        raise
    return io.BufferedReader(_Bounded(raw, st.st_size, os.fspath(path)))


def _set_blocking(fd: int) -> None:
    """Clear ``O_NONBLOCK`` again (a regular file ignores it; tidy all the same)."""
    try:
        os.set_blocking(fd, True)
    except (AttributeError, OSError):  # not on this platform
        pass


def read_input(path, expected: str = "a regular file", *, limit: int | None = None,
               missing: str = "no such file", error=VspriteError) -> bytes:
    """The bytes of a regular file, at most its size when opened.

    Parameters
    ----------
    limit : int, optional
        Refuse, before reading, a file larger than this many bytes.

    Raises
    ------
    VspriteError
        One line, as :func:`open_input`, or ``PATH: N bytes is more than LIMIT ...``.
    """
    with open_input(path, expected, missing=missing, error=error) as f:
        size = f.raw.size
        if limit is not None and size > limit:
            raise error(f"{path}: {size} bytes is more than the {limit} bytes {expected} "
                        f"may have")
        try:
            return f.read()
        except OSError as exc:
            raise error(f"{path}: cannot read ({_reason(exc)})") from None

