"""`vsprite inspect FILE`: summarise any vsprite file (sprites, bundle, texture)."""

from __future__ import annotations

import importlib

HELP = "summarise a .sprites, .vsb or .vtx file (--json, --sheet, --plots)"

#: kind -> "module:function"; each function takes (path, args) and prints.
DESCRIBERS = {
    "sprites": "vsprite.precompute.extract.report:describe",
    "bundle": "vsprite.precompute.graph.report:describe",
    "texture": "vsprite.precompute.texture.report:describe",
}


def register(subparsers):
    p = subparsers.add_parser("inspect", help=HELP, description=HELP)
    p.add_argument("file", help="a .sprites, .vsb or .vtx file, or 'default' (the fish "
                                "bundle that ships with vsprite)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--sheet", metavar="PNG",
                   help="(sprites, bundle) write a contact sheet of sample sprites with "
                        "velocity arrows")
    p.add_argument("--plots", metavar="DIR",
                   help="(bundle, texture) write PNG diagnostics into DIR")
    p.add_argument("--quality", action="store_true",
                   help="(bundle) measure the steering: repetition, heading error at 16 "
                        "goals (and which of them the footage holds), turn latency, "
                        "jitter, pointer reach (a few seconds)")
    p.set_defaults(func=run)


def run(args):
    from vsprite.bundle import file_kind
    from vsprite.errors import VspriteError
    from vsprite.cli.conventions import bundle_file
    from vsprite.io import check_inputs_and_outputs
    from vsprite.cli.stdout import refuse_stdout

    refuse_stdout("--sheet", args.sheet, "the contact sheet")
    refuse_stdout("--plots", args.plots, "plots (a folder of PNGs)", give="a folder name")
    args.file = str(bundle_file(args.file))  # 'default': the fish that ships
    check_inputs_and_outputs({"FILE": args.file}, {"--sheet": args.sheet, "--plots": args.plots})
    if args.sheet is not None:
        check_sheet_path(args.sheet)
    if args.plots is not None:
        check_plots_folder(args.plots)
    kind = file_kind(args.file)
    target = DESCRIBERS.get(kind)
    if getattr(args, "quality", False) and kind == "bundle":
        target = "vsprite.precompute.graph.quality:describe"
    if target is None:
        raise VspriteError(f"{args.file}: unknown vsprite file kind {kind!r}")
    module, func = target.split(":")
    try:
        return getattr(importlib.import_module(module), func)(args.file, args)
    except OSError as exc:
        # A filesystem that passes the checks above and still refuses the write
        # (/proc, a full disk, a folder removed meanwhile): one line, not a traceback.
        output = _output_of(exc, args)
        if output is None:
            raise
        raise VspriteError(f"{output}: cannot write {_label(output, args)} "
                           f"({exc.strerror or exc})") from None


def check_sheet_path(sheet) -> None:
    """``--sheet`` writes a PNG: refuse another suffix (a PNG named .txt or .vsb)."""
    from pathlib import Path

    from vsprite.errors import VspriteError
    from vsprite.io import check_output_path

    if Path(sheet).suffix.lower() != ".png":
        raise VspriteError(f"{sheet}: --sheet writes a PNG image; give a name ending in .png")
    check_output_path(sheet)


def check_plots_folder(folder) -> None:
    """``--plots DIR``: DIR, or the folder it is made in, must exist and be writable."""
    import os
    from pathlib import Path

    from vsprite.errors import VspriteError

    folder = Path(folder)
    if folder.exists():
        if not folder.is_dir():
            raise VspriteError(f"{folder}: --plots needs a folder, and a file of that name "
                               f"exists")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise VspriteError(f"{folder}: cannot write plots, the folder is not writable")
        return
    parent = folder.parent
    if not parent.is_dir():
        raise VspriteError(f"{folder}: cannot write plots, folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise VspriteError(f"{folder}: cannot write plots, folder {parent} is not writable")


def _output_of(exc: OSError, args):
    """The ``--sheet`` file or ``--plots`` folder an OSError is about, or None."""
    import os

    for name in (exc.filename, getattr(exc, "filename2", None)):
        if not name:
            continue
        name = os.path.abspath(os.fspath(name))
        for out in (args.sheet, args.plots):
            if out is None:
                continue
            out = os.path.abspath(os.fspath(out))
            if name == out or name.startswith(out.rstrip(os.sep) + os.sep):
                return out
    return None


def _label(output, args) -> str:
    import os

    sheet = args.sheet and os.path.abspath(os.fspath(args.sheet))
    return "the contact sheet" if output == sheet else "plots"
