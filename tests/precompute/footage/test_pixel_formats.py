"""Every pixel format of footage read by its true range, or refused in one line.

Images (PNG and TIFF folders) are written byte by byte, so that each file holds
exactly the format under test (Pillow cannot write 16-bit RGB, for one). Videos
are encoded losslessly (FFV1, raw video, x264 at qp 0), so the truth is exact.
The rules are those of ``precompute/footage/_pixels.py``: 16-bit samples keep
their high byte, alpha is dropped, CMYK is converted plainly.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from vsprite.errors import VspriteError
from vsprite.precompute.footage import open_footage

# 16-bit samples with the edges of the scaling: 0, 255 and 256 (high byte 0 and
# 1), the middle, 65280 and 65535 (both 255). Two rows of eight.
V16 = np.array([[0, 255, 256, 1000, 32767, 32768, 65280, 65535],
                [40000, 12345, 65535, 0, 511, 512, 30000, 50000]], np.uint16)
V8 = (V16 >> 8).astype(np.uint8)
H, W = V16.shape


# --- writers -------------------------------------------------------------------------

def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def write_png(path, rows: list[bytes], width, height, depth, colour_type, plte=None,
              trns=None):
    """A PNG of the given IHDR and raw (unfiltered) rows."""
    data = b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(
        ">IIBBBBB", width, height, depth, colour_type, 0, 0, 0))
    if plte is not None:
        data += _chunk(b"PLTE", plte)
    if trns is not None:
        data += _chunk(b"tRNS", trns)
    data += _chunk(b"IDAT", zlib.compress(b"".join(b"\0" + r for r in rows)))
    path.write_bytes(data + _chunk(b"IEND", b""))


def png_samples(path, samples: np.ndarray, colour_type, **kw):
    """``samples``: (H, W, S) uint8 or uint16 (big-endian in the file)."""
    depth = 16 if samples.dtype == np.uint16 else 8
    raw = samples.astype(">u2" if depth == 16 else np.uint8)
    write_png(path, [raw[y].tobytes() for y in range(raw.shape[0])], raw.shape[1],
              raw.shape[0], depth, colour_type, **kw)


def write_tiff(path, samples: np.ndarray, photometric, bits=None, extra=None,
               sample_format=None, colormap=None, big_endian=False, packed=None):
    """A baseline uncompressed TIFF of one strip.

    ``samples``: (H, W, S) of the sample dtype; ``packed`` instead gives the
    bytes of 1-bit rows (then ``samples`` only gives the shape).
    """
    e = ">" if big_endian else "<"
    h, w, count = samples.shape
    bits = bits or samples.dtype.itemsize * 8
    data = packed if packed is not None else samples.astype(
        samples.dtype.newbyteorder(e)).tobytes()
    entries = [(256, 4, [w]), (257, 4, [h]), (258, 3, [bits] * count), (259, 3, [1]),
               (262, 3, [photometric]), (273, 4, [0]), (277, 3, [count]), (278, 4, [h]),
               (279, 4, [len(data)]), (284, 3, [1])]
    if colormap is not None:
        entries.append((320, 3, list(colormap)))
    if extra is not None:
        entries.append((338, 3, [extra]))
    if sample_format is not None:
        entries.append((339, 3, [sample_format] * count))
    entries.sort()
    blob_at = 8 + 2 + 12 * len(entries) + 4
    blobs, fields = b"", []
    for tag, typ, values in entries:
        raw = struct.pack(e + ("H" if typ == 3 else "I") * len(values), *values)
        if len(raw) <= 4:
            fields.append((tag, typ, len(values), raw.ljust(4, b"\0")))
        else:
            fields.append((tag, typ, len(values), struct.pack(e + "I", blob_at + len(blobs))))
            blobs += raw + b"\0" * (len(raw) % 2)
    out = (b"MM\0*" if big_endian else b"II*\0") + struct.pack(e + "IH", 8, len(entries))
    for tag, typ, n, raw in fields:
        if tag == 273:
            raw = struct.pack(e + "I", blob_at + len(blobs))
        out += struct.pack(e + "HHI", tag, typ, n) + raw
    path.write_bytes(out + struct.pack(e + "I", 0) + blobs + data)


def _grey(v):
    return np.repeat(np.asarray(v, np.uint8)[..., None], 3, axis=2)


def _check_folder(folder, truths):
    clip = open_footage(folder)
    assert clip.size == (W, H)
    got = list(clip)
    assert [i for i, _ in got] == list(range(len(truths)))
    for (_, rgb), truth in zip(got, truths):
        assert rgb.shape == (H, W, 3) and rgb.dtype == np.uint8
        np.testing.assert_array_equal(rgb, truth)


# --- PNG -----------------------------------------------------------------------------

def _png_bits(path, bits, depth):
    """A grey PNG of ``depth`` < 8 bits per sample from (H, W) sample values."""
    per = 8 // depth
    rows = []
    for row in bits:
        packed = bytearray()
        for i in range(0, len(row), per):
            byte = 0
            for j, value in enumerate(row[i:i + per]):
                byte |= int(value) << (8 - depth * (j + 1))
            packed.append(byte)
        rows.append(bytes(packed))
    write_png(path, rows, W, H, depth, 0)


def _palette():
    colours = np.array([[10, 20, 30], [200, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255],
                        [128, 64, 32], [1, 2, 3], [250, 251, 252]], np.uint8)
    index = (np.arange(H * W).reshape(H, W) * 3) % 8
    return colours, index.astype(np.uint8)


def _rgb16():
    return np.stack([V16, 65535 - V16, V16[::-1]], axis=-1)


PNG_CASES = {
    # name: (write(path, frame_number), truth(frame_number))
    "grey 1-bit": (lambda p, t: _png_bits(p, (V16 >> (15 - t)) & 1, 1),
                   lambda t: _grey(((V16 >> (15 - t)) & 1) * 255)),
    "grey 2-bit": (lambda p, t: _png_bits(p, (V16 >> (14 - t)) & 3, 2),
                   lambda t: _grey(((V16 >> (14 - t)) & 3) * 85)),
    "grey 4-bit": (lambda p, t: _png_bits(p, (V16 >> (12 - t)) & 15, 4),
                   lambda t: _grey(((V16 >> (12 - t)) & 15) * 17)),
    "grey 8-bit": (lambda p, t: png_samples(p, np.roll(V8, t)[..., None], 0),
                   lambda t: _grey(np.roll(V8, t))),
    "grey 16-bit": (lambda p, t: png_samples(p, np.roll(V16, t)[..., None], 0),
                    lambda t: _grey(np.roll(V8, t))),
    "grey 16-bit, transparent colour": (
        lambda p, t: png_samples(p, np.roll(V16, t)[..., None], 0,
                                 trns=struct.pack(">H", 1000)),
        lambda t: _grey(np.roll(V8, t))),
    "grey+alpha 8-bit": (lambda p, t: png_samples(p, np.stack(
        [np.roll(V8, t), 255 - V8], -1), 4), lambda t: _grey(np.roll(V8, t))),
    "grey+alpha 16-bit": (lambda p, t: png_samples(p, np.stack(
        [np.roll(V16, t), V16], -1), 4), lambda t: _grey(np.roll(V8, t))),
    "palette 8-bit, transparent entries": (
        lambda p, t: png_samples(p, np.roll(_palette()[1], t)[..., None], 3,
                                 plte=_palette()[0].tobytes(), trns=bytes([0, 128, 255])),
        lambda t: _palette()[0][np.roll(_palette()[1], t)]),
    "RGB 8-bit": (lambda p, t: png_samples(p, np.roll(_rgb16() >> 8, t, 1).astype(np.uint8), 2),
                  lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGBA 8-bit": (lambda p, t: png_samples(p, np.concatenate(
        [np.roll(_rgb16() >> 8, t, 1), V8[..., None]], -1).astype(np.uint8), 6),
        lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGB 16-bit": (lambda p, t: png_samples(p, np.roll(_rgb16(), t, 1), 2),
                   lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGBA 16-bit": (lambda p, t: png_samples(p, np.concatenate(
        [np.roll(_rgb16(), t, 1), V16[..., None]], -1), 6),
        lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
}


@pytest.mark.parametrize("case", list(PNG_CASES))
def test_png_folder(tmp_path, case):
    write, truth = PNG_CASES[case]
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(2):
        write(folder / f"f{t}.png", t)
    _check_folder(folder, [truth(0), truth(1)])


def test_a_16_bit_grey_png_folder_is_not_white(tmp_path):
    """The issue's case: dark 16-bit grey frames used to read as solid white."""
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(3):
        png_samples(folder / f"{t}.png", np.full((H, W, 1), 4000 * (t + 1), np.uint16), 0)
    means = [rgb.mean() for _, rgb in open_footage(folder)]
    assert means == [4000 // 256, 8000 // 256, 12000 // 256]


# --- TIFF ----------------------------------------------------------------------------

def _cmyk_truth(cmyk8):
    """Pillow's plain CMYK conversion: (255 - c) (255 - k) / 255, and so on."""
    c = cmyk8.astype(np.float64)
    k = 255 - c[..., 3:4]
    return np.round((255 - c[..., :3]) * k / 255).astype(np.uint8)


def _cmyk16():
    return np.stack([V16, 65535 - V16, V16[::-1], V16 // 3], axis=-1)


def _tiff_bits(path, bits, photometric):
    packed = b"".join(np.packbits(row.astype(np.uint8)).tobytes() for row in bits)
    write_tiff(path, np.zeros((H, W, 1), np.uint8), photometric, bits=1, packed=packed)


def _colormap():
    colours, _ = _palette()
    table = np.zeros((3, 256), np.uint16)
    table[:, :8] = colours.T.astype(np.uint16) * 257
    table[0, 1] = 1000  # 16-bit entries keep their high byte: 3
    return table.reshape(-1)


def _colormap_truth(index):
    colours = _palette()[0].copy()
    colours[1, 0] = 1000 >> 8
    return colours[index]


TIFF_CASES = {
    "grey 1-bit": (lambda p, t: _tiff_bits(p, (V16 >> (15 - t)) & 1, 1),
                   lambda t: _grey(((V16 >> (15 - t)) & 1) * 255)),
    "grey 1-bit, white is zero": (lambda p, t: _tiff_bits(p, (V16 >> (15 - t)) & 1, 0),
                                  lambda t: _grey((1 - ((V16 >> (15 - t)) & 1)) * 255)),
    "grey 8-bit": (lambda p, t: write_tiff(p, np.roll(V8, t)[..., None], 1),
                   lambda t: _grey(np.roll(V8, t))),
    "grey 8-bit, white is zero": (lambda p, t: write_tiff(p, np.roll(V8, t)[..., None], 0),
                                  lambda t: _grey(255 - np.roll(V8, t))),
    "grey 16-bit": (lambda p, t: write_tiff(p, np.roll(V16, t)[..., None], 1),
                    lambda t: _grey(np.roll(V8, t))),
    "grey 16-bit, big-endian": (
        lambda p, t: write_tiff(p, np.roll(V16, t)[..., None], 1, big_endian=True),
        lambda t: _grey(np.roll(V8, t))),
    "grey 16-bit, white is zero": (lambda p, t: write_tiff(p, np.roll(V16, t)[..., None], 0),
                                   lambda t: _grey(255 - np.roll(V8, t))),
    "grey+alpha 8-bit": (lambda p, t: write_tiff(p, np.stack([np.roll(V8, t), V8], -1), 1,
                                                 extra=2),
                         lambda t: _grey(np.roll(V8, t))),
    "palette 8-bit, 16-bit colour map": (
        lambda p, t: write_tiff(p, np.roll(_palette()[1], t)[..., None], 3,
                                colormap=_colormap()),
        lambda t: _colormap_truth(np.roll(_palette()[1], t))),
    "RGB 8-bit": (lambda p, t: write_tiff(p, np.roll(_rgb16() >> 8, t, 1).astype(np.uint8), 2),
                  lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGBA 8-bit": (lambda p, t: write_tiff(p, np.concatenate(
        [np.roll(_rgb16() >> 8, t, 1), V8[..., None]], -1).astype(np.uint8), 2, extra=2),
        lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGB 16-bit": (lambda p, t: write_tiff(p, np.roll(_rgb16(), t, 1), 2),
                   lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGB 16-bit, big-endian": (lambda p, t: write_tiff(p, np.roll(_rgb16(), t, 1), 2,
                                                       big_endian=True),
                               lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "RGBA 16-bit": (lambda p, t: write_tiff(p, np.concatenate(
        [np.roll(_rgb16(), t, 1), V16[..., None]], -1), 2, extra=2),
        lambda t: np.roll(_rgb16() >> 8, t, 1).astype(np.uint8)),
    "CMYK 8-bit": (lambda p, t: write_tiff(p, np.roll(_cmyk16() >> 8, t, 1).astype(np.uint8), 5),
                   lambda t: _cmyk_truth(np.roll(_cmyk16() >> 8, t, 1))),
    "CMYK 16-bit": (lambda p, t: write_tiff(p, np.roll(_cmyk16(), t, 1), 5),
                    lambda t: _cmyk_truth(np.roll(_cmyk16() >> 8, t, 1))),
}


@pytest.mark.parametrize("case", list(TIFF_CASES))
def test_tiff_folder(tmp_path, case):
    write, truth = TIFF_CASES[case]
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(2):
        write(folder / f"f{t}.tif", t)
    clip = open_footage(folder)
    for t, rgb in clip:
        if case.startswith("CMYK"):  # Pillow's integer arithmetic rounds within 1
            assert np.abs(rgb.astype(int) - truth(t)).max() <= 1
        else:
            np.testing.assert_array_equal(rgb, truth(t))


REFUSED_TIFFS = {
    # name: (write, words the one line names)
    "32-bit integer grey": (lambda p: write_tiff(p, V16.astype(np.uint32)[..., None] * 65537, 1),
                            "32-bit integer samples"),
    "32-bit float grey": (lambda p: write_tiff(p, (V16 / 65535).astype(np.float32)[..., None], 1,
                                               sample_format=3), "32-bit float samples"),
    "signed 16-bit grey": (lambda p: write_tiff(p, (V16 // 2).astype(np.int16)[..., None], 1,
                                                sample_format=2), "signed 16-bit samples"),
    "CIELab": (lambda p: write_tiff(p, np.stack([V8, V8, V8], -1), 8), "CIELab"),
}


@pytest.mark.parametrize("case", list(REFUSED_TIFFS))
def test_tiff_formats_without_a_known_range_are_refused_in_one_line(tmp_path, case):
    write, words = REFUSED_TIFFS[case]
    folder = tmp_path / "frames"
    folder.mkdir()
    write(folder / "f0.tif")
    with pytest.raises(VspriteError) as info:
        open_footage(folder)
    message = str(info.value)
    assert "\n" not in message and "f0.tif" in message and words in message, message


def test_16_bit_grey_alpha_tiff_read_right_or_refused_by_name(tmp_path):
    """Pillow cannot read it: the line says what the file holds."""
    folder = tmp_path / "frames"
    folder.mkdir()
    write_tiff(folder / "f0.tif", np.stack([V16, V16], -1), 1, extra=2)
    try:
        clip = open_footage(folder)
    except VspriteError as exc:
        message = str(exc)
        assert "\n" not in message and "f0.tif" in message, message
        assert "16-bit grey+alpha TIFF" in message, message
    else:  # a Pillow that reads it must read it right
        np.testing.assert_array_equal(next(iter(clip))[1], _grey(V8))


def test_16_bit_pgm_and_ppm(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "a.pgm").write_bytes(b"P5\n%d %d\n65535\n" % (W, H) + V16.astype(">u2").tobytes())
    clip = open_footage(folder)
    np.testing.assert_array_equal(next(iter(clip))[1], _grey(V8))
    (folder / "a.pgm").unlink()
    (folder / "b.ppm").write_bytes(b"P6\n%d %d\n65535\n" % (W, H)
                                   + _rgb16().astype(">u2").tobytes())
    rgb = next(iter(open_footage(folder)))[1]
    # Pillow rounds 16-bit PPM samples (v / 257), where 16-bit PNG keeps the high byte.
    assert np.abs(rgb.astype(int) - (_rgb16() >> 8)).max() <= 1


def test_pillow_warnings_are_not_printed(tmp_path, recwarn):
    """Palette transparency as bytes makes Pillow's convert() warn; footage is quiet."""
    import warnings

    folder = tmp_path / "frames"
    folder.mkdir()
    colours, index = _palette()
    png_samples(folder / "f0.png", index[..., None], 3, plte=colours.tobytes(),
                trns=bytes([0, 128, 255]))
    warnings.simplefilter("always")
    list(open_footage(folder))
    assert [str(w.message) for w in recwarn if "PIL" in w.filename] == []


# --- video ---------------------------------------------------------------------------

VW, VH = 64, 32


def _encode(path, frames, codec, pix_fmt, color_range=None, options=None):
    import av

    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=10, options=options or {})
        stream.width, stream.height, stream.pix_fmt = VW, VH, pix_fmt
        if color_range is not None:
            stream.codec_context.color_range = color_range
        for frame in frames:
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def _can_encode(codec, pix_fmt) -> bool:
    import av

    try:
        formats = av.codec.Codec(codec, "w").video_formats or []
    except Exception:
        return False
    return codec == "rawvideo" or pix_fmt in [f.name for f in formats]


def _ramp16(t):
    return np.roll(np.tile((np.arange(VW, dtype=np.uint32) * 65535 // (VW - 1)).astype(
        np.uint16), (VH, 1)), 7 * t, axis=1)


def _rgb48(t):
    g = _ramp16(t)
    return np.stack([g, 65535 - g, np.full_like(g, 40000)], -1)


def _from(array, fmt):
    import av

    return av.VideoFrame.from_ndarray(array, format=fmt)


# Blocks of 16x32 (whole 2x2 chroma cells): black, white, red, grey (BT.601 codes).
_YUV = [(16, 128, 128), (235, 128, 128), (81, 90, 240), (126, 128, 128)]


def _yuv_frame(fmt, scale, full_range=False):
    import av

    y = np.zeros((VH, VW), np.uint16)
    u = np.zeros((VH // 2, VW // 2), np.uint16)
    v = np.zeros_like(u)
    for i, (yy, uu, vv) in enumerate(_YUV):
        y[:, 16 * i:16 * i + 16], u[:, 8 * i:8 * i + 8], v[:, 8 * i:8 * i + 8] = yy, uu, vv
    frame = av.VideoFrame(VW, VH, fmt)
    dtype = np.uint16 if scale > 1 else np.uint8
    for plane, values in zip(frame.planes, (y, u, v)):
        rows = (values * scale).astype(dtype)
        line = np.zeros((rows.shape[0], plane.line_size // rows.itemsize), dtype)
        line[:, :rows.shape[1]] = rows
        plane.update(line.tobytes())
    if full_range:
        frame.color_range = 2  # JPEG (full)
    return frame


def _yuv_truth(full_range=False):
    """BT.601 to RGB of each block, limited (16..235) or full range."""
    out = np.zeros((VH, VW, 3))
    for i, (y, u, v) in enumerate(_YUV):
        if full_range:
            yy, uu, vv = y, u - 128.0, v - 128.0
        else:
            yy, uu, vv = (y - 16) * 255 / 219, (u - 128) * 255 / 224, (v - 128) * 255 / 224
        out[:, 16 * i:16 * i + 16] = (yy + 1.402 * vv, yy - 0.344136 * uu - 0.714136 * vv,
                                      yy + 1.772 * uu)
    return np.clip(np.round(out), 0, 255)


VIDEO_CASES = {
    # name: (codec, container suffix, stream pix_fmt, frame(t), truth(t), tolerance, options)
    "gray ffv1": ("ffv1", ".mkv", "gray", lambda t: _from((_ramp16(t) >> 8).astype(np.uint8),
                                                          "gray"),
                  lambda t: _grey(_ramp16(t) >> 8), 0, None),
    "gray16le ffv1": ("ffv1", ".mkv", "gray16le", lambda t: _from(_ramp16(t), "gray16le"),
                      lambda t: _grey(_ramp16(t) >> 8), 0, None),
    "gray16le raw": ("rawvideo", ".nut", "gray16le", lambda t: _from(_ramp16(t), "gray16le"),
                     lambda t: _grey(_ramp16(t) >> 8), 0, None),
    "rgb48le ffv1": ("ffv1", ".mkv", "rgb48le", lambda t: _from(_rgb48(t), "rgb48le"),
                     lambda t: (_rgb48(t) >> 8).astype(np.uint8), 0, None),
    "rgb48le raw": ("rawvideo", ".nut", "rgb48le", lambda t: _from(_rgb48(t), "rgb48le"),
                    lambda t: (_rgb48(t) >> 8).astype(np.uint8), 0, None),
    "yuv420p ffv1": ("ffv1", ".mkv", "yuv420p", lambda t: _yuv_frame("yuv420p", 1),
                     lambda t: _yuv_truth(), 1, None),
    "yuv420p10le ffv1": ("ffv1", ".mkv", "yuv420p10le", lambda t: _yuv_frame("yuv420p10le", 4),
                         lambda t: _yuv_truth(), 1, None),
    "yuv420p10le x264 lossless": ("libx264", ".mp4", "yuv420p10le",
                                  lambda t: _yuv_frame("yuv420p10le", 4),
                                  lambda t: _yuv_truth(), 1, {"qp": "0"}),
}


@pytest.mark.parametrize("case", list(VIDEO_CASES))
def test_video_pixel_format(tmp_path, case):
    codec, suffix, pix_fmt, frame, truth, tolerance, options = VIDEO_CASES[case]
    if not _can_encode(codec, pix_fmt):
        pytest.skip(f"this FFmpeg's {codec} does not encode {pix_fmt}")
    path = tmp_path / f"clip{suffix}"
    _encode(path, [frame(t) for t in range(3)], codec, pix_fmt, options=options)
    got = list(open_footage(path))
    assert len(got) == 3
    for t, rgb in got:
        assert rgb.shape == (VH, VW, 3) and rgb.dtype == np.uint8
        error = np.abs(rgb.astype(int) - truth(t))
        if pix_fmt.startswith("yuv"):  # inside each block: chroma is not interpolated there
            error = np.concatenate([error[:, 16 * i + 2:16 * i + 14] for i in range(4)], 1)
        assert error.max() <= tolerance, (case, error.max())


def test_full_range_yuv_is_read_by_its_range(tmp_path):
    path = tmp_path / "full.mkv"
    _encode(path, [_yuv_frame("yuv420p", 1, full_range=True)] * 2, "ffv1", "yuv420p",
            color_range=2)
    truth = _yuv_truth(full_range=True)
    for _, rgb in open_footage(path):
        error = np.abs(rgb.astype(int) - truth)
        error = np.concatenate([error[:, 16 * i + 2:16 * i + 14] for i in range(4)], 1)
        assert error.max() <= 1


def test_a_pixel_format_that_does_not_convert_is_one_line():
    import av

    from vsprite.precompute.footage._pixels import video_rgb

    class Frame:  # what a format swscale cannot read does
        format = av.VideoFormat("yuv420p10le")

        def to_ndarray(self, **kwargs):
            raise ValueError("Conversion to numpy array with format `rgb24` is not supported")

    with pytest.raises(VspriteError) as info:
        video_rgb(Frame(), "clip.mkv")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("clip.mkv: video pixel format yuv420p10le cannot be converted")
