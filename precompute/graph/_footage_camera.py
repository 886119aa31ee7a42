"""The footage's camera for a floor seen at an angle, from the extracted sprites.

The extractor reads depth on a floor from the row of each creature's lowest
point: ``z = h / (v - v_h)`` with ``v_h`` the horizon row and ``h`` the height
of the camera above the floor, in world units (one source pixel at depth 1).
That is exactly the image of a floor under a pinhole camera at height ``h``
whose horizon is row ``v_h`` (for a camera tilted by ``t``, the depth along its
axis is ``f h / ((v - v_h) cos t)``: the same law). The bundle records that
camera, so the engine can put the game camera where the footage's was and play
every creature at the size and place it had (FORMAT.md, "The footage's camera").
"""

from __future__ import annotations

import numpy as np


def footage_camera_meta(meta: dict, arrays: dict) -> dict | None:
    """The bundle's ``camera`` metadata, or None if the footage is not a floor.

    ``height`` is the median over the original (unmirrored) sprites of
    ``depth * (bottom - v_h)``: exact for the ``row`` depth cue, and the camera
    that fits the sprites best for ``fused``.
    """
    if meta.get("plane") != "ground" or "horizon_row" not in meta or "focal_px" not in meta:
        return None
    horizon = float(meta["horizon_row"])
    focal = float(meta["focal_px"])
    size = meta.get("frame_size")
    if size is None or not (np.isfinite(horizon) and np.isfinite(focal) and focal > 0):
        return None
    centre = meta.get("image_centre") or [(size[0] - 1) / 2.0, (size[1] - 1) / 2.0]
    depth = np.asarray(arrays["depth"], np.float64)
    bottom = np.asarray(arrays["bbox"], np.float64)[:, 3] - 0.5  # lower edge of the lowest row
    original = np.asarray(arrays.get("mirrored", np.zeros(len(depth))), bool) == 0
    gap = bottom[original] - horizon
    ok = (gap > 0) & np.isfinite(depth[original])
    if not ok.any():
        return None
    height = float(np.median(depth[original][ok] * gap[ok]))
    tilt = float(np.degrees(np.arctan2(float(centre[1]) - horizon, focal)))
    return {"focal_px": round(focal, 4), "horizon_row": round(horizon, 3),
            "centre": [round(float(c), 3) for c in centre], "height": round(height, 4),
            "tilt_deg": round(tilt, 3)}
