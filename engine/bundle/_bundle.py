"""Load and save sprite bundles (``.vsb``): the contract between precompute and engine."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import BundleError
from ._container import read_container, read_meta, write_container
from ._graph_file import GraphFile
from ._schema import BUNDLE_SCHEMA

DEFAULT_BUNDLE_NAME = "fish.vsb"


def default_bundle_path() -> Path:
    """The fish bundle that ships with vsprite (``assets/fish.vsb``)."""
    from importlib.resources import files

    return Path(os.fspath(files("assets") / DEFAULT_BUNDLE_NAME))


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
    @property
    def n_sprites(self) -> int:
        return int(self.tiles.shape[0])

    @property
    def tile_size(self) -> int:
        return int(self.tiles.shape[1])

    @property
    def blend_frames(self) -> int:
        return int(self.meta["blend_frames"])

    @property
    def tile_scale(self) -> float:
        """Tile pixels per world unit (world unit = one source pixel at depth 1)."""
        return float(self.meta["tile_scale"])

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
