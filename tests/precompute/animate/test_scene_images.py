"""A scene's images (an area's ``mask``, ``[output] background``) are read by the
rules of every user's image: 16-bit grey by its true range, a header over the
pixel budget refused in one line that keeps the ``file:line: key:`` prefix.

A 16-bit mask used to mark the whole picture (clipped to white), a 16-bit
background rendered white, and a 50000x50000 header gave a traceback.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from crafted_images import (assert_one_budget_line, header_png, save_sixteen_bit_grey,
                            sixteen_bit_ramp)

from vsprite.precompute.animate import build_problem, load_scene, plan_scene

SEARCH = """
[search]
beam_width = 4
iterations = 0
[[sprites]]
id = "a"
start = [0, 0]
"""
MASK_SCENE = """
[output]
duration = 0.2
size = [64, 48]
""" + SEARCH + """
[[constraints]]
type = "area"
mask = "{mask}"
"""
BACKGROUND_SCENE = """
[output]
duration = 0.2
size = [64, 48]
background = "{background}"
""" + SEARCH


def test_a_16_bit_mask_marks_its_true_area(scene_file, default_bundle, tmp_path):
    from vsprite.precompute.animate._terms import AreaTerm

    # A disc at 3/4 of full scale on a ground at 1/4: every sample is over 255.
    yy, xx = np.mgrid[0:80, 0:100]
    disc = np.hypot(xx - 49.5, yy - 39.5) <= 30
    values = np.where(disc, 0xC000, 0x4000).astype(np.uint16)
    values += np.random.default_rng(0).integers(0, 256, values.shape).astype(np.uint16)
    save_sixteen_bit_grey(tmp_path / "disc16.png", values)
    scene = load_scene(scene_file(MASK_SCENE.format(mask="disc16.png")))
    problem = build_problem(scene, default_bundle)
    area = next(t for t in problem.terms if isinstance(t, AreaTerm))
    np.testing.assert_array_equal(area.inside, disc)


def test_a_16_bit_background_is_read_by_its_true_range(scene_file, default_bundle, tmp_path):
    from vsprite.precompute.animate._render import _background

    values, truth = sixteen_bit_ramp(48, 64)
    save_sixteen_bit_grey(tmp_path / "bg16.png", values)
    scene = load_scene(scene_file(BACKGROUND_SCENE.format(background="bg16.png")))
    plan = plan_scene(scene, default_bundle, progress=False)
    np.testing.assert_array_equal(_background(plan), np.repeat(truth[..., None], 3, axis=2))


@pytest.mark.parametrize("scene, key", [(MASK_SCENE.format(mask="huge.png"),
                                         "constraints[0].mask"),
                                        (BACKGROUND_SCENE.format(background="huge.png"),
                                         "output.background")], ids=["mask", "background"])
@pytest.mark.parametrize("width, height", [(50000, 50000), (12000, 12000)])
def test_a_scene_image_over_the_budget_is_one_line(scene_file, tmp_path, scene, key, width,
                                                     height):
    scene_file(scene)
    header_png(tmp_path / "huge.png", width, height)
    result = subprocess.run([sys.executable, "-m", "vsprite.precompute", "animate", "default",
                             "scene.toml", "-o", "out.mp4"], cwd=tmp_path, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    line = assert_one_budget_line(result.stderr, "huge.png", width, height)
    assert re.match(rf"vsprite animate: error: scene\.toml:\d+: {re.escape(key)}: huge\.png: ",
                    line), line
    assert not (tmp_path / "out.mp4").exists()
