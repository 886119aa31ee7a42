"""Importing the runtime of another checkout, for the benches' ``--baseline``.

A checkout from before the one import name holds the runtime as the top-level
package ``engine``; a later one maps ``engine/`` to ``vsprite``, which the
installed (editable) package would shadow. ``runtime_path`` gives the folder to
put first on ``sys.path`` (or ``PYTHONPATH``) and the import name to use.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

_NEW_LAYOUT = re.compile(r"^(from|import) vsprite\b|lazy_exports\(\"vsprite\"", re.M)


def runtime_path(checkout) -> tuple[Path, str]:
    """``(folder, name)``: with ``folder`` first on the path, ``import name`` (then
    ``name.sim``, ``name.render`` ...) is the runtime of ``checkout``."""
    checkout = Path(checkout).resolve()
    init = (checkout / "engine" / "__init__.py").read_text(encoding="utf-8")
    if not _NEW_LAYOUT.search(init):
        return checkout, "engine"
    # The checkout's engine/ folder as `vsprite`, through a link in a folder of its own.
    linked = Path(tempfile.mkdtemp(prefix="vsprite-bench-"))
    (linked / "vsprite").symlink_to(checkout / "engine")
    return linked, "vsprite"
