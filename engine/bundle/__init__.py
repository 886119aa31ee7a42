"""The vsprite file format: container, schemas, and bundle load/save.

See ``FORMAT.md`` in this folder for the fields and how to read them elsewhere.
"""

from ._bundle import Bundle, default_bundle_path, file_kind, load_bundle, save_bundle
from ._graph_file import Extent, GraphFile, MetaValue
from ._container import (FORMAT_VERSION, ArraySpec, Schema, read_container, read_meta,
                         validate, write_container)
from .schema import BUNDLE_SCHEMA, TEXTURE_SCHEMA

__all__ = [
    "Bundle", "load_bundle", "save_bundle", "default_bundle_path", "file_kind",
    "FORMAT_VERSION", "ArraySpec", "Schema", "read_container", "read_meta", "validate",
    "write_container", "BUNDLE_SCHEMA", "TEXTURE_SCHEMA", "GraphFile", "MetaValue", "Extent",
]
