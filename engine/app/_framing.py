"""Which camera and background suit a world: the pieces every demo needs."""

from __future__ import annotations

import numpy as np

from ..errors import VspriteError
from ..render import (Camera, ImageLayer, footage_camera, frame_box, mask_pixels,
                      occluders_from_mask, plate_camera)

#: Background colour of tanks that have no plate (dark water).
WATER = (0.09, 0.12, 0.16)


def background_for(bundle):
    """The bundle's background plate if it has one (``"plate"``), else :data:`WATER`."""
    return "plate" if bundle.background is not None else WATER


def foreground_for(bundle, mask) -> list:
    """Foreground layers from a ``mask`` of the plate (``(H, W)``, non-zero where a
    foreground object is): for floor footage with the footage's camera, upright
    occluders at their own depths that hide only the sprites behind them
    (:func:`~vsprite.render.occluders_from_mask`); otherwise the plate's masked
    pixels over the whole view, in front of every sprite."""
    plate = bundle.background
    if plate is None:
        raise VspriteError("a foreground mask needs a bundle with a background plate")
    camera = bundle.meta.get("camera")
    if bundle.meta.get("plane") == "ground" and camera is not None:
        return occluders_from_mask(mask, plate, camera)
    alpha = np.where(mask_pixels(mask, plate.shape[:2]), 255, 0).astype(np.uint8)
    return [ImageLayer(np.dstack([plate, alpha]), fit="cover")]


def camera_for(world, size=(1280, 720), fov_y: float = 40.0) -> Camera:
    """A camera that shows the whole tank of ``world`` in a ``size`` viewport.

    Side-view footage with a background plate gets :func:`~vsprite.render.plate_camera`
    when the tank's front face is the plate (:class:`~vsprite.World`'s default tank):
    sprites then line up with the footage's background. Floor footage whose
    bundle records the footage's camera (meta ``camera``) gets that camera
    (:func:`~vsprite.render.footage_camera`): the plate lines up with the floor and
    a creature where it was filmed is drawn at the size it had. Otherwise the camera
    frames the tank box, looking straight in for a side view and down onto the
    floor for ground-plane footage.
    """
    plate = world.bundle.background
    lo, hi = (np.asarray(b, np.float64) for b in world.bounds)
    if plate is not None and world.plane == "image":
        h, w = plate.shape[:2]
        front_is_plate = np.allclose([lo[0], lo[1], hi[0], hi[1], hi[2]],
                                     [-w / 2, -h / 2, w / 2, h / 2, 0.0])
        if front_is_plate:
            return plate_camera((w, h), size, fov_y=fov_y, depth=float(hi[2] - lo[2]))
    camera = world.bundle.meta.get("camera")
    frame = world.bundle.meta.get("frame_size")
    if world.plane == "ground" and camera is not None and frame:
        farthest = -float(world.bounds[0][2]) / float(camera["focal_px"])  # in focal lengths
        return footage_camera(camera, frame, size, far_depth=max(50.0, 2.0 * farthest))
    direction = (0.0, 0.0, 1.0) if world.plane == "image" else (0.0, 1.6, 1.0)
    return frame_box(lo, hi, size=size, fov_y=fov_y, direction=direction)
