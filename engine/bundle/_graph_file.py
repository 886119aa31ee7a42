"""What sprite bundles and video textures share: a CSR transition graph and its settings."""

from __future__ import annotations

import numpy as np


class GraphFile:
    """Base of :class:`Bundle` and :class:`engine.texture.VideoTexture`.

    Subclasses set ``meta`` (with ``fps``, ``alpha`` and ``sigma``) and the
    arrays ``edge_offsets``, ``edge_target`` and ``edge_cost`` (FORMAT.md).
    """

    meta: dict
    edge_offsets: np.ndarray
    edge_target: np.ndarray
    edge_cost: np.ndarray

    @property
    def n_edges(self) -> int:
        return int(self.edge_target.shape[0])

    @property
    def fps(self) -> float:
        """Frame rate of the footage: the simulation's (or playback's) step rate."""
        return float(self.meta["fps"])

    @property
    def alpha(self) -> float:
        """Discount of the future cost."""
        return float(self.meta["alpha"])

    @property
    def sigma(self) -> float:
        """Temperature of the transition probabilities ``exp(-F / sigma)``."""
        return float(self.meta["sigma"])

    def successors(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Out-edges of node ``i`` (sprite or frame) as ``(targets, costs)``."""
        a, b = self.edge_offsets[i], self.edge_offsets[i + 1]
        return self.edge_target[a:b], self.edge_cost[a:b]
