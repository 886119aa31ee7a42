"""Foreground objects of floor footage that creatures pass behind (a lamp post, a
tripod), from a mask of the plate.

Each connected part of the mask stands on the floor at its lowest row, so the
footage's camera (:func:`~vsprite.render.footage_camera`) gives its depth the same
way the extractor gives a creature's: ``depth = height / (row - horizon)``. The
part becomes an upright world-space :class:`ImageLayer` at that depth, showing
the plate's pixels under the mask; drawn depth-tested after the sprites, it
hides the sprites behind it and none in front.
"""

from __future__ import annotations

import numpy as np

from ..errors import VspriteError
from ._layers import ImageLayer

#: Mask parts smaller than this many pixels are ignored (speckle in a hand-made mask).
MIN_PART_PIXELS = 12


def mask_pixels(mask, shape) -> np.ndarray:
    """A foreground mask as ``(H, W)`` bool: a grey or RGB image's white (>= 128), an
    RGBA or grey-alpha image's alpha, or a bool array; it must be ``shape``."""
    mask = np.asarray(mask)
    if mask.ndim == 3:
        mask = mask[..., -1] if mask.shape[2] in (2, 4) else mask.max(axis=2)
    if mask.shape != tuple(shape):
        raise VspriteError(f"the foreground mask is {mask.shape[1]}x{mask.shape[0]}, but the "
                           f"footage is {shape[1]}x{shape[0]}")
    return mask >= 128 if mask.dtype == np.uint8 else mask.astype(bool)


def occluders_from_mask(mask, plate, camera: dict) -> list[ImageLayer]:
    """World-space foreground layers for the parts of ``mask``.

    Parameters
    ----------
    mask : ndarray, (H, W) bool or uint8
        Non-zero (or alpha >= 128) where the plate shows a foreground object;
        the footage's size.
    plate : ndarray, (H, W, 3) uint8
        The background plate (the bundle's ``background``).
    camera : dict
        The bundle's ``camera`` metadata (FORMAT.md, "The footage's camera").
    """
    from scipy import ndimage

    plate = np.asarray(plate)
    solid = mask_pixels(mask, plate.shape[:2])
    focal, height = float(camera["focal_px"]), float(camera["height"])
    horizon = float(camera["horizon_row"])
    cx = float(camera.get("centre", ((plate.shape[1] - 1) / 2.0,))[0])
    labels, count = ndimage.label(solid)
    layers = []
    for part, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None:
            continue
        inside = labels[box] == part
        if inside.sum() < MIN_PART_PIXELS:
            continue
        y0, y1 = box[0].start, box[0].stop
        x0, x1 = box[1].start, box[1].stop
        gap = (y1 - 0.5) - horizon  # its foot: the lower edge of its lowest row
        if gap <= 1.0:
            continue  # above the horizon: not standing on the floor we walk on
        depth = height / gap
        rgba = np.zeros((y1 - y0, x1 - x0, 4), np.uint8)
        rgba[..., :3] = plate[box]
        rgba[..., 3] = np.where(inside, 255, 0)
        # Pixel edges (u - 0.5, v - 0.5 in pixel-centre coordinates) to the plane
        # z = -focal * depth of the level footage camera at height `height`.
        rect = ((x0 - 0.5 - cx) * depth, height - (y1 - 0.5 - horizon) * depth,
                (x1 - 0.5 - cx) * depth, height - (y0 - 0.5 - horizon) * depth)
        layers.append(ImageLayer(rgba, rect=rect, z=-focal * depth))
    return layers
