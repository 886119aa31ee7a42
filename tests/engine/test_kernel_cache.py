"""numba's cache is stamped with every kernel source of the package (vsprite.kernel_cache)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from vsprite import kernel_cache

ROOT = Path(__file__).resolve().parents[2]


def test_every_cached_kernel_module_installs_the_locator_first():
    """A kernel module that forgot the import would be cached against its own file only."""
    missing = []
    for folder in ("engine", "precompute", "assets"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path.name == "kernel_cache.py":
                continue
            text = path.read_text(encoding="utf-8")
            first = text.find("cache=True")
            if first < 0:
                continue
            install = re.search(r"^import vsprite\.kernel_cache\b", text, re.M)
            if install is None or install.start() > first:
                missing.append(str(path.relative_to(ROOT)))
    assert missing == []


def test_the_stamp_follows_every_kernel_source(tmp_path):
    tree = tmp_path / "sim"
    shutil.copytree(ROOT / "engine" / "sim", tree, ignore=shutil.ignore_patterns("__pycache__"))
    before = kernel_cache.sources_stamp([tree])
    assert kernel_cache.sources_stamp([tree]) == before
    # An edit to a callee's file (the choice tables, called by the step) changes it ...
    choice = tree / "_choice.py"
    choice.write_text(choice.read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8")
    edited = kernel_cache.sources_stamp([tree])
    assert edited != before
    # ... a file without kernels does not.
    (tree / "notes.py").write_text("X = 1\n", encoding="utf-8")
    assert kernel_cache.sources_stamp([tree]) == edited


def test_vsprite_kernels_are_cached_under_the_package_stamp():
    from vsprite.sim import _drivers

    locator = _drivers.run_steps_serial._cache._impl.locator
    assert type(locator).__name__.startswith("Vsprite")
    assert locator.get_source_stamp() == kernel_cache.sources_stamp()
    sources = kernel_cache.kernel_sources()
    assert ROOT / "engine" / "sim" / "_step.py" in sources
    assert ROOT / "precompute" / "graph" / "_values.py" in sources


_COMPILE_ONE = """
import numpy as np
from vsprite.sim._choice import max_out_degree
print(max_out_degree(np.array([0, 2, 5], np.int64)))
"""


def test_a_cache_that_cannot_be_written_is_one_warning_not_a_failure(tmp_path):
    """A full disk (here: a 1 kB file-size limit) while numba saves a compiled
    kernel: the kernel still runs, the command goes on, and one line says why the
    next start will compile again."""
    import resource
    import signal
    import subprocess
    import sys

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past it fails (EFBIG)
        resource.setrlimit(resource.RLIMIT_FSIZE, (1024, 1024))

    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", _COMPILE_ONE], capture_output=True,
                          text=True, env=env, preexec_fn=limit, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "3"
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vsprite: warning: cannot save compiled "
                                                   "kernels in "), done.stderr
    assert not list((tmp_path / "cache").rglob("*.tmp.*"))  # nothing half-written
