"""Load and save sprite bundles (``.vsb``): the contract between precompute and engine."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import BundleError
from ._container import read_container, read_meta, write_container
from ._graph_file import Extent, GraphFile, MetaValue
from .schema import BUNDLE_SCHEMA

DEFAULT_BUNDLE_NAME = "fish.vsb"


def default_bundle_path() -> Path:
    """The fish bundle that ships with vsprite (``assets/fish.vsb``)."""
    from importlib.resources import files

    return Path(os.fspath(files("vsprite.assets") / DEFAULT_BUNDLE_NAME))


class Bundle(GraphFile):
    """A loaded, validated sprite bundle.

    Attributes mirror the arrays described in ``FORMAT.md``: ``tiles``,
    ``tile_bounds``, ``velocity``, ``depth``, ``scale``, ``run``, ``frame``,
    ``mirrored``, ``source_index``, ``edge_offsets``, ``edge_target``,
    ``edge_cost``, ``directions``, ``direction_cost``, ``value_direction``,
    ``value_free`` and optionally ``background``. ``meta`` holds the metadata.
    """

    def __init__(self, meta: dict, arrays: dict, path: Path | None = None):
        self.meta = dict(meta)
        self.path = path
        self._arrays = arrays
        for name in BUNDLE_SCHEMA.arrays:
            setattr(self, name, arrays.get(name))

    # Scalar settings, named as the runtime uses them.
    n_sprites = Extent("tiles", 0)
    tile_size = Extent("tiles", 1)
    blend_frames = MetaValue(int)
    tile_scale = MetaValue(float, "Tile pixels per world unit (world unit = one source pixel "
                                  "at depth 1).")

    def arrays(self) -> dict:
        """All arrays by name (shared, not copied)."""
        return dict(self._arrays)

    def __repr__(self):
        name = self.path.name if self.path else "<memory>"
        return (f"<Bundle {name}: {self.n_sprites} sprites, {self.n_edges} edges, "
                f"{len(self.directions)} directions, tile {self.tile_size}>")


def load_bundle(path=None) -> Bundle:
    """Load and validate a sprite bundle.

    Parameters
    ----------
    path : path-like, optional
        A ``.vsb`` file; default: the fish bundle that ships in ``assets/``.

    Raises
    ------
    BundleError
        If the file is missing, corrupt, of another kind, from a newer vsprite, or
        holds any array of the wrong dtype, shape or index range.
    """
    path = default_bundle_path() if path is None else Path(path)
    if not path.exists() and path == default_bundle_path():
        raise BundleError(f"{path}: the default bundle is missing from this installation")
    meta, arrays = read_container(path, BUNDLE_SCHEMA)
    return Bundle(meta, arrays, path)


def save_bundle(path, meta: dict, arrays: dict, compress=()) -> Path:
    """Validate and write a bundle atomically; see ``FORMAT.md`` for the fields."""
    return write_container(path, "bundle", meta, arrays, compress=compress, schema=BUNDLE_SCHEMA)


def file_kind(path) -> str:
    """The ``kind`` of any vsprite file (``"sprites"``, ``"bundle"``, ``"texture"``)."""
    return str(read_meta(path).get("kind"))
