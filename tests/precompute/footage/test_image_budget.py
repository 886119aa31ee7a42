"""Hostile footage is bounded: frames over the pixel budget are refused from their
header, before decoding, in one line with the budget and the fix; Pillow's own
warnings and errors never reach the user."""

from __future__ import annotations

import math
import re
import struct
import subprocess
import sys
import warnings

import numpy as np
import pytest
from crafted_images import header_png
from PIL import Image

from vsprite.errors import VspriteError
from vsprite.precompute.footage import open_footage
from vsprite.precompute.footage._pixels import MAX_FRAME_PIXELS, check_frame_size

#: Just over the budget: the smallest square above it.
JUST_OVER = math.isqrt(MAX_FRAME_PIXELS) + 1


def _folder(tmp_path, width, height, rows=None):
    folder = tmp_path / "frames"
    folder.mkdir()
    header_png(folder / "0001.png", width, height, rows)
    return folder


def _budget_line(message, file, width, height):
    assert "\n" not in message, message
    assert f"{file}: {width}x{height} pixels is over the " \
           f"{MAX_FRAME_PIXELS // 1_000_000}-megapixel budget" in message, message
    assert "downscale" in message and "ffmpeg" in message, message


def test_the_budget_is_the_pillow_free_constant():
    assert 30_000_000 <= MAX_FRAME_PIXELS < Image.MAX_IMAGE_PIXELS  # 8K fits, Pillow never warns
    check_frame_size("x", 7680, 4320)
    with pytest.raises(VspriteError):
        check_frame_size("x", JUST_OVER, JUST_OVER)


@pytest.mark.parametrize("width, height, rows", [
    (50000, 50000, None),       # Pillow: DecompressionBombError at open
    (12000, 12000, None),       # Pillow: DecompressionBombWarning, then 158 s of work
    (JUST_OVER, JUST_OVER, -1),  # a valid image just over the budget
])
def test_frames_over_the_budget_are_refused_from_the_header(tmp_path, width, height, rows):
    folder = _folder(tmp_path, width, height, height if rows == -1 else rows)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(VspriteError) as info:
            open_footage(folder)
    _budget_line(str(info.value), folder / "0001.png", width, height)
    assert [str(w.message) for w in caught] == []


def test_a_later_frame_over_the_budget_is_refused_before_decoding(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(2):
        Image.fromarray(np.full((24, 32), 40 * t, np.uint8)).save(folder / f"{t}.png")
    header_png(folder / "2.png", 50000, 50000)
    clip = open_footage(folder)
    with pytest.raises(VspriteError) as info:
        list(clip)
    _budget_line(str(info.value), folder / "2.png", 50000, 50000)


def test_a_gif_over_the_budget(tmp_path):
    path = tmp_path / "huge.gif"
    path.write_bytes(b"GIF89a" + struct.pack("<HHBBB", 50000, 50000, 0x80, 0, 0)
                     + b"\0\0\0\xff\xff\xff" + b"," + struct.pack("<HHHHB", 0, 0, 1, 1, 0)
                     + b"\x02\x02\x44\x01\x00;")
    with pytest.raises(VspriteError) as info:
        open_footage(path)
    _budget_line(str(info.value), path, 50000, 50000)


def test_a_video_stream_over_the_budget(tmp_path):
    """A raw-video stream that says it is 6401 x 6401: refused from the stream."""
    path = tmp_path / "huge.y4m"
    path.write_bytes(f"YUV4MPEG2 W{JUST_OVER} H{JUST_OVER} F30:1 Ip A1:1 C420jpeg\nFRAME\n"
                     .encode())
    with pytest.raises(VspriteError) as info:
        open_footage(path)
    _budget_line(str(info.value), path, JUST_OVER, JUST_OVER)


def vsprite(*args, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "vsprite.precompute", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.mark.parametrize("command", ["extract", "texture"])
@pytest.mark.parametrize("width, rows", [(50000, None), (JUST_OVER, -1)],
                         ids=["50000x50000 header", "valid, just over"])
def test_commands_refuse_in_one_line(tmp_path, command, width, rows):
    folder = _folder(tmp_path, width, width, width if rows == -1 else rows)
    out = tmp_path / ("out.sprites" if command == "extract" else "out.mp4")
    result = vsprite(command, folder, "-o", out)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert re.match(rf"vsprite {command}: error: ", lines[0]), lines[0]
    _budget_line(lines[0], folder / "0001.png", width, width)
    assert not out.exists()


def test_quiet_pillow_hides_only_pillow_and_leaves_the_filters_as_they_were():
    from vsprite.precompute.footage._pixels import quiet_pillow

    before = list(warnings.filters)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with quiet_pillow():
            warnings.warn("not Pillow's")
            Image._decompression_bomb_check((12000, 12000))  # warns, from PIL.Image
        Image._decompression_bomb_check((12000, 12000))
    assert [type(w.message).__name__ for w in caught] == ["UserWarning",
                                                          "DecompressionBombWarning"]
    assert list(warnings.filters) == before
