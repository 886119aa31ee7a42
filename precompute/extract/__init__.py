"""Footage to sprites: background subtraction, mattes, tracking, depth, velocity.

>>> from vsprite.precompute.extract import extract_sprites, save_sprites      # doctest: +SKIP
>>> sprites = extract_sprites("tank.mp4", objects=1)                # doctest: +SKIP
>>> len(sprites), sprites.tile_size, sprites.meta["tile_scale"]     # doctest: +SKIP

:func:`extract_sprites` returns a :class:`SpriteSet` (the ``.sprites`` schema,
see ``engine/bundle/FORMAT.md``); :func:`save_sprites` / :func:`load_sprites`
write and read the file. The extraction modules (numba, scipy) load on first use.
"""

from typing import TYPE_CHECKING

from vsprite.lazy import lazy_exports

from ._sprites_file import SPRITES_SCHEMA, SpriteSet, load_sprites, save_sprites

_LAZY = {
    "extract_sprites": "._extract",
    "ExtractStats": "._extract",
    "PLANES": "._extract",
    "DEPTH_CUES": "._extract",
    "parse_background": "._background",
    "BackgroundSpec": "._background",
    "SHADOWS": "._extract",
    "quality_warnings": "._quality",
}

if TYPE_CHECKING:  # what static tools and IDEs follow; at run time each name
    # loads on first use (tests/test_packaging.py keeps the two in step)
    from ._extract import DEPTH_CUES, ExtractStats, PLANES, SHADOWS, extract_sprites
    from ._background import BackgroundSpec, parse_background
    from ._quality import quality_warnings

__all__ = ["SPRITES_SCHEMA", "SpriteSet", "load_sprites", "save_sprites", *sorted(_LAZY)]


__getattr__ = lazy_exports(__name__, _LAZY, globals())
