"""vsprite runtime engine: load a sprite bundle, simulate and draw video sprites.

Everything a game needs is re-exported here (submodules with a leading
underscore are private)::

    import engine

    bundle = engine.load_bundle()                   # the fish that ships with vsprite
    world = engine.World(bundle, seed=1)            # all sprite state in numpy arrays
    fish = world.add(1, controller="mouse")         # ... "keyboard", "flock", "scripted"
    ctx = engine.create_headless_context()          # or engine.Window(...).ctx
    renderer = engine.Renderer(ctx, bundle, size=(1280, 720), background="plate")
    camera = engine.frame_box(*world.bounds, size=(1280, 720))

    while running:                                  # your loop, at any display rate
        world.set_pointer(camera.unproject_to_plane(mx, my, plane_z=0.0))
        alpha = world.advance(dt)                   # fixed steps at the footage's fps
        renderer.render(camera, world.draw_positions(alpha), world.sprite,
                        scale=world.scale)

Names load on first use, so ``import engine`` stays cheap.
"""

from __future__ import annotations

import importlib

from ._lazy import lazy_exports
from .bundle import Bundle, load_bundle
from .errors import BundleError, VspriteError

__version__ = "0.1.0"

_LAZY = {
    # simulation
    "World": "engine.sim", "Controller": "engine.sim", "Role": "engine.sim",
    "FlockSettings": "engine.sim", "keys_to_goal": "engine.sim",
    # rendering
    "Renderer": "engine.render", "Camera": "engine.render", "frame_box": "engine.render",
    "plate_camera": "engine.render", "ImageLayer": "engine.render", "Shadows": "engine.render",
    "create_headless_context": "engine.render", "read_framebuffer": "engine.render",
    # windows
    "Window": "engine.app", "NoDisplayError": "engine.app", "display_available": "engine.app",
    "camera_for": "engine.app", "background_for": "engine.app",
    "foreground_for": "engine.app", "footage_camera": "engine.render",
    # video textures
    "load_texture": "engine.texture", "TexturePlayer": "engine.texture",
    "TextureQuad": "engine.texture", "VideoTexture": "engine.texture",
    # output files
    "open_video_writer": "engine.io",
}

__all__ = ["Bundle", "load_bundle", "BundleError", "VspriteError", *_LAZY]


_SUBPACKAGES = ("app", "bundle", "cli", "io", "render", "sim", "texture")


_exported = lazy_exports("engine", _LAZY, globals())


def __getattr__(name):
    if name in _SUBPACKAGES:
        return importlib.import_module(f"engine.{name}")
    return _exported(name)


def __dir__():
    return sorted(__all__)
