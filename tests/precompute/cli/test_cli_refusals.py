"""Bad outputs and bad values that used to give a traceback, a PNG named .txt, or a
bundle that divides by zero at play time: each is now one line and no output."""

from __future__ import annotations

import re

import json
import os
import subprocess
import sys
import zipfile

import pytest

from vsprite.precompute.cli import main
from vsprite.precompute.extract import save_sprites
from vsprite.precompute.graph.synthetic import swimming_sprites

#: /proc passes os.access() for root and still refuses to create anything in it.
PROC_REFUSES = os.access("/proc", os.W_OK)


@pytest.fixture(scope="module")
def sprites_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("refusals") / "fish.sprites"
    s = swimming_sprites(400, tile=24, seed=5)
    save_sprites(path, s.meta, s.arrays())
    return path


def _one_line(capsys, *needles):
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and re.match(r"vsprite [a-z ]+: error: ", lines[0]), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def _with_meta(src, dst, **changes):
    """A copy of the container ``src`` whose meta.json has ``changes``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "meta.json":
                meta = json.loads(data)
                meta.update(changes)
                data = json.dumps(meta).encode()
            zout.writestr(info, data)
    return dst


def test_inspect_sheet_must_be_a_png(tmp_path, capsys):
    from vsprite.bundle import default_bundle_path

    assert main(["inspect", str(default_bundle_path()), "--sheet",
                 str(tmp_path / "s.txt")]) == 2
    _one_line(capsys, "s.txt", ".png")
    assert list(tmp_path.iterdir()) == []


def test_inspect_plots_onto_a_file_is_one_line(tmp_path, capsys):
    from vsprite.bundle import default_bundle_path

    (tmp_path / "plots").write_text("not a folder")
    assert main(["inspect", str(default_bundle_path()), "--plots",
                 str(tmp_path / "plots")]) == 2
    _one_line(capsys, "needs a folder")


@pytest.mark.skipif(not PROC_REFUSES, reason="needs a /proc that access() calls writable")
@pytest.mark.parametrize("option, path", [("--plots", "/proc/vsprite-plots"),
                                          ("--sheet", "/proc/vsprite-sheet.png")])
def test_inspect_into_a_folder_that_refuses_writes_is_one_line(option, path, capsys):
    from vsprite.bundle import default_bundle_path

    assert main(["inspect", str(default_bundle_path()), option, path]) == 2
    _one_line(capsys, path, "cannot write")


@pytest.mark.skipif(os.getuid() == 0, reason="root writes into read-only folders")
def test_inspect_plots_into_an_unwritable_folder_is_one_line(tmp_path, capsys):
    from vsprite.bundle import default_bundle_path

    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    assert main(["inspect", str(default_bundle_path()), "--plots", str(locked / "p")]) == 2
    _one_line(capsys, "not writable")


@pytest.mark.skipif(not PROC_REFUSES, reason="needs a /proc that access() calls writable")
def test_render_onto_a_filesystem_that_refuses_writes_is_one_line():
    result = subprocess.run([sys.executable, "-m", "vsprite.precompute", "render", "--frames", "2",
                             "--size", "64x48", "-o", "/proc/vsprite.mp4"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and "cannot write output" in result.stderr


@pytest.mark.skipif(not PROC_REFUSES, reason="needs a /proc that access() calls writable")
def test_build_onto_a_filesystem_that_refuses_writes_is_one_line(sprites_file, capsys):
    assert main(["build", str(sprites_file), "-o", "/proc/vsprite.vsb"]) == 2
    _one_line(capsys, "/proc/vsprite.vsb", "cannot write")


@pytest.mark.parametrize("key", ["fps", "tile_scale"])
def test_build_refuses_sprites_with_a_zero_rate_or_scale(sprites_file, tmp_path, key, capsys):
    bad = _with_meta(sprites_file, tmp_path / "bad.sprites", **{key: 0.0})
    out = tmp_path / "bad.vsb"
    assert main(["build", str(bad), "-o", str(out)]) == 2
    _one_line(capsys, "bad.sprites", key)
    assert not out.exists()


def _scene(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


SPRITE = '[[sprites]]\nid = "fish"\nstart = [0, 0]\n'


@pytest.mark.parametrize("output, needle", [
    ("duration = 1e300", "output.duration"),
    ("frames = 100000000\nfps = 30", "output.frames"),
    ("frames = 1000\nfps = 0.001", "output.frames"),
    ("duration = 2\nfps = 1e9", "output.fps"),
])
def test_a_scene_of_absurd_length_is_one_line(tmp_path, output, needle, capsys):
    scene = _scene(tmp_path, f"[output]\n{output}\n{SPRITE}")
    assert main(["animate", "default", str(scene), "--report"]) == 2
    _one_line(capsys, "scene.toml:", needle)


def test_a_start_far_outside_the_tank_is_one_line(tmp_path, capsys):
    scene = _scene(tmp_path, '[output]\nduration = 1\n[[sprites]]\nid = "fish"\n'
                             'start = [100000, 0]\n')
    assert main(["animate", "default", str(scene), "--report"]) == 2
    _one_line(capsys, "scene.toml:5: sprites[0].start", "far outside the tank")


@pytest.mark.parametrize("polygon", ["[[0, 0], [1, 1], [2, 2]]", "[[3, 3], [3, 3], [3, 3]]",
                                     "[[0, 0], [10, 0], [20, 0], [5, 0]]"])
def test_an_area_without_area_is_one_line(tmp_path, polygon, capsys):
    scene = _scene(tmp_path, f'[output]\nduration = 1\n{SPRITE}[[constraints]]\n'
                             f'type = "area"\nsprite = "fish"\npolygon = {polygon}\n')
    assert main(["animate", "default", str(scene), "--report"]) == 2
    _one_line(capsys, "constraints[0].polygon", "no area")
