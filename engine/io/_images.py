"""A user's image file as 8-bit pixels by its true range, within a pixel budget, or one line.

Every image vsprite reads from a user (a background plate, a mask, the frames of
footage) goes through here, so each reads by the same rules:

* 8-bit samples as stored; 1-, 2- and 4-bit grey and palettes expanded to their
  true range (1-bit: 0 and 255).
* 16-bit samples keep their high byte, ``v >> 8``: 0..65535 maps onto 0..255,
  never clipped (Pillow's own ``convert`` clips 16-bit grey to 255, which turned
  a 16-bit PNG solid white). Pillow does the same for 16-bit RGB, RGBA and
  grey+alpha, so one picture reads the same whether stored as grey or as RGB.
* CMYK and YCbCr by Pillow's plain conversion (no colour profile).
* Refused in one line naming the file and the format: 32-bit integer or float
  samples, signed 16-bit samples, CIELab and HSV, and what Pillow cannot read.

Every image must fit :data:`IMAGE_PIXEL_BUDGET`, checked from its header
(``Image.open`` reads only that) before any decoding; Pillow's own
decompression-bomb error becomes the budget's line. Pillow's warnings are
silenced while it reads (:func:`quiet_pillow`), never printed raw.

The wording of the lines (what the image is, how to fix it) is a caller's
:class:`ImageWords`; footage has its own (``vsprite.precompute.footage``).
"""

from __future__ import annotations

import contextlib
import os
import re
import struct
import warnings
from dataclasses import dataclass
from typing import Callable

from ..errors import VspriteError

#: Pixels in one image, at most: 8K UHD (7680x4320, 33 MP) fits. A larger image
#: is refused from its header before it is decoded. It stays below Pillow's own
#: warning threshold (89 MP), so Pillow never has a reason to warn.
IMAGE_PIXEL_BUDGET = 40_000_000


@dataclass(frozen=True)
class ImageWords:
    """How the one-line messages name an image and its fixes.

    Attributes
    ----------
    what : str
        What the budget is of, after "budget of": ``"an image"``.
    downscale : str
        The fix for an image over the budget.
    save_as : str
        The fix for a format that cannot be read or has no known range.
    describe : callable, optional
        ``describe(path) -> str | None``: what an unreadable file holds, in words
        (the footage names a TIFF's layout), for the message.
    """

    what: str = "an image"
    downscale: str = "downscale it first (e.g. ffmpeg -i IN.png -vf scale=1920:-2 OUT.png)"
    save_as: str = "save it as an 8- or 16-bit grey or RGB PNG"
    describe: Callable | None = None


#: The wording for a single image a user names (a plate, a mask).
IMAGE_WORDS = ImageWords()

#: Pillow modes that Pillow's own convert() turns into RGB or grey by their true range.
_AS_PILLOW = {"1", "L", "P", "RGB", "RGBA", "RGBX", "RGBa", "LA", "PA", "CMYK", "YCbCr"}
#: Pillow modes of unsigned 16-bit grey.
_SIXTEEN = {"I;16", "I;16L", "I;16B", "I;16N"}
#: What the refused Pillow modes hold, for the message.
_MODE_NAMES = {"F": "32-bit float samples", "I": "32-bit integer samples",
               "LAB": "CIELab colour", "HSV": "HSV colour", "I;16S": "signed 16-bit samples"}
#: Pillow's failures to read a file (a plugin's parser raises any of these).
_READ_ERRORS = (OSError, SyntaxError, ValueError, EOFError, struct.error)


def image_over_budget(path, size, words: ImageWords = IMAGE_WORDS) -> str:
    """The one line for an image of ``size = (w, h)`` (None: unknown) over the budget."""
    mp = IMAGE_PIXEL_BUDGET // 1_000_000
    what = f"{size[0]}x{size[1]} pixels is" if size else "the image is"
    return f"{path}: {what} over the {mp}-megapixel budget of {words.what}; {words.downscale}"


def check_image_size(path, width: int, height: int, words: ImageWords = IMAGE_WORDS) -> None:
    """Refuse an image of ``width`` x ``height`` over :data:`IMAGE_PIXEL_BUDGET`."""
    if int(width) * int(height) > IMAGE_PIXEL_BUDGET:
        raise VspriteError(image_over_budget(path, (int(width), int(height)), words))


