"""Which camera and background suit a world: the pieces every demo needs."""

from __future__ import annotations

import numpy as np

from ..render import Camera, frame_box, plate_camera

#: Background colour of tanks that have no plate (dark water).
WATER = (0.09, 0.12, 0.16)


def background_for(bundle):
    """The bundle's background plate if it has one (``"plate"``), else :data:`WATER`."""
    return "plate" if bundle.background is not None else WATER


def camera_for(world, size=(1280, 720), fov_y: float = 40.0) -> Camera:
    """A camera that shows the whole tank of ``world`` in a ``size`` viewport.

    Side-view footage with a background plate gets :func:`~engine.render.plate_camera`
    when the tank's front face is the plate (:class:`~engine.World`'s default tank):
    sprites then line up with the footage's background. Otherwise the camera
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
    direction = (0.0, 0.0, 1.0) if world.plane == "image" else (0.0, 1.6, 1.0)
    return frame_box(lo, hi, size=size, fov_y=fov_y, direction=direction)
