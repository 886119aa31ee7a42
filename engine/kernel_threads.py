"""Which threads run vsprite's parallel kernels: a layer that survives ``fork``.

numba's parallel loops (``prange``) run on a *threading layer*. Where TBB is not
found, numba picks GNU OpenMP, and a process that has run one parallel loop on
GNU OpenMP cannot run another in a child it forks: the child prints
"fork() called from a process already using GNU OpenMP, this is unsafe" and is
terminated. A game or a batch script that uses ``multiprocessing`` (whose start
method is ``fork`` on Linux) after stepping a World lost its workers that way.

So, unless the user chose a layer (``NUMBA_THREADING_LAYER``), vsprite asks for
TBB, which is both fork-safe and thread-safe, and installs with the package
(the ``tbb`` wheel) where one is published. pip puts the wheel's ``libtbb`` in
the environment's ``lib`` folder, where the dynamic loader does not look; it is
loaded from there by path first, so that numba's TBB layer finds it by name.

Where TBB cannot be had, the layer stays numba's default and :func:`parallel_safe`
turns false in a child forked after a GNU OpenMP loop ran: the World then steps
on its serial drivers there, which give the same bits (``vsprite.sim._drivers``).

Every kernel module imports this (through ``vsprite.kernel_cache``) before its
first parallel loop can run.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

import numba

__all__ = ["layer_choice", "parallel_safe"]

#: How the layer was chosen: ``"tbb"`` (vsprite's pick), ``"user"`` (the
#: environment named one) or ``"default"`` (no TBB: numba's own order).
_CHOICE = "default"
_FORKED_AFTER_GNU_OPENMP = False


def _load_tbb() -> bool:
    """Make ``libtbb.so.12`` loadable by name; True when numba's TBB layer imports."""
    for folder in {Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"}:
        for name in ("libtbb.so.12", "libtbb.12.dylib", "tbb12.dll"):
            candidate = folder / name
            if candidate.is_file():
                try:
                    ctypes.CDLL(str(candidate), mode=getattr(ctypes, "RTLD_GLOBAL", 0))
                except OSError:
                    continue
    try:
        from numba.np.ufunc import tbbpool  # noqa: F401  (needs libtbb by name)
    except (ImportError, OSError):
        return False
    return True


def _choose_layer() -> None:
    global _CHOICE
    has_tbb = _load_tbb()  # also where the user asks for TBB themselves
    if os.environ.get("NUMBA_THREADING_LAYER"):
        _CHOICE = "user"
    elif has_tbb:
        numba.config.THREADING_LAYER = "tbb"
        _CHOICE = "tbb"


def _after_fork_in_child() -> None:
    global _FORKED_AFTER_GNU_OPENMP
    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel loop ran in the parent: any layer starts fresh
        return
    if layer == "omp":
        from numba.np.ufunc import omppool

        if getattr(omppool, "openmp_vendor", "GNU") == "GNU":
            _FORKED_AFTER_GNU_OPENMP = True


def layer_choice() -> str:
    """``"tbb"``, ``"user"`` or ``"default"``: how the threading layer was picked."""
    return _CHOICE


def parallel_safe() -> bool:
    """False in a child forked after a GNU OpenMP parallel loop ran in the parent:
    another parallel loop would terminate it."""
    return not _FORKED_AFTER_GNU_OPENMP


_choose_layer()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