#: A warnings filter that ignores what Pillow's own modules warn (EXIF, TIFF tags,
#: palettes, decompression bombs): their warnings name the module they come from.
_PILLOW_QUIET = ("ignore", None, Warning, re.compile(r"PIL(\.|\Z)"), 0)


@contextlib.contextmanager
def quiet_pillow():
    """Silence Pillow's own warnings while it reads an image.

    Hold it around synchronous calls only, never across a ``yield``. It adds one
    filter in front of the process's and removes that filter again, rather than
    restoring a snapshot as ``warnings.catch_warnings`` does: footage frames
    decode in a background thread, and a snapshot restored there could undo
    another thread's filters. Should another thread's ``catch_warnings`` restore
    a snapshot taken while this filter stood, all it keeps is this filter, which
    hides only Pillow.
    """
    warnings.filters.insert(0, _PILLOW_QUIET)
    try:
        yield
    finally:
        try:
            warnings.filters.remove(_PILLOW_QUIET)
        except ValueError:  # another thread's catch_warnings swapped the list meanwhile
            pass


def open_image(source, path=None, words: ImageWords = IMAGE_WORDS):
    """``Image.open(source)`` (lazy: the header only), its size within the budget.

    ``source`` is a path or a seekable binary file (from :func:`~vsprite.io.open_input`);
    ``path`` names it in messages (default: ``source``). Call inside
    :func:`quiet_pillow`. Raises VspriteError with one line.
    """
    from PIL import Image

    path = source if path is None else path
    try:
        im = Image.open(source)
    except Image.DecompressionBombError:
        raise VspriteError(image_over_budget(path, _header_size(source), words)) from None
    except _READ_ERRORS as exc:
        raise VspriteError(_unreadable(path, exc, words)) from None
    try:
        check_image_size(path, *im.size, words=words)
    except VspriteError:
        im.close()
        raise
    return im


def image_rgb(im, path, words: ImageWords = IMAGE_WORDS):
    """An opened Pillow image as ``(H, W, 3)`` uint8 RGB by its true range (module notes).

    Alpha is dropped: the colour under a transparent pixel is used as stored.
    Call inside :func:`quiet_pillow`; ``path`` names the file in messages.
    """
    import numpy as np

    pixels = _decode(im, path, words, "RGB")
    if pixels.ndim == 3:
        return pixels
    return np.repeat(pixels[..., None], 3, axis=2)  # 16-bit grey


def image_grey(im, path, words: ImageWords = IMAGE_WORDS):
    """An opened Pillow image as ``(H, W)`` uint8 grey by its true range (module notes).

    Colour becomes Pillow's luma (ITU-R 601); alpha is dropped. Call inside
    :func:`quiet_pillow`.
    """
    return _decode(im, path, words, "L")


def image_alpha(im, path, words: ImageWords = IMAGE_WORDS):
    """An opened image's opacity as ``(H, W)`` uint8 (0 clear, 255 opaque), or None
    when it has no alpha channel and no transparent colour.

    A 16-bit grey image's transparent colour is compared at 16 bits, where Pillow
    would first clip the image to 8. Call inside :func:`quiet_pillow`.
    """
    import numpy as np
    from PIL import Image

    has_channel = im.mode in ("RGBA", "RGBa", "LA", "PA")
    if not has_channel and "transparency" not in im.info:
        return None
    try:
        if im.mode in _SIXTEEN or im.mode == "I":
            key = im.info["transparency"]
            if not isinstance(key, int):
                return None
            return np.where(np.asarray(im) == key, 0, 255).astype(np.uint8)
        return np.asarray(im.convert("RGBA"))[..., 3]
    except Image.DecompressionBombError:  # a TIFF tile larger than the image
        raise VspriteError(image_over_budget(path, None, words)) from None
    except _READ_ERRORS as exc:
        raise VspriteError(_unreadable(path, exc, words)) from None


def read_image(path, expected: str = "an image file", *, grey: bool = False,
               missing: str = "no such file", words: ImageWords = IMAGE_WORDS):
    """A user's image file as ``(H, W, 3)`` uint8 RGB (``grey``: ``(H, W)``), or one line.

    A regular file only (:func:`~vsprite.io.open_input`: not a FIFO or a device,
    read no further than its size), within the budget, by its true range.
    ``expected`` and ``missing`` word the refusal of a path that is not one.
    """
    from ._inputs import open_input

    with open_input(path, expected, missing=missing) as f, quiet_pillow():
        with open_image(f, path, words) as im:
            return image_grey(im, path, words) if grey else image_rgb(im, path, words)


