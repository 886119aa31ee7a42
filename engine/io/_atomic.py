"""Atomic outputs: write to a temporary sibling, then rename into place.

A run that fails or is interrupted (Ctrl-C) leaves nothing behind at the output
path, not even a half-written file.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import VspriteError


def check_output_path(path: str | os.PathLike, directory: bool = False) -> Path:
    """Fail early, in one line, if ``path`` cannot be written.

    Called before long work starts, so that a typo in ``-o`` does not cost a
    ten-minute extraction. ``directory`` says the output is a folder (a PNG
    sequence), which may replace an existing folder but not a file.
    """
    path = Path(path)
    parent = path.parent
    if not parent.is_dir():
        raise VspriteError(f"{path}: cannot write output, folder {parent} does not exist")
    if not directory and path.is_dir():
        raise VspriteError(f"{path}: cannot write output, a folder of that name exists")
    if directory and path.exists() and not path.is_dir():
        raise VspriteError(f"{path}: cannot write output folder, a file of that name exists")
    if not os.access(parent, os.W_OK):
        raise VspriteError(f"{path}: cannot write output, folder {parent} is not writable")
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, directory: bool = False):
    """Yield a temporary path next to ``path``; move it to ``path`` on success.

    Parameters
    ----------
    path : path-like
        Final output path.
    directory : bool
        If true, the temporary path is a fresh folder (for PNG-sequence output)
        and replaces any existing folder at ``path``.

    On any exception, including ``KeyboardInterrupt``, the temporary file or folder
    is removed and the exception propagates.
    """
    path = check_output_path(path, directory=directory)
    parent = path.parent
    prefix = f".{path.name}."
    if directory:
        tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix=".tmp", dir=parent))
    else:
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=".tmp" + path.suffix, dir=parent)
        os.close(fd)
        tmp = Path(name)
    # mkstemp/mkdtemp create owner-only entries; outputs should follow the umask
    # like any file the user creates.
    os.chmod(tmp, (0o777 if directory else 0o666) & ~_umask())
    try:
        yield tmp
        if directory:
            if path.exists():
                shutil.rmtree(path) if path.is_dir() else path.unlink()
            os.replace(tmp, path)
        else:
            os.replace(tmp, path)
    except BaseException:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        raise
