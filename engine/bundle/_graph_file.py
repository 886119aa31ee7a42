"""What sprite bundles and video textures share: a CSR transition graph and its settings."""

from __future__ import annotations

import numpy as np


class MetaValue:
    """A read-only attribute that is ``kind(meta[name])`` of the file's metadata
    (``default`` where an optional key is absent)."""

    _REQUIRED = object()

    def __init__(self, kind, doc: str | None = None, default=_REQUIRED):
        self.kind, self.default = kind, default
        self.__doc__ = doc

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        if self.default is MetaValue._REQUIRED:
            return self.kind(obj.meta[self.name])
        return self.kind(obj.meta.get(self.name, self.default))

    def __set__(self, obj, value):
        raise AttributeError(f"{self.name} is read from the file's metadata")


class Extent:
    """A read-only attribute that is the length of axis ``axis`` of array ``array``."""

    def __init__(self, array: str, axis: int, doc: str | None = None):
        self.array, self.axis = array, axis
        self.__doc__ = doc

    def __get__(self, obj, owner=None):
        return self if obj is None else int(getattr(obj, self.array).shape[self.axis])

    def __set__(self, obj, value):
        raise AttributeError(f"the size of {self.array} is read from the array")


class GraphFile:
    """Base of :class:`Bundle` and :class:`vsprite.texture.VideoTexture`.

    Subclasses set ``meta`` (with ``fps``, ``alpha`` and ``sigma``) and the
    arrays ``edge_offsets``, ``edge_target`` and ``edge_cost`` (FORMAT.md).
    """

    meta: dict
    edge_offsets: np.ndarray
    edge_target: np.ndarray
    edge_cost: np.ndarray

    n_edges = Extent("edge_target", 0)
    fps = MetaValue(float, "Frame rate of the footage: the simulation's (or playback's) step rate.")
    alpha = MetaValue(float, "Discount of the future cost.")
    sigma = MetaValue(float, "Temperature of the transition probabilities ``exp(-F / sigma)``.")

    def successors(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Out-edges of node ``i`` (sprite or frame) as ``(targets, costs)``."""
        a, b = self.edge_offsets[i], self.edge_offsets[i + 1]
        return self.edge_target[a:b], self.edge_cost[a:b]
