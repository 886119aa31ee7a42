"""A user's image goes through one set of rules (``vsprite.io.read_image``): 16-bit
samples by their true range, a pixel budget checked from the header in one line,
Pillow's warnings never printed raw. ``render --foreground MASK.png`` reads by them.

A 16-bit grey mask used to read as solid white (Pillow's ``convert("L")`` clips
16 bits to 255), and a PNG whose header says 50000x50000 gave a traceback.
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from crafted_images import (assert_one_budget_line, header_png, save_sixteen_bit_grey,
                            sixteen_bit_ramp)

from vsprite.errors import VspriteError

#: A header over Pillow's error threshold, and one over its warning threshold only.
HUGE = [(50000, 50000), (12000, 12000)]


def test_16_bit_grey_is_read_by_its_true_range(tmp_path):
    from vsprite.io import read_image

    values, truth = sixteen_bit_ramp(48, 64)
    path = save_sixteen_bit_grey(tmp_path / "grey16.png", values)
    np.testing.assert_array_equal(read_image(path), np.repeat(truth[..., None], 3, axis=2))
    np.testing.assert_array_equal(read_image(path, grey=True), truth)


@pytest.mark.parametrize("width, height", HUGE)
def test_a_header_over_the_budget_is_one_line_and_no_warning(tmp_path, width, height):
    from vsprite.io import IMAGE_PIXEL_BUDGET, read_image

    assert width * height > IMAGE_PIXEL_BUDGET
    path = header_png(tmp_path / "huge.png", width, height)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(VspriteError) as info:
            read_image(path)
    assert_one_budget_line(str(info.value), path, width, height)
    assert [str(w.message) for w in caught] == []


def test_a_special_file_is_still_refused_before_opening(tmp_path):
    from vsprite.io import read_image

    fifo = tmp_path / "mask.png"
    try:
        import os

        os.mkfifo(fifo)
    except (AttributeError, OSError):
        pytest.skip("no FIFOs here")
    with pytest.raises(VspriteError, match="FIFO"):
        read_image(fifo)


def test_the_foreground_mask_reads_16_bit_grey_by_its_true_range(tmp_path):
    from vsprite.cli._options import _read_mask

    values, truth = sixteen_bit_ramp(48, 64)
    path = save_sixteen_bit_grey(tmp_path / "mask16.png", values)
    mask = _read_mask(path)
    np.testing.assert_array_equal(mask, truth)
    assert 0.45 < (mask >= 128).mean() < 0.55  # the lower half of the ramp is not foreground


def vsprite(*args, cwd, timeout=120):
    return subprocess.run([sys.executable, "-m", "vsprite", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("width, height", HUGE)
def test_render_foreground_over_the_budget_is_one_line(tmp_path, width, height):
    header_png(tmp_path / "huge.png", width, height)
    result = vsprite("render", "--foreground", "huge.png", "--frames", "1", "-o", "out.mp4",
                     cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    line = assert_one_budget_line(result.stderr, "huge.png", width, height)
    assert line.startswith("vsprite render: error: "), line
    assert not (tmp_path / "out.mp4").exists()


def test_render_takes_a_16_bit_foreground_mask(tmp_path):
    """The whole path, mask read to picture written (it used to end in a traceback:
    the Player checked the mask against its list of bundles, not the first)."""
    from vsprite.bundle import default_bundle_path, load_bundle

    h, w = load_bundle(default_bundle_path()).background.shape[:2]
    values = np.zeros((h, w), np.uint16)
    values[h // 2:, : w // 3] = 50000  # a post in the lower left
    save_sixteen_bit_grey(tmp_path / "post16.png", values)
    result = vsprite("render", "--foreground", "post16.png", "--frames", "2", "--size", "160x120",
                     "-o", "out.mp4", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out.mp4").stat().st_size > 0
