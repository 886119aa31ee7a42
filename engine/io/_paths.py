"""No input is ever an output: one check every subcommand makes before any work.

``vsprite extract in.mp4 -o in.mp4`` used to exit 0 having replaced the footage by
its sprites. Every command hands its inputs and outputs to
:func:`check_inputs_and_outputs` first; two paths are the same if they resolve to
the same file (symbolic links, ``..``, hard links, case-insensitive filesystems).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import VspriteError


def _same(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist yet
        return False


def _inside(path: Path, folder: Path) -> bool:
    """``path`` lies within ``folder`` (resolved), or is it."""
    real, top = Path(os.path.realpath(path)), Path(os.path.realpath(folder))
    return real == top or top in real.parents


def check_inputs_and_outputs(inputs: dict, outputs: dict, folders: tuple = ()) -> None:
    """Refuse, in one line, an output that is an input or another output.

    Parameters
    ----------
    inputs, outputs : dict
        ``{label: path}``; the label is how the user gave it (``"VIDEO"``,
        ``"-o"``, ``"--plan"``). ``None`` paths (options not given) are skipped.
    folders : tuple
        Labels of outputs that are folders replaced as a whole (PNG frames): no
        input may lie inside one, since the old folder goes once the new one is in.

    Raises
    ------
    VspriteError
        ``OUT: --plan would overwrite the input SCENE; choose another output path``.
    """
    ins = [(label, Path(p)) for label, p in inputs.items() if p is not None]
    outs = [(label, Path(p)) for label, p in outputs.items() if p is not None]
    for k, (label, out) in enumerate(outs):
        for in_label, src in ins:
            if _same(out, src):
                raise VspriteError(f"{out}: the output {label} is the input {in_label}; it "
                                   f"would be overwritten, so choose another output path")
            if label in folders and _inside(src, out):
                raise VspriteError(f"{out}: the output folder {label} holds the input "
                                   f"{in_label} ({src}); choose another output path")
        for other_label, other in outs[:k]:
            if _same(out, other):
                raise VspriteError(f"{out}: {other_label} and {label} name the same file; "
                                   f"give each output its own path")
