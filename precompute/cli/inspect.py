"""`vsprite inspect FILE`: summarise any vsprite file (sprites, bundle, texture)."""

from __future__ import annotations

import importlib

HELP = "summarise a .sprites, .vsb or .vtx file (--json, --sheet, --plots)"

#: kind -> "module:function"; each function takes (path, args) and prints.
DESCRIBERS = {
    "sprites": "precompute.extract.report:describe",
    "bundle": "precompute.graph.report:describe",
    "texture": "precompute.texture.report:describe",
}


def register(subparsers):
    p = subparsers.add_parser("inspect", help=HELP, description=HELP)
    p.add_argument("file", help="a .sprites, .vsb or .vtx file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--sheet", metavar="PNG",
                   help="(sprites, bundle) write a contact sheet of sample sprites with "
                        "velocity arrows")
    p.add_argument("--plots", metavar="DIR",
                   help="(bundle, texture) write PNG diagnostics into DIR")
    p.set_defaults(func=run)


def run(args):
    from engine.bundle import file_kind
    from engine.errors import VspriteError

    kind = file_kind(args.file)
    target = DESCRIBERS.get(kind)
    if target is None:
        raise VspriteError(f"{args.file}: unknown vsprite file kind {kind!r}")
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)(args.file, args)
