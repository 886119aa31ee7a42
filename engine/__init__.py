"""vsprite runtime engine: load a sprite bundle, simulate and draw video sprites.

Everything a game needs is re-exported here (submodules with a leading
underscore are private)::

    import vsprite

    bundle = vsprite.load_bundle()                   # the fish that ships with vsprite
    world = vsprite.World(bundle, seed=1)            # all sprite state in numpy arrays
    fish = world.add(1, controller="mouse")         # ... "keyboard", "flock", "scripted"
    ctx = vsprite.create_headless_context()          # or vsprite.Window(...).ctx
    renderer = vsprite.Renderer(ctx, bundle, size=(1280, 720), background="plate")
    camera = vsprite.frame_box(*world.bounds, size=(1280, 720))

    while running:                                  # your loop, at any display rate
        world.set_pointer(camera.unproject_to_plane(mx, my, plane_z=0.0))
        alpha = world.advance(dt)                   # fixed steps at the footage's fps
        renderer.render(camera, world.draw_positions(alpha), world.sprite,
                        scale=world.scale)

Names load on first use, so ``import vsprite`` stays cheap.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import importlib

from .lazy import lazy_exports
from .errors import BundleError, VspriteError

__version__ = "0.1.0"

_LAZY = {
    # bundles (lazy too: `import vsprite` must not load numpy, so that the command
    # line starts fast and a Ctrl-C during its start-up is one line)
    "Bundle": "vsprite.bundle", "load_bundle": "vsprite.bundle",
    # simulation
    "World": "vsprite.sim", "Controller": "vsprite.sim", "Role": "vsprite.sim",
    "FlockSettings": "vsprite.sim", "keys_to_goal": "vsprite.sim",
    # rendering
    "Renderer": "vsprite.render", "Camera": "vsprite.render", "frame_box": "vsprite.render",
    "plate_camera": "vsprite.render", "ImageLayer": "vsprite.render", "Shadows": "vsprite.render",
    "create_headless_context": "vsprite.render", "read_framebuffer": "vsprite.render",
    # windows
    "Window": "vsprite.app", "NoDisplayError": "vsprite.app", "display_available": "vsprite.app",
    "camera_for": "vsprite.app", "background_for": "vsprite.app",
    "foreground_for": "vsprite.app", "footage_camera": "vsprite.render",
    # video textures
    "load_texture": "vsprite.texture", "TexturePlayer": "vsprite.texture",
    "TextureQuad": "vsprite.texture", "VideoTexture": "vsprite.texture",
    # output files
    "open_video_writer": "vsprite.io",
    # scripts
    "run_script": "vsprite.cli",
}

if TYPE_CHECKING:  # what static tools and IDEs follow; at run time each name
    # loads on first use (tests/test_packaging.py keeps the two in step)
    from vsprite.bundle import Bundle, load_bundle
    from vsprite.sim import Controller, FlockSettings, Role, World, keys_to_goal
    from vsprite.render import (
        Camera, ImageLayer, Renderer, Shadows, create_headless_context, footage_camera,
        frame_box, plate_camera, read_framebuffer)
    from vsprite.app import (
        NoDisplayError, Window, background_for, camera_for, display_available, foreground_for)
    from vsprite.texture import TexturePlayer, TextureQuad, VideoTexture, load_texture
    from vsprite.io import open_video_writer
    from vsprite.cli import run_script

__all__ = ["BundleError", "VspriteError", *_LAZY]


_SUBPACKAGES = ("app", "bundle", "cli", "io", "render", "sim", "texture")


_exported = lazy_exports("vsprite", _LAZY, globals())


def __getattr__(name):
    if name in _SUBPACKAGES:
        return importlib.import_module(f"vsprite.{name}")
    return _exported(name)


def __dir__():
    return sorted(__all__)
