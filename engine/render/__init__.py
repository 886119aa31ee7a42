"""Real-time rendering of video sprites: billboards in a perspective 3D scene (moderngl).

A :class:`Renderer` draws arrays of sprite positions and tile indices as camera-facing
textured quads, with a background layer, optional soft ground shadows and an optional
foreground layer, into an offscreen framebuffer (headless, EGL) or a window. A
:class:`Camera` holds the view; :func:`frame_box` frames a box such as the tank.

World conventions: right-handed, x right, y up, z toward the viewer; the default
camera sits on +z looking toward -z. One world unit is one source pixel at depth 1;
a billboard is ``bundle.tile_size / bundle.tile_scale`` world units wide, centred on
its position. Pixel coordinates have the origin at the top-left, y down.

Headless::

    from vsprite.render import Renderer, create_headless_context, frame_box
    ctx = create_headless_context()                      # EGL, no window
    renderer = Renderer(ctx, bundle, size=(1280, 720), background="plate", shadows=-200.0)
    camera = frame_box((-400, -200, -200), (400, 200, 200), size=(1280, 720))
    renderer.render(camera, positions, sprite_ids, mirror=mirror, text="fps 60")
    frame = renderer.read_pixels()                       # (720, 1280, 3) uint8, top row first

In a window (:class:`vsprite.app.Window`), pass ``target=window.framebuffer`` and
``size=window.framebuffer_size`` (and keep ``camera.size`` equal to it).

Opaque scene objects (anything with ``draw(camera, target, size)`` that draws
depth-tested with depth writes, such as :class:`vsprite.texture.TextureQuad`) go
in ``renderer.scene`` or ``render(..., scene=[...])``. The frame is drawn in
this order: clear, background, scene objects, shadows (hidden behind scene
objects), sprites (back to front), foreground, text.
"""

from ._atlas import TileAtlas
from ._camera import Camera, footage_camera, frame_box, plate_camera
from ._layers import ImageLayer, Shadows, TextOverlay, premultiply
from ._occluders import mask_pixels, occluders_from_mask
from ._renderer import (INSTANCE_DTYPE, Renderer, create_headless_context, load_shader,
                        read_framebuffer)

__all__ = [
    "Renderer", "Camera", "frame_box", "plate_camera", "footage_camera",
    "occluders_from_mask", "mask_pixels", "ImageLayer", "Shadows", "TextOverlay", "TileAtlas",
    "create_headless_context", "read_framebuffer", "premultiply", "load_shader",
    "INSTANCE_DTYPE",
]
