"""The weights of the sprite distance (no heavy imports: the CLI reads the defaults)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CostWeights:
    """Weights of the terms of the sprite distance (all squared terms add).

    ``D[i, j]^2 = image * mean_px |rgb_i - rgb_j|^2 + alpha * mean_px (a_i - a_j)^2
    + velocity * |v_i - v_j|^2 / s^2 + area * (A_i - A_j)^2 / Abar^2``

    with colours and alpha in [0, 1] (premultiplied RGB), ``mean_px`` the mean over
    tile pixels, ``s`` the RMS speed of the set and ``Abar`` its mean area. An
    image term of 1 therefore means "RMS per-pixel difference", and a velocity
    term of 1 means "a velocity difference as large as a typical speed".

    Parameters
    ----------
    image : float
        Weight of the premultiplied RGB difference.
    alpha : float
        Weight of the alpha difference (the silhouette penalty: foreground against
        background). The colour channels already differ there (premultiplied), so
        this adds to that.
    velocity : float
        Weight of the velocity difference (direction and magnitude).
    area : float
        Weight of the relative area difference.
    """

    image: float = 1.0
    alpha: float = 1.0
    velocity: float = 0.2
    area: float = 0.01

    def __post_init__(self):
        for name in ("image", "alpha", "velocity", "area"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"cost weight {name} = {value} must be finite and >= 0")
