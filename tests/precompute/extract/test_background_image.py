"""``extract --background FRAME.png`` reads the plate as footage is read: 16-bit grey
by its true range, a header over the pixel budget refused in one line.

A 16-bit plate used to read as solid white (every pixel 255), and a PNG whose
header says 50000x50000 gave a traceback.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from crafted_images import assert_one_budget_line, header_png, save_sixteen_bit_grey
from PIL import Image

from vsprite.precompute.cli import main

W, H = 160, 120


def _plate8():
    yy, xx = np.mgrid[0:H, 0:W]
    plate = 110 + 50 * np.sin(xx / 7.0) * np.cos(yy / 9.0) + 0.3 * (xx - W / 2)
    return np.clip(np.round(plate), 0, 255).astype(np.uint8)


def _footage(folder, plate, frames=30):
    """A dark disc crossing ``plate``, as a folder of 8-bit grey PNGs."""
    folder.mkdir()
    yy, xx = np.mgrid[0:H, 0:W]
    rng = np.random.default_rng(1)
    for t in range(frames):
        image = plate.astype(np.float64)
        image[np.hypot(xx - 25 - 3.5 * t, yy - 60 - 12 * np.sin(t / 6)) <= 11] = 25
        image += rng.normal(0, 2, image.shape)
        Image.fromarray(np.clip(np.round(image), 0, 255).astype(np.uint8)).save(
            folder / f"{t:03d}.png")
    return folder


def test_a_16_bit_background_plate_is_read_by_its_true_range(tmp_path, capsys):
    from vsprite.precompute.extract import load_sprites

    plate = _plate8()
    folder = _footage(tmp_path / "clip", plate)
    low = np.random.default_rng(2).integers(0, 256, plate.shape).astype(np.uint16)
    wide = save_sixteen_bit_grey(tmp_path / "plate16.png", plate.astype(np.uint16) * 256 + low)
    out = tmp_path / "out.sprites"
    assert main(["extract", str(folder), "--background", str(wide), "-o", str(out)]) == 0, \
        capsys.readouterr().err
    sprites = load_sprites(out)
    np.testing.assert_array_equal(sprites.background, np.repeat(plate[..., None], 3, axis=2))
    assert len(sprites) >= 25  # the disc, found over the right plate


@pytest.mark.parametrize("width, height", [(50000, 50000), (12000, 12000)])
def test_a_background_over_the_budget_is_one_line(tmp_path, width, height):
    folder = _footage(tmp_path / "clip", _plate8(), frames=3)
    header_png(tmp_path / "huge.png", width, height)
    result = subprocess.run([sys.executable, "-m", "vsprite.precompute", "extract", "clip",
                             "--background", "huge.png", "-o", "out.sprites"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    line = assert_one_budget_line(result.stderr, "huge.png", width, height)
    assert line.startswith("vsprite extract: error: "), line
    assert not (tmp_path / "out.sprites").exists()
    assert folder.is_dir()
