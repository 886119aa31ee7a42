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

The rules for images are those of every image a user gives vsprite, shared
with the engine (``vsprite.io``: a background plate, a mask); this module adds
the footage's wording, a TIFF's layout named when Pillow cannot read it, and
video pixel formats.
"""

from __future__ import annotations

import functools
import struct

import numpy as np

from vsprite.errors import VspriteError
from vsprite.io import IMAGE_PIXEL_BUDGET, ImageWords, check_image_size, image_over_budget
from vsprite.io import image_rgb as _image_rgb
from vsprite.io import open_image as _open_image
from vsprite.io import quiet_pillow  # noqa: F401  (the footage's readers take it from here)

#: Pixels in one footage frame, at most: 8K UHD (7680x4320, 33 MP) fits. A
#: larger frame is refused from its header before it is decoded; the work
#: (extraction samples, texture's whole clip in memory) grows with it.
MAX_FRAME_PIXELS = IMAGE_PIXEL_BUDGET

_SAVE_AS = "save the frames as 8- or 16-bit grey or RGB PNG"


def over_budget(path, size) -> str:
    """The one line for a frame of ``size = (w, h)`` (None: unknown) over the budget."""
    return image_over_budget(path, size, FOOTAGE_WORDS)


def check_frame_size(path, width: int, height: int) -> None:
    """Refuse a frame of ``width`` x ``height`` over :data:`MAX_FRAME_PIXELS`."""
    check_image_size(path, width, height, FOOTAGE_WORDS)


def open_image(path):
    """``Image.open(path)`` (lazy: the header only), its size within the budget.

    Call inside :func:`quiet_pillow`. Raises VspriteError with one line.
    """
    return _open_image(path, path, FOOTAGE_WORDS)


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
    return _image_rgb(im, path, FOOTAGE_WORDS)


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


#: How the one-line messages name a frame of footage and its fixes.
FOOTAGE_WORDS = ImageWords(
    what="a footage frame",
    downscale="downscale the footage first (e.g. ffmpeg -i IN -vf scale=1920:-2 OUT)",
    save_as=_SAVE_AS, describe=_tiff_kind)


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
