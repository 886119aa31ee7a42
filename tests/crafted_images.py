"""Image files crafted byte by byte for the tests of hostile input (no Pillow involved).

Import it as ``from crafted_images import header_png``: ``tests/`` is on the path
(pytest puts the folder of ``tests/conftest.py`` there).
"""

from __future__ import annotations

import struct
import zlib


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def header_png(path, width, height, rows=None):
    """A grey 8-bit PNG whose IHDR says ``width`` x ``height`` (correct CRCs).

    ``rows``: how many rows of zeros its IDAT holds (all: a valid image, which
    compresses to a few kB; default 1, a header with a token of data).
    """
    rows = 1 if rows is None else rows
    raw = zlib.compressobj(9)
    line = b"\0" * (width + 1)
    idat = b"".join(raw.compress(line) for _ in range(rows)) + raw.flush()
    path.write_bytes(b"\x89PNG\r\n\x1a\n"
                     + _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
                     + _chunk(b"IDAT", idat) + _chunk(b"IEND", b""))
    return path


def sixteen_bit_ramp(height, width):
    """``(H, W)`` uint16 grey from 0 to 65535, and its truth in 8 bits (the high byte).

    Almost every sample is over 255, so a reader that clips 16 bits to 8 (Pillow's
    own ``convert``) sees solid white.
    """
    import numpy as np

    values = (np.arange(height * width, dtype=np.int64) * 65535 // (height * width - 1))
    values = values.reshape(height, width).astype(np.uint16)
    return values, (values >> 8).astype(np.uint8)


def save_sixteen_bit_grey(path, values):
    """``values`` (uint16) as a 16-bit grey PNG, checked to be one on disk."""
    from PIL import Image

    Image.fromarray(values).save(path)
    with Image.open(path) as im:
        assert im.mode.startswith("I;16"), im.mode
    return path


def assert_one_budget_line(stderr: str, path, width: int, height: int) -> str:
    """``stderr`` is one line naming ``path``, its size and the pixel budget, and the fix;
    Pillow's own warning text is nowhere in it. Returns the line."""
    import re

    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "DecompressionBomb" not in stderr and "Warning" not in stderr, stderr
    line = lines[0]
    assert f"{path}: {width}x{height} pixels is over the " in line, line
    assert re.search(r"over the \d+-megapixel budget", line), line
    assert "downscale" in line and "ffmpeg" in line, line
    return line
