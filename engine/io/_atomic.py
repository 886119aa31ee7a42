"""Atomic outputs: write to a temporary sibling, then rename into place.

A run that fails or is interrupted (Ctrl-C, or even SIGKILL) never leaves a
half-written output, and never loses the previous one: the new file or folder is
complete before a single rename puts it in place.

- A file output is written to ``.NAME.vsprite-PID-XXXXXXXX.tmp.SUFFIX`` and renamed.
- A folder output (PNG frames) is written to a fresh sibling folder, marked as
  vsprite's own by a :data:`MARKER` file, and exchanged with the old folder in one
  step (``renameat2(RENAME_EXCHANGE)``; two renames where the filesystem lacks
  it). Only then is the old folder removed. An existing folder is replaced only if
  it is empty or an earlier vsprite output of the same kind: a folder of the
  user's is refused, never deleted.
- Temporaries carry the writer's process id. A process killed outright leaves its
  temporaries behind; the next write of the same output removes those whose
  process no longer runs (and puts back an old folder that was parked mid-swap).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import re
import shutil
import signal
import tempfile
import threading
from pathlib import Path

from ..errors import VspriteError

#: The file inside every folder vsprite writes: what kind of output it is and which
#: files it wrote, so that replacing it can never delete anything of the user's.
MARKER = ".vsprite-output.json"
#: The kind of folder :func:`vsprite.io.open_video_writer` writes.
FRAMES_KIND = "png-frames"

#: Outputs this process has put in place, in order (for a truthful Ctrl-C message).
_FINISHED: list[Path] = []


def finished_outputs(since: int = 0) -> list[Path]:
    """Outputs completed by this process, from the ``since``-th on (see ``len()``)."""
    return list(_FINISHED[since:])


def finished_count() -> int:
    return len(_FINISHED)


def check_output_path(path: str | os.PathLike, directory: bool = False,
                      kind: str = FRAMES_KIND) -> Path:
    """Fail early, in one line, if ``path`` cannot be written.

    Called before long work starts, so that a typo in ``-o`` does not cost a
    ten-minute extraction. ``directory`` says the output is a folder (a PNG
    sequence): it may replace an empty folder or an earlier vsprite folder of the
    same ``kind``, but not a file and not a folder of the user's.
    """
    path = Path(path)
    parent = path.parent
    if not parent.is_dir():
        raise VspriteError(f"{path}: cannot write output, folder {parent} does not exist")
    if not directory and path.is_dir():
        raise VspriteError(f"{path}: cannot write output, a folder of that name exists")
    if directory and path.exists() and not path.is_dir():
        raise VspriteError(f"{path}: cannot write output folder, a file of that name exists")
    if directory and path.is_dir():
        _check_replaceable(path, kind)
    if not os.access(parent, os.W_OK):
        raise VspriteError(f"{path}: cannot write output, folder {parent} is not writable")
    return path


def _check_replaceable(folder: Path, kind: str) -> None:
    """Refuse to replace ``folder`` unless it is empty or vsprite's own of ``kind``."""
    try:
        entries = set(os.listdir(folder))
    except OSError as exc:
        raise VspriteError(f"{folder}: cannot read the existing output folder "
                           f"({exc.strerror})") from None
    if not entries:
        return
    refuse = (f"{folder}: the folder exists and holds files vsprite did not write; "
              f"it is not replaced (choose a new folder name or empty it)")
    try:
        marker = json.loads((folder / MARKER).read_text(encoding="utf-8"))
        written = set(marker["files"]) if marker.get("written_by") == "vsprite" else None
        old_kind = marker.get("kind")
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        raise VspriteError(refuse) from None
    if written is None:
        raise VspriteError(refuse)
    if old_kind != kind:
        raise VspriteError(f"{folder}: the folder is a vsprite output of another kind "
                           f"({old_kind!r}, not {kind!r}); it is not replaced")
    extra = sorted(entries - written - {MARKER})
    if extra or any((folder / name).is_dir() and not (folder / name).is_symlink()
                    for name in entries - {MARKER}):
        example = f" (such as {extra[0]!r})" if extra else ""
        raise VspriteError(f"{folder}: the folder holds files vsprite did not write"
                           f"{example}; it is not replaced (choose a new folder name or "
                           f"empty it)")


# ----------------------------------------------------------------- temporaries

def _temporary_prefix(path: Path) -> str:
    return f".{path.name}.vsprite-{os.getpid()}-"


def _temporary_pattern(path: Path) -> re.Pattern:
    """Names of the temporaries of ``path``: ``.NAME.vsprite-PID-TOKEN.(tmp|old)...``."""
    return re.compile(rf"\.{re.escape(path.name)}\.vsprite-(\d+)-[A-Za-z0-9_]+\.(tmp|old)")


def _pid_running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, but another user's
        return True
    return True