def _decode(im, path, words, target):
    """``im`` as uint8 in ``target`` ("RGB" or "L"); 16-bit grey stays ``(H, W)``."""
    import numpy as np
    from PIL import Image

    mode = im.mode
    try:
        if mode in _AS_PILLOW:  # alpha and a transparent colour are dropped
            return np.asarray(im.convert(target))
        if mode in _SIXTEEN or (mode == "I" and _int_is_sixteen_bit(im)):
            inverted = _tiff_min_is_white(im)
            values = np.asarray(im)
            if mode == "I":
                values = np.clip(values, 0, 65535)
            grey = (values.astype(np.uint16) >> 8).astype(np.uint8)
            return 255 - grey if inverted else grey
    except Image.DecompressionBombError:  # a TIFF tile larger than the image
        raise VspriteError(image_over_budget(path, None, words)) from None
    except _READ_ERRORS as exc:
        raise VspriteError(_unreadable(path, exc, words)) from None
    if mode == "I" and _tiff_tag(im, 339) == (2,) and _tiff_tag(im, 258) == (16,):
        what = _MODE_NAMES["I;16S"]
    else:
        what = _MODE_NAMES.get(mode, "samples")
    raise VspriteError(f"{path}: Pillow mode {mode} ({what}) has no known range to 8-bit "
                       f"pixels; {words.save_as}")


def _int_is_sixteen_bit(im) -> bool:
    """Whether a mode "I" image holds unsigned 16-bit grey.

    Older Pillow opens 16-bit grey PNGs as "I"; Pillow scales 16-bit PGMs (any
    maxval over 255) to 0..65535 in "I"; a TIFF says so in its tags.
    """
    if im.format in ("PNG", "PPM"):
        return True
    return (im.format == "TIFF" and _tiff_tag(im, 258) == (16,)
            and _tiff_tag(im, 339) in (None, (1,)))


def _tiff_tag(im, tag):
    values = getattr(im, "tag_v2", {}).get(tag) if im.format == "TIFF" else None
    if values is None:
        return None
    return tuple(values) if isinstance(values, (tuple, list)) else (values,)


def _tiff_min_is_white(im) -> bool:
    """A 16-bit grey TIFF stored white-is-zero, which Pillow reads uninverted."""
    if _tiff_tag(im, 262) != (0,):
        return False
    tiles = getattr(im, "tile", None) or []
    rawmode = tiles[0][3] if tiles else None
    if isinstance(rawmode, tuple):
        rawmode = rawmode[0]
    return rawmode in _SIXTEEN


def _unreadable(path, exc, words: ImageWords = IMAGE_WORDS) -> str:
    """The one line for an image Pillow failed to read with ``exc``."""
    from PIL import UnidentifiedImageError

    if isinstance(exc, UnidentifiedImageError):  # its text names a file object, not the path
        reason = "not an image format Pillow knows"
    else:
        reason = " ".join(str(exc).split()) or type(exc).__name__
    kind = words.describe(path) if words.describe else None
    if kind:
        return f"{path}: not a readable image ({kind}, which Pillow cannot read: {reason}); " \
               f"{words.save_as}"
    return f"{path}: not a readable image ({reason})"


def _header_size(source):
    """An image's size from its header, without Pillow's decompression-bomb check.

    Used only once ``Image.open`` refused the image as a bomb, to say how large
    it is. ``source`` is a path or a seekable binary file. Identifies the format
    as ``Image.open`` does; None when that fails.
    """
    from PIL import Image

    Image.init()
    with contextlib.ExitStack() as stack:
        try:
            if isinstance(source, (str, bytes, os.PathLike)):
                fp, name = stack.enter_context(open(source, "rb")), os.fspath(source)
            else:
                fp, name = source, ""
            fp.seek(0)
            prefix = fp.read(16)
            for fmt in list(Image.ID):
                factory, accept = Image.OPEN[fmt]
                if accept is not None:
                    verdict = accept(prefix)
                    if not verdict or isinstance(verdict, (str, bytes)):
                        continue
                fp.seek(0)
                try:
                    return tuple(factory(fp, name).size)
                except Exception:  # this plugin does not read it: try the next
                    continue
        except OSError:
            pass
    return None
