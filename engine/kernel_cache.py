"""numba's on-disk kernel cache, kept fresh across vsprite's kernel modules.

numba checks a cached function against its own source file only. vsprite's
kernels call kernels in other files (the step calls the choice and the
flocking passes, the build calls ``vsprite.sim.policy``), so an edit to a callee,
or an upgrade that changes only the callee's file, would leave a stale compiled
caller in the cache and run old code without a word. Importing this module
(every kernel module does, before its first ``@numba.njit(cache=True)``)
registers a cache locator that stamps vsprite's kernels with a hash of every
kernel source of the package instead: any change recompiles all of them once.

The stamp covers the ``.py`` files that mention numba under the runtime
(``vsprite``) and offline (``vsprite.precompute``) folders.

Saving to the cache is best effort for vsprite's kernels: a full disk or a
read-only cache folder is one warning, and the command goes on with the kernels
it compiled (numba would raise, and a render whose output has room would fail).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import sys
from pathlib import Path

from numba.core import caching

# Every kernel module imports this one before its first kernel: the place to pick
# the threading layer before a parallel loop can start (see there).
from . import kernel_threads  # noqa: F401

__all__ = ["kernel_sources", "sources_stamp"]

_RUNTIME = Path(__file__).resolve().parent


@functools.cache
def _package_folders() -> tuple[Path, ...]:
    folders = [_RUNTIME]
    spec = importlib.util.find_spec(f"{__package__}.precompute")
    if spec is not None and spec.submodule_search_locations:
        folders += [Path(p).resolve() for p in spec.submodule_search_locations]
    return tuple(sorted(set(folders)))


def kernel_sources(folders=None) -> list[Path]:
    """The ``.py`` files under ``folders`` (default: the package's) that use numba."""
    found = set()
    for folder in _package_folders() if folders is None else folders:
        for path in Path(folder).rglob("*.py"):
            if "__pycache__" not in path.parts and b"numba" in path.read_bytes():
                found.add(path.resolve())
    return sorted(found)


def sources_stamp(folders=None) -> str:
    """A hash of every kernel source's path and content: changes when any of them does."""
    digest = hashlib.sha256()
    for path in kernel_sources(folders):
        digest.update(str(path).encode())
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


_STAMP: str | None = None


def _stamp() -> str:
    global _STAMP
    if _STAMP is None:
        _STAMP = sources_stamp()
    return _STAMP


def _ours(py_file: str) -> bool:
    try:
        path = Path(py_file).resolve()
    except OSError:
        return False
    return any(folder == path.parent or folder in path.parents for folder in _package_folders())


def _locator(base):
    """``base`` (one of numba's file-backed locators), stamped with the package's hash."""

    class Locator(base):
        def get_source_stamp(self):
            return _stamp()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _ours(py_file):
                return None
            return super().from_function(py_func, py_file)

    Locator.__name__ = Locator.__qualname__ = f"Vsprite{base.__name__.lstrip('_')}"
    Locator.vsprite = True
    return Locator


_SAVE_FAILED: list[str] = []


def _best_effort(save_overload):
    """numba's ``Cache.save_overload``, where a failed save of one of vsprite's
    kernels (a full disk, a read-only cache folder) is a warning, not the end of
    the command: the kernel is compiled and runs; only the next start pays again."""

    @functools.wraps(save_overload)
    def save(self, sig, data):
        try:
            save_overload(self, sig, data)
        except OSError as exc:
            if not getattr(self._impl.locator, "vsprite", False) or exc.errno is None:
                raise
            if not _SAVE_FAILED:  # once per process: one cause, many kernels
                _SAVE_FAILED.append(str(self._cache_path))
                print(f"vsprite: warning: cannot save compiled kernels in "
                      f"{self._cache_path} ({exc.strerror}); they will be compiled "
                      f"again next time", file=sys.stderr)

    save.vsprite_best_effort = True
    return save


def _install() -> None:
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
    if getattr(impl, "_vsprite_locators", False):
        return
    # numba's own order (a NUMBA_CACHE_DIR first, then __pycache__, then the
    # user-wide folder), each stamped with the package hash.
    names = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    bases = [getattr(caching, n, None) or getattr(caching, "_" + n) for n in names]
    impl._locator_classes = [_locator(b) for b in bases] + list(impl._locator_classes)
    impl._vsprite_locators = True
    if not getattr(caching.Cache.save_overload, "vsprite_best_effort", False):
        caching.Cache.save_overload = _best_effort(caching.Cache.save_overload)


_install()
