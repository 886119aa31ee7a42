"""Pixels of footage: every image mode and video pixel format as 8-bit RGB, or one line.

What a frame becomes (``(H, W, 3)`` uint8 RGB):

* 8-bit samples as stored; 1-, 2- and 4-bit grey and palettes expanded to their
  true range (1-bit: 0 and 255).
* 16-bit samples (PNG, TIFF, PGM/PPM; gray16, rgb48 and the like in video) keep
  their high byte, ``v >> 8``: 0..65535 maps onto 0..255, never clipped. Pillow
  does the same for 16-bit RGB, RGBA and grey+alpha, so one picture reads the
  same whether it is stored as grey or as RGB. 10- and 12-bit YUV video goes
  through FFmpeg's accurate conversion (its fast one is 1 % dark at 10 bits).
* Alpha is dropped: footage is opaque, and the colour under a transparent pixel
  is used as stored (a palette's transparent entry keeps its colour).
* CMYK by Pillow's plain conversion (no colour profile); YCbCr likewise.
* Refused in one line naming the file and the format: 32-bit integer or float
  samples, signed 16-bit samples, CIELab and HSV, and what Pillow cannot read.

Every frame must fit :data:`MAX_FRAME_PIXELS`. Images are checked from their
header (``Image.open`` reads only that) and videos from their stream, before
any decoding. Pillow's own warnings are silenced while it reads footage
(:func:`quiet_pillow`), and its decompression-bomb error becomes the budget's
line.
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import struct
import warnings

import numpy as np

from vsprite.errors import VspriteError

#: Pixels in one footage frame, at most: 8K UHD (7680x4320, 33 MP) fits. A
#: larger frame is refused from its header before it is decoded; the work
#: (extraction samples, texture's whole clip in memory) grows with it.
MAX_FRAME_PIXELS = 40_000_000

_FIX = "downscale the footage first (e.g. ffmpeg -i IN -vf scale=1920:-2 OUT)"

#: Pillow modes that Pillow's own convert("RGB") turns into RGB by their true range.
_AS_PILLOW = {"1", "L", "P", "RGB", "RGBA", "RGBX", "RGBa", "LA", "PA", "CMYK", "YCbCr"}
#: Pillow modes of unsigned 16-bit grey.
_SIXTEEN = {"I;16", "I;16L", "I;16B", "I;16N"}
#: What the refused Pillow modes hold, for the message.
_MODE_NAMES = {"F": "32-bit float samples", "I": "32-bit integer samples",
               "LAB": "CIELab colour", "HSV": "HSV colour", "I;16S": "signed 16-bit samples"}
_SAVE_AS = "save the frames as 8- or 16-bit grey or RGB PNG"


def over_budget(path, size) -> str:
    """The one line for a frame of ``size = (w, h)`` (None: unknown) over the budget."""
    mp = MAX_FRAME_PIXELS // 1_000_000
    what = f"{size[0]}x{size[1]} pixels is" if size else "the image is"
    return f"{path}: {what} over the {mp}-megapixel budget of a footage frame; {_FIX}"


def check_frame_size(path, width: int, height: int) -> None:
    """Refuse a frame of ``width`` x ``height`` over :data:`MAX_FRAME_PIXELS`."""
    if int(width) * int(height) > MAX_FRAME_PIXELS:
        raise VspriteError(over_budget(path, (int(width), int(height))))


#: A warnings filter that ignores what Pillow's own modules warn (EXIF, TIFF tags,
#: palettes, decompression bombs): their warnings name the module they come from.
_PILLOW_QUIET = ("ignore", None, Warning, re.compile(r"PIL(\.|\Z)"), 0)


@contextlib.contextmanager
def quiet_pillow():
    """Silence Pillow's own warnings while it reads a frame.

    Hold it around synchronous calls only, never across a ``yield``. It adds one
    filter in front of the process's and removes that filter again, rather than
    restoring a snapshot as ``warnings.catch_warnings`` does: frames decode in a
    background thread, and a snapshot restored there could undo another thread's
    filters. Should another thread's ``catch_warnings`` restore a snapshot taken
    while this filter stood, all it keeps is this filter, which hides only Pillow.
    """
    warnings.filters.insert(0, _PILLOW_QUIET)
    try:
        yield
    finally:
        try:
            warnings.filters.remove(_PILLOW_QUIET)
        except ValueError:  # another thread's catch_warnings swapped the list meanwhile
            pass


def open_image(path):
    """``Image.open(path)`` (lazy: the header only), its size within the budget.

    Call inside :func:`quiet_pillow`. Raises VspriteError with one line.
    """
    from PIL import Image

    try:
        im = Image.open(path)
    except Image.DecompressionBombError:
        raise VspriteError(over_budget(path, _header_size(path))) from None
    except (OSError, SyntaxError, ValueError, EOFError, struct.error) as exc:
        raise VspriteError(_unreadable(path, exc)) from None
    try:
        check_frame_size(path, *im.size)
    except VspriteError:
        im.close()
        raise
    return im


def read_image(path) -> np.ndarray:
    """One image file as ``(H, W, 3)`` uint8 RGB (module notes), or one line.

    For any other image read as a picture of footage (a background plate, say).
    """
    with quiet_pillow():
        with open_image(path) as im:
            return image_rgb(im, path)


def image_rgb(im, path) -> np.ndarray:
    """An opened Pillow image as ``(H, W, 3)`` uint8 RGB by its true range (module notes).

    Call inside :func:`quiet_pillow`; ``path`` names the file in messages.
    """
    from PIL import Image

    mode = im.mode
    try:
        if mode in _AS_PILLOW:  # alpha and a transparent colour are dropped
            return np.asarray(im.convert("RGB"))
        if mode in _SIXTEEN or (mode == "I" and _int_is_sixteen_bit(im)):
            inverted = _tiff_min_is_white(im)
            grey = np.asarray(im)
            if mode == "I":
                grey = np.clip(grey, 0, 65535)
            grey = (grey.astype(np.uint16) >> 8).astype(np.uint8)
            if inverted:
                grey = 255 - grey
            return np.repeat(grey[..., None], 3, axis=2)
    except Image.DecompressionBombError:  # a TIFF tile larger than the image
        raise VspriteError(over_budget(path, None)) from None
    except (OSError, SyntaxError, ValueError, EOFError, struct.error) as exc:
        raise VspriteError(_unreadable(path, exc)) from None
    if mode == "I" and _tiff_tag(im, 339) == (2,) and _tiff_tag(im, 258) == (16,):
        what = _MODE_NAMES["I;16S"]
    else:
        what = _MODE_NAMES.get(mode, "samples")
    raise VspriteError(f"{path}: Pillow mode {mode} ({what}) is not a footage format, no range "
                       f"to 8-bit RGB is known for it; {_SAVE_AS}")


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


def _unreadable(path, exc) -> str:
    reason = " ".join(str(exc).split()) or type(exc).__name__
    kind = _tiff_kind(path)
    if kind:
        return f"{path}: not a readable image ({kind}, which Pillow cannot read: {reason}); " \
               f"{_SAVE_AS}"
    return f"{path}: not a readable image ({reason})"


def _header_size(path):
    """An image's size from its header, without Pillow's decompression-bomb check.

    Used only once ``Image.open`` refused the image as a bomb, to say how large
    it is. Identifies the format as ``Image.open`` does; None when that fails.
    """
    from PIL import Image

    Image.init()
    try:
        with open(path, "rb") as fp:
            prefix = fp.read(16)
            for fmt in list(Image.ID):
                factory, accept = Image.OPEN[fmt]
                if accept is not None:
                    verdict = accept(prefix)
                    if not verdict or isinstance(verdict, (str, bytes)):
                        continue
                fp.seek(0)
                try:
                    return tuple(factory(fp, os.fspath(path)).size)
                except Exception:  # this plugin does not read it: try the next
                    continue
    except OSError:
        pass
    return None


_PHOTOMETRIC = {0: "grey", 1: "grey", 2: "RGB", 3: "palette", 4: "mask", 5: "CMYK",
                6: "YCbCr", 8: "CIELab", 9: "ICC Lab", 10: "ITU Lab", 32844: "LogL",
                32845: "LogLuv", 32803: "colour filter array", 34892: "linear raw"}
_BASE_SAMPLES = {0: 1, 1: 1, 2: 3, 3: 1, 4: 1, 5: 4, 6: 3, 8: 3, 9: 3, 10: 3}


def _tiff_kind(path):
    """A TIFF's layout in words ("16-bit grey+alpha TIFF"), from its first IFD; else None."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
            if head[:4] not in (b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"):
                return None
            if head[2:4] in (b"+\0", b"\0+"):
                return "BigTIFF"
            e = "<" if head[:2] == b"II" else ">"
            f.seek(struct.unpack(e + "I", head[4:8])[0])
            (count,) = struct.unpack(e + "H", f.read(2))
            entries = f.read(12 * min(count, 512))
            tags = {}
            for i in range(len(entries) // 12):
                tag, typ, n, raw = struct.unpack(e + "HHI4s", entries[12 * i:12 * i + 12])
                if tag not in (258, 259, 262, 277, 339) or typ not in (3, 4) or n > 64:
                    continue
                size = 2 if typ == 3 else 4
                if n * size <= 4:
                    data = raw[:n * size]
                else:
                    here = f.tell()
                    f.seek(struct.unpack(e + "I", raw)[0])
                    data = f.read(n * size)
                    f.seek(here)
                tags[tag] = struct.unpack(e + ("H" if typ == 3 else "I") * (len(data) // size),
                                          data)
    except (OSError, struct.error):
        return None
    bits = sorted(set(tags.get(258, (1,))))
    photometric = (tags.get(262) or (None,))[0]
    samples = (tags.get(277) or (1,))[0]
    colour = _PHOTOMETRIC.get(photometric, f"photometric {photometric}")
    extra = samples - _BASE_SAMPLES.get(photometric, samples)
    if extra == 1:
        colour += "+alpha"
    elif extra > 1:
        colour += f"+{extra} extra samples"
    depth = "/".join(str(b) for b in bits) + "-bit"
    fmt = {2: "signed ", 3: "float "}.get((tags.get(339) or (1,))[0], "")
    compression = (tags.get(259) or (1,))[0]
    known = {1, 2, 3, 4, 5, 7, 8, 32773, 32946}
    tail = "" if compression in known else f", compression {compression}"
    return f"{depth} {fmt}{colour} TIFF{tail}"


@functools.lru_cache(maxsize=None)
def _accurate_interpolation():
    """swscale flags for high-bit-depth YUV: accurate rounding, full chroma (None if absent)."""
    try:
        from av.video.reformatter import Interpolation

        return Interpolation.BILINEAR | Interpolation.ACCURATE_RND | Interpolation.FULL_CHR_H_INT
    except (ImportError, AttributeError, TypeError):
        return None


def video_rgb(frame, path) -> np.ndarray:
    """A decoded PyAV frame as ``(H, W, 3)`` uint8 RGB by its true range (module notes).

    FFmpeg's swscale converts every pixel format here. 8-bit formats take its
    default path. Above 8 bits, RGB and grey formats become 16-bit RGB, exactly,
    and keep the high byte like 16-bit images; YUV takes swscale's accurate
    rounding with full chroma, whose fast path reads 10-bit white as 253.
    Colour range (limited or full) and matrix come from the frame.
    """
    import av

    fmt = frame.format
    depth = max((c.bits for c in fmt.components), default=8)
    try:
        if depth <= 8:
            return frame.to_ndarray(format="rgb24")
        if fmt.is_rgb or fmt.name.startswith(("gray", "ya")):
            return (frame.to_ndarray(format="rgb48le") >> 8).astype(np.uint8)
        flags = _accurate_interpolation()
        if flags is not None:
            try:
                return frame.to_ndarray(format="rgb24", interpolation=flags)
            except TypeError:  # an older PyAV that takes no flags
                pass
        return frame.to_ndarray(format="rgb24")
    except (ValueError, NotImplementedError, av.error.FFmpegError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise VspriteError(f"{path}: video pixel format {fmt.name} cannot be converted to "
                           f"RGB ({reason}); convert the video first (e.g. ffmpeg -i IN "
                           f"-pix_fmt yuv420p OUT.mp4)") from None
