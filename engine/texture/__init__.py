"""Whole-frame video textures in the engine: load a ``.vtx``, play it, show it on a quad.

A video texture (made by ``vsprite texture CLIP -o fire.vtx --save-graph``) is a
short clip plus its transition graph; the :class:`TexturePlayer` turns it into
endless playback at the clip's frame rate (random play, the stored video loop,
symmetric or hybrid playback), and a :class:`TextureQuad` draws the current
picture on a rectangle anywhere in the 3D scene, depth-tested against the
sprites: a fire in a fireplace next to the creature.

Headless, in a few lines::

    from vsprite.render import Camera, create_headless_context, read_framebuffer
    from vsprite.texture import TexturePlayer, TextureQuad, load_texture

    ctx = create_headless_context()
    fire = load_texture("fire.vtx")
    player = TexturePlayer(fire, seed=1)                 # the file's own mode
    quad = TextureQuad(ctx, fire, center=(0, 0, -50), width=120)
    fbo = ctx.simple_framebuffer((640, 360))
    camera = Camera(position=(0, 0, 200), size=(640, 360))
    for _ in range(100):
        player.advance(1 / 60)                           # wall time -> clip frames
        quad.show(player)
        fbo.use(); fbo.clear(0, 0, 0, 1, depth=1.0)
        quad.draw(camera, fbo)
        pixels = read_framebuffer(fbo)

Next to sprites, hand the quad to the sprite renderer as a scene object: it is
drawn after the background and before the sprites, depth-tested, so sprites
in front of it blend their soft rims over the picture and sprites behind it
are hidden::

    renderer.scene.append(quad)                            # every frame from now on
    fbo = renderer.render(camera, positions, sprite_ids)   # or render(..., scene=[quad])

In a window (``vsprite.app.Window``), pass the window's framebuffer as the
renderer's ``target`` inside the frame callback, after advancing the player by
the callback's ``dt``. A semi-transparent quad (``opacity < 1``) is drawn after
``render`` instead, into the framebuffer it returns (``quad.draw(camera, fbo)``).

:func:`load_texture` validates the file (``vsprite.bundle.TEXTURE_SCHEMA``;
``engine/bundle/FORMAT.md``, kind ``texture``). :func:`compose_sequence` gives
the pictures of a whole :class:`PlaySequence` with the texture's cross-fades, which
is how ``vsprite texture`` renders its video output.
"""

from ._compose import compose_frame, compose_sequence
from ._file import (COMPRESSED_ARRAYS, VideoTexture, load_texture, save_texture,
                    texture_from_arrays)
from ._play import (DEFAULT_CHUNK, PlaySequence, TexturePlayer, edge_cdf, hybrid_walk,
                    loop_walk, random_walk, reverse_graph, symmetric_walk)
from ._quad import TextureQuad

__all__ = [
    "VideoTexture", "load_texture", "save_texture", "texture_from_arrays", "COMPRESSED_ARRAYS",
    "TexturePlayer", "PlaySequence", "DEFAULT_CHUNK", "edge_cdf", "reverse_graph",
    "random_walk", "loop_walk", "symmetric_walk", "hybrid_walk",
    "compose_frame", "compose_sequence", "TextureQuad",
]
