"""Reading footage: videos (PyAV), animated GIFs and folders of numbered images.

>>> from vsprite.precompute.footage import open_footage            # doctest: +SKIP
>>> clip = open_footage("tank.mp4", start=0, end=300)     # doctest: +SKIP
>>> clip.fps, clip.size, clip.frame_count                 # doctest: +SKIP
(30.0, (480, 360), 300)
>>> for index, rgb in clip:  # (H, W, 3) uint8, streamed  # doctest: +SKIP
...     pass

Commands that read footage share :func:`add_footage_options` /
:func:`footage_from_args`. Importing this package is cheap.
"""

from vsprite.lazy import lazy_exports

from ._options import add_footage_options, footage_from_args, resolve_range

__all__ = ["add_footage_options", "footage_from_args", "resolve_range", "open_footage", "Footage",
           "IMAGE_SUFFIXES"]


__getattr__ = lazy_exports(__name__, {name: "._open" for name in (
    "open_footage", "Footage", "IMAGE_SUFFIXES")}, globals())
