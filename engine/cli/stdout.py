"""``-o -``: an output on standard output, for every command the same way.

* Videos (``render``, ``texture``, ``animate``) stream a fragmented MP4
  (:func:`vsprite.io.open_video_writer` with ``"-"``): ``vsprite render -o - | ffplay -``.
* Files (``extract``'s ``.sprites``, ``build``/``make``'s ``.vsb``, ``texture
  --save-graph``'s ``.vtx``) are written to a temporary file, as usual, and copied
  to standard output once complete (:func:`file_or_stdout`).
* Every other output option refuses ``-`` in one line (:func:`refuse_stdout`):
  ``synth -o`` (the ground truth goes beside the video), ``make --keep-sprites``,
  ``animate --plan``, ``inspect --sheet`` and ``--plots``, ``play --fallback-output``.

Standard output then carries the output alone: the result line goes to stderr
(:func:`result_line`), and a terminal is refused before any work.
"""

from __future__ import annotations

import contextlib
import shutil
import sys
import tempfile
from pathlib import Path

from ..io import STDOUT, check_stdout_output, is_stdout
from ._run import _naming_stdout

__all__ = ["STDOUT", "is_stdout", "check_output", "check_stdout_output", "file_or_stdout",
           "refuse_stdout", "result_line", "shown"]


def refuse_stdout(option: str, value, what: str, give: str = "a file name") -> None:
    """Refuse ``option -`` in one line, for an output that cannot be standard output.

    ``what`` completes "writing to standard output is not supported for ...".
    """
    if is_stdout(value):
        from ..errors import VspriteError

        raise VspriteError(f"{option} -: writing to standard output is not supported for "
                           f"{what}; give {give}")


def check_output(inputs: dict, output, what: str, others: dict | None = None,
                 folder: bool = False, label: str = "-o") -> None:
    """Before any work: ``output`` (a path, or ``-``) can be written, and is no input.

    ``what`` names the output for a refusal ("a bundle"); ``others`` are the
    command's other outputs (``{label: path}``); ``folder`` says ``output`` is a
    folder of PNGs. A video on standard output (``what`` "the video") is refused
    on a terminal with a hint to pipe it into a player.
    """
    from ..io import check_inputs_and_outputs, check_output_path

    stdout = is_stdout(output)
    outputs = {label: None if stdout else output, **(others or {})}
    check_inputs_and_outputs(inputs, outputs, folders=(label,) if folder and not stdout else ())
    if stdout:
        if what == "the video":
            check_stdout_output()
        else:
            check_stdout_output(what, hint="")
    else:
        check_output_path(output, directory=folder)


def shown(output) -> str:
    """How a message names an output: ``standard output`` for ``-``."""
    return "standard output" if is_stdout(output) else str(output)


def result_line(message: str, output) -> None:
    """The result line: on stdout, or on stderr when stdout carries ``output`` itself."""
    if is_stdout(output):
        print(message, file=sys.stderr, flush=True)
    else:
        print(message, flush=True)


@contextlib.contextmanager
def file_or_stdout(output, name: str):
    """Yield the path to write ``output`` to: itself, or for ``-`` a temporary file
    named ``name`` whose bytes are copied to standard output once it is complete.

    The temporary (in the system's temporary folder, ``$TMPDIR``) is removed
    whatever happens. A failure of standard output raises an ``OSError`` naming
    ``<stdout>``.
    """
    if not is_stdout(output):
        yield Path(output)
        return
    check_stdout_output(name, hint="")
    with tempfile.TemporaryDirectory(prefix="vsprite-stdout-") as folder:
        path = Path(folder) / name
        yield path
        copy_to_stdout(path)


def copy_to_stdout(path) -> None:
    """Copy the bytes of file ``path`` to standard output, after any text before them."""
    out = sys.stdout
    try:
        out.flush()
        with open(path, "rb") as f:
            shutil.copyfileobj(f, out.buffer, 1 << 20)
        out.buffer.flush()
    except OSError as exc:
        if getattr(exc, "filename", None):  # the temporary itself: not stdout's fault
            raise
        raise _naming_stdout(exc)
