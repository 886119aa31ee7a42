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
- The marker records each file vsprite wrote with its size and SHA-256, so it
  proves what it owns: a folder is replaced only if every file in it is listed
  and still has the recorded size and contents. A forged marker naming a user's
  file, a file the user edited since, anything unlisted, or a marker of an older
  vsprite (names only) is refused in one line before any work starts, checked
  again just before the swap, and nothing is deleted. After the swap, the old
  folder's files go one by one, and only those that are still the very files
  checked.
- Temporaries carry the writer's process id. A process killed outright leaves its
  temporaries behind; the next write of the same output removes those whose
  process no longer runs (and puts back an old folder that was parked mid-swap).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
from pathlib import Path

from ..errors import VspriteError
from ._inputs import read_input

#: The file inside every folder vsprite writes: what kind of output it is and which
#: files it wrote, with the size and SHA-256 of each, so that replacing it can never
#: delete anything of the user's.
MARKER = ".vsprite-output.json"
#: Version of the marker's layout. Version 1 (no "marker" key) listed names only
#: and proves nothing: such a folder is refused.
MARKER_VERSION = 2
#: A marker larger than this is not vsprite's (a million frames need about 120 MB).
_MAX_MARKER_BYTES = 256 << 20
_CHUNK = 1 << 20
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
    same ``kind``, but not a file and not a folder of the user's. "Earlier vsprite
    folder" is proven, not claimed: every file in it must be listed in its marker
    with the size and SHA-256 it still has (see the module's docstring).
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


def _check_replaceable(folder: Path, kind: str) -> dict:
    """Refuse to replace ``folder`` unless it is empty or provably vsprite's own of ``kind``.

    Returns the fingerprints of the files it may remove (:func:`_fingerprint`).
    """
    audit = _audit(folder)
    if audit.problem is None and audit.kind is not None and audit.kind != kind:
        raise VspriteError(f"{folder}: the folder is a vsprite output of another kind "
                           f"({audit.kind!r}, not {kind!r}); it is not replaced")
    if audit.problem is not None:
        raise VspriteError(audit.problem)
    return audit.owned


# ----------------------------------------------------------------- the marker

def _fingerprint(st: os.stat_result) -> tuple:
    """What identifies one version of a file: which file, its size, and when it changed.

    The ``ctime`` cannot be set by anyone (any write, rename or chmod moves it on),
    so a file with the same fingerprint has not been touched since.
    """
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


#: Files this process has hashed: fingerprint -> SHA-256. A folder checked before
#: the work and again at the swap is read once, not twice.
_HASHED: dict[tuple, str] = {}


def _sha256(path: Path, st: os.stat_result) -> str | None:
    """The SHA-256 of regular file ``path`` (lstat ``st``), or None if unreadable.

    Opened without following a symbolic link and without blocking, and read no
    further than ``st.st_size``.
    """
    key = _fingerprint(st)
    digest = _HASHED.get(key)
    if digest is not None:
        return digest
    flags = (os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
             | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
    try:
        fd = os.open(path, flags)
    except OSError:
        return None
    try:
        if _fingerprint(os.fstat(fd)) != key:
            return None  # changed since the lstat
        h = hashlib.sha256()
        left = st.st_size
        while left > 0:
            chunk = os.read(fd, min(_CHUNK, left))
            if not chunk:
                break
            h.update(chunk)
            left -= len(chunk)
        if left:
            return None  # shorter than it said
    except OSError:
        return None
    finally:
        os.close(fd)
    digest = h.hexdigest()
    _HASHED[key] = digest
    return digest


def _record(folder: Path, name: str) -> dict | None:
    """``{"size", "sha256"}`` of regular file ``folder/name``, or None."""
    try:
        st = os.lstat(folder / name)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    digest = _sha256(folder / name, st)
    return None if digest is None else {"size": st.st_size, "sha256": digest}


def _write_marker(folder: Path, kind: str) -> None:
    """Record every file in ``folder`` with its size and SHA-256 (hashed as written)."""
    files = {}
    for name in sorted(os.listdir(folder)):
        if name == MARKER:
            continue
        record = _record(folder, name)
        if record is not None:  # the writers write regular files only
            files[name] = record
    head = json.dumps({"written_by": "vsprite", "marker": MARKER_VERSION, "kind": kind})
    lines = ",\n".join(f"{json.dumps(name)}: {json.dumps(record)}"
                       for name, record in files.items())
    text = f"{head[:-1]}, \"files\": {{" + (f"\n{lines}\n" if lines else "") + "}}\n"
    (folder / MARKER).write_text(text, encoding="utf-8")  # one line per file


def _valid_name(name) -> bool:
    return (isinstance(name, str) and name not in ("", ".", "..", MARKER) and "/" not in name
            and os.sep not in name and (os.altsep is None or os.altsep not in name)
            and "\0" not in name)


def _valid_record(record) -> bool:
    if not isinstance(record, dict):
        return False
    size, digest = record.get("size"), record.get("sha256")
    return (isinstance(size, int) and not isinstance(size, bool) and size >= 0
            and isinstance(digest, str) and len(digest) == 64
            and all(c in "0123456789abcdef" for c in digest))


class _Audit:
    """What a folder's marker proves: its kind, the files that may go, or the problem.

    Attributes
    ----------
    kind : str or None
        The kind the marker records (None: no valid marker).
    owned : dict
        Name -> fingerprint of each file whose size and SHA-256 match the marker
        (all of them, even where there is a problem with others).
    problem : str or None
        Why the folder may not be replaced, as the one-line message (the first
        found); None if every entry in it is a listed file that still matches (or
        it is empty).
    """

    def __init__(self, kind=None, owned=None, problem=None):
        self.kind, self.owned, self.problem = kind, owned or {}, problem


def _audit(folder: Path) -> _Audit:
    """Check every entry of ``folder`` against its marker; never changes anything."""
    try:
        entries = set(os.listdir(folder))
    except OSError as exc:
        return _Audit(problem=f"{folder}: cannot read the existing output folder "
                              f"({exc.strerror})")
    if not entries:
        return _Audit()
    fix = "it is not replaced (choose a new folder name or empty it)"
    not_ours = f"{folder}: the folder exists and holds files vsprite did not write; {fix}"
    if MARKER not in entries:
        return _Audit(problem=not_ours)
    try:
        marker = json.loads(read_input(folder / MARKER, "vsprite's output marker",
                                       limit=_MAX_MARKER_BYTES).decode("utf-8"))
    except (VspriteError, ValueError, RecursionError):
        return _Audit(problem=not_ours)
    if not isinstance(marker, dict) or marker.get("written_by") != "vsprite":
        return _Audit(problem=not_ours)
    kind, files = marker.get("kind"), marker.get("files")
    if marker.get("marker") != MARKER_VERSION or not isinstance(files, dict):
        return _Audit(kind=kind, problem=(
            f"{folder}: the folder's {MARKER} records no sizes or hashes (an older "
            f"vsprite, or not vsprite's), so it cannot prove which files vsprite wrote; "
            f"it is not replaced (delete the folder yourself or choose another name)"))
    if not all(_valid_name(n) and _valid_record(r) for n, r in files.items()):
        return _Audit(kind=kind, problem=f"{folder}: the folder's {MARKER} is not a valid "
                                         f"vsprite marker; {fix}")
    problem = None
    extra = sorted(entries - set(files) - {MARKER})
    if extra:
        problem = (f"{folder}: the folder holds files vsprite did not write (such as "
                   f"{extra[0]!r}); {fix}")
    owned = {}
    for name in sorted(entries & set(files)):
        want = files[name]
        try:
            st = os.lstat(folder / name)
        except FileNotFoundError:
            continue  # gone since the listing: nothing to remove
        except OSError as exc:
            problem = problem or f"{folder}: cannot check {name!r} ({exc.strerror}); {fix}"
            continue
        if not stat.S_ISREG(st.st_mode):
            now = "a folder" if stat.S_ISDIR(st.st_mode) else "a link or special file"
            problem = problem or (f"{folder}: {name!r} is not the file vsprite wrote (it is "
                                  f"now {now}); it is kept and the folder is not replaced "
                                  f"(choose a new folder name)")
            continue
        if st.st_size != want["size"] or _sha256(folder / name, st) != want["sha256"]:
            problem = problem or (f"{folder}: {name!r} is not the file vsprite wrote (its "
                                  f"size or contents changed since); it is kept and the "
                                  f"folder is not replaced (choose a new folder name, or "
                                  f"move the file out)")
            continue
        owned[name] = _fingerprint(st)
    return _Audit(kind=kind, owned=owned, problem=problem)


def _remove_owned(folder: Path, owned: dict | None = None) -> list[str]:
    """Remove from ``folder`` only vsprite's own files, then the folder if it is empty.

    ``owned`` (name -> fingerprint, from :func:`_audit`) names the files that may go;
    each is removed only if it is still that very file. Without ``owned``, the
    folder is audited first. Returns the names kept (empty: the folder is gone).
    """
    if owned is None:
        owned = _audit(folder).owned
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return []
    except OSError:
        return [MARKER]
    kept = []
    for name in names:
        if name == MARKER:
            continue
        try:
            same = _fingerprint(os.lstat(folder / name)) == owned.get(name)
            if same:
                os.unlink(folder / name)
                continue
        except FileNotFoundError:
            continue
        except OSError:
            pass
        kept.append(name)
    if not kept:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(folder / MARKER)
        try:
            os.rmdir(folder)
        except FileNotFoundError:
            pass
        except OSError:
            with contextlib.suppress(OSError):
                return sorted(os.listdir(folder))
    return sorted(kept)


def _keep_aside(folder: Path, path: Path) -> Path:
    """Give a parked old folder that still holds files not proven vsprite's a visible
    name beside ``path`` (``NAME.kept``, ``NAME.kept-2``, ...); return it."""
    for n in range(1, 1000):
        aside = path.with_name(f"{path.name}.kept" + ("" if n == 1 else f"-{n}"))
        if os.path.lexists(aside):
            continue
        try:
            os.rename(folder, aside)
        except OSError:
            continue
        return aside
    return folder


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
    missing, which happens only if a run was killed between its two renames. An
    old output that a killed run had swapped out but not yet removed (it carries
    a marker) loses only the files its marker proves vsprite's; if anything else
    is in it, it is kept under a visible name (``NAME.kept``).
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
            if (stale.is_dir() and not stale.is_symlink()
                    and os.path.lexists(stale / MARKER)):
                if _remove_owned(stale):  # something in it is not provably vsprite's
                    _keep_aside(stale, path)
                    continue
            else:  # a file, or a folder being written when its run was killed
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
    owned: dict = {}
    committed = False
    try:
        yield tmp
        if directory:
            _write_marker(tmp, kind)
            # Again, now: the old folder may have changed during the work. (Unchanged
            # files were hashed by the first check and are not read again.)
            owned = _check_swappable(path, kind)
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
            _retire(old, owned, path)  # run removes the rest (a stale temporary)


def _check_swappable(path: Path, kind: str) -> dict:
    """At the swap: what is at ``path`` now may still be replaced; its removable files."""
    if not os.path.lexists(path):
        return {}
    if path.is_symlink():  # the link is replaced, what it points to is left alone
        return {}
    if not path.is_dir():
        raise VspriteError(f"{path}: cannot write output folder, a file of that name exists")
    return _check_replaceable(path, kind)


def _retire(old: Path, owned: dict, path: Path) -> None:
    """Remove the replaced folder ``old``: only the files checked at the swap."""
    if old.is_symlink():  # a link to a folder: the link goes, the folder stays
        _remove(old)
        return
    kept = _remove_owned(old, owned) if old.is_dir() else [old.name]
    if kept:  # changed between the check and the swap: nothing of it is lost
        aside = _keep_aside(old, path)
        from ._progress import note

        note(f"{path}: replaced; files of the old folder that changed meanwhile are kept "
             f"in {aside}")