def remove_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove what killed runs left of ``path``'s temporaries; return what was removed.

    Only names of ``path``'s own temporaries whose process no longer runs are
    touched. An old folder parked mid-swap (``.old``) is put back if ``path`` is
    missing, which happens only if a run was killed between its two renames.
    """
    path = Path(path)
    pattern = _temporary_pattern(path)
    removed = []
    try:
        names = os.listdir(path.parent)
    except OSError:
        return removed
    for name in names:
        match = pattern.match(name)
        if match is None or _pid_running(int(match.group(1))):
            continue
        stale = path.parent / name
        with contextlib.suppress(OSError):
            if match.group(2) == "old" and not os.path.lexists(path):
                os.rename(stale, path)
                continue
            _remove(stale)
            removed.append(stale)
    return removed


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _make_temporary(path: Path, directory: bool) -> Path:
    prefix = _temporary_prefix(path)
    try:
        if directory:
            tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix=".tmp", dir=path.parent))
        else:
            fd, name = tempfile.mkstemp(prefix=prefix, suffix=".tmp" + path.suffix,
                                        dir=path.parent)
            os.close(fd)
            tmp = Path(name)
        # mkstemp/mkdtemp create owner-only entries; outputs should follow the umask
        # like any file the user creates.
        os.chmod(tmp, (0o777 if directory else 0o666) & ~_umask())
    except OSError as exc:
        raise _write_error(path, exc) from None
    return tmp


def _write_error(path: Path, exc: OSError) -> VspriteError:
    reason = exc.strerror or str(exc) or type(exc).__name__
    return VspriteError(f"{path}: cannot write output ({reason})")


def _inside(filename, folder: Path) -> bool:
    if not filename:
        return False
    try:
        name = os.fspath(filename)
    except TypeError:
        return False
    return name == os.fspath(folder) or name.startswith(os.fspath(folder) + os.sep)


# ----------------------------------------------------------------- committing

@contextlib.contextmanager
def _interrupts_deferred():
    """Hold back Ctrl-C while an output is put in place and recorded as written.

    Without this, a KeyboardInterrupt landing between the rename and the record
    would make the closing message claim that nothing was written.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    try:
        previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    except (ValueError, OSError):  # no signals here (an embedded interpreter)
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        raise KeyboardInterrupt


def _exchange(a: Path, b: Path) -> bool:
    """Swap two names in one step (Linux ``renameat2``); False where unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), os.fspath(b))


def _swap_in_folder(tmp: Path, path: Path) -> Path | None:
    """Put folder ``tmp`` at ``path``; return where the old folder now is (or None)."""
    if not os.path.lexists(path):
        os.rename(tmp, path)
        return None
    if _exchange(tmp, path):
        return tmp
    # Two renames. The old folder is parked under a temporary's name, so a run
    # killed between them is undone by the next one (remove_stale_temporaries).
    old = tmp.with_name(tmp.name[:-len(".tmp")] + ".old")
    os.rename(path, old)
    os.rename(tmp, path)
    return old


def _write_marker(folder: Path, kind: str) -> None:
    files = sorted(name for name in os.listdir(folder) if name != MARKER)
    (folder / MARKER).write_text(json.dumps({"written_by": "vsprite", "kind": kind,
                                             "files": files}) + "\n", encoding="utf-8")


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, directory: bool = False, kind: str = FRAMES_KIND):
    """Yield a temporary path next to ``path``; move it to ``path`` on success.

    Parameters
    ----------
    path : path-like
        Final output path.
    directory : bool
        If true, the temporary path is a fresh folder (for PNG-sequence output)
        that replaces an empty folder or an earlier vsprite output at ``path``.
    kind : str
        For folders: the kind written into the marker and required of a folder
        being replaced.

    On any exception, including ``KeyboardInterrupt``, the temporary file or folder
    is removed, the old output is left as it was, and the exception propagates. A
    write failure (full disk, read-only or refusing filesystem) becomes one
    :class:`VspriteError` line naming ``path``.
    """
    path = check_output_path(path, directory=directory, kind=kind)
    remove_stale_temporaries(path)
    tmp = _make_temporary(path, directory)
    old = None
    committed = False
    try:
        yield tmp
        if directory:
            _write_marker(tmp, kind)
        with _interrupts_deferred():
            try:
                old = _swap_in_folder(tmp, path) if directory else os.replace(tmp, path)
            except OSError as exc:
                raise _write_error(path, exc) from None
            committed = True
            _FINISHED.append(path)
    except BaseException as exc:
        if not committed:
            _remove(tmp)
        if isinstance(exc, OSError) and (_inside(exc.filename, tmp)
                                         or _inside(getattr(exc, "filename2", None), tmp)):
            raise _write_error(path, exc) from None
        raise
    finally:
        if old is not None:  # the replaced folder; if this is interrupted, the next
            _remove(old)     # run removes the rest (a stale temporary by its name)
