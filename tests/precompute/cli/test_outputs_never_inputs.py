"""No input is ever an output: every subcommand refuses, in one line and before any
work, an output path that resolves to one of its inputs or to another output.

Each case used to exit 0 having destroyed its input (or one of two outputs).
"""

from __future__ import annotations

import re

import hashlib
import os
import shutil
from pathlib import Path

import pytest

from vsprite.precompute.cli import main
from vsprite.precompute.extract import save_sprites
from vsprite.precompute.graph.synthetic import swimming_sprites

SCENE = """\
units = "body"
[output]
duration = 1.0
size = [64, 48]
[[sprites]]
id = "fish"
start = [0, 0]
[search]
iterations = 0
beam_width = 4
"""


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """Real inputs of every kind, in one folder: footage, sprites, bundle, scene."""
    from vsprite.assets.synth import write_fishtank
    from vsprite.bundle import default_bundle_path

    folder = tmp_path_factory.mktemp("inputs")
    write_fishtank(folder / "in.mp4", frames=90, seed=4, size=(240, 180))
    s = swimming_sprites(600, tile=24, seed=5)
    save_sprites(folder / "in.sprites", s.meta, s.arrays())
    shutil.copy(default_bundle_path(), folder / "in.vsb")
    (folder / "scene.toml").write_text(SCENE)
    (folder / "sub").mkdir()
    os.symlink("in.mp4", folder / "link.mp4")
    (folder / "bundles").mkdir()
    shutil.copy(default_bundle_path(), folder / "bundles" / "fish.vsb")
    return folder


@pytest.fixture
def inputs(originals, tmp_path):
    """A fresh copy of the inputs for each case (a case that fails must not spoil the next)."""
    return Path(shutil.copytree(originals, tmp_path / "inputs", symlinks=True))


def _digest(folder):
    """Every file under ``folder`` and its content hash (symbolic links by target)."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in files + [d for d in dirs if os.path.islink(os.path.join(root, d))]:
            path = os.path.join(root, name)
            rel = os.path.relpath(path, folder)
            if os.path.islink(path):
                out[rel] = "-> " + os.readlink(path)
            else:
                with open(path, "rb") as f:
                    out[rel] = hashlib.sha256(f.read()).hexdigest()
    return out


#: (command line with {d} for the inputs' folder, words the one error line holds)
CASES = {
    "extract -o VIDEO": (["extract", "{d}/in.mp4", "-o", "{d}/in.mp4"], "is the input VIDEO"),
    "build -o SPRITES": (["build", "{d}/in.sprites", "-o", "{d}/in.sprites"],
                         "is the input SPRITES"),
    "build -o SPRITES via ..": (["build", "{d}/in.sprites", "-o", "{d}/sub/../in.sprites"],
                                "is the input SPRITES"),
    "make -o VIDEO": (["make", "{d}/in.mp4", "-o", "{d}/in.mp4"], "is the input VIDEO"),
    "make --keep-sprites VIDEO": (["make", "{d}/in.mp4", "-o", "{d}/x.vsb", "--keep-sprites",
                                   "{d}/in.mp4"], "is the input VIDEO"),
    "make -o X --keep-sprites X": (["make", "{d}/in.mp4", "-o", "{d}/x.vsb", "--keep-sprites",
                                    "{d}/x.vsb"], "name the same file"),
    "texture -o VIDEO": (["texture", "{d}/in.mp4", "-o", "{d}/in.mp4"], "is the input VIDEO"),
    "texture LINK -o its target": (["texture", "{d}/link.mp4", "-o", "{d}/in.mp4"],
                                   "is the input VIDEO"),
    "inspect --sheet FILE": (["inspect", "{d}/in.vsb", "--sheet", "{d}/in.vsb"],
                             "is the input FILE"),
    "animate --plan SCENE": (["animate", "{d}/in.vsb", "{d}/scene.toml", "-o", "{d}/a.mp4",
                              "--plan", "{d}/scene.toml"], "is the input SCENE"),
    "animate --plan BUNDLE": (["animate", "{d}/in.vsb", "{d}/scene.toml", "-o", "{d}/a.mp4",
                               "--plan", "{d}/in.vsb"], "is the input BUNDLE"),
    "render -o the folder holding BUNDLE": (["render", "{d}/bundles/fish.vsb", "--frames", "2",
                                             "--size", "64x48", "-o", "{d}/bundles"],
                                            "holds the input BUNDLE"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_output_that_is_an_input_is_refused_and_the_input_kept(inputs, case, capsys):
    argv, needle = CASES[case]
    before = _digest(inputs)
    code = main([word.format(d=inputs) for word in argv])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code != 0
    assert len(lines) == 1 and re.match(r"vsprite [a-z ]+: error: ", lines[0]), err
    assert needle in lines[0], lines[0]
    assert _digest(inputs) == before  # nothing changed, nothing was added
