"""The README's commands and Python example are what the project really does."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_opens_with_the_install_and_test_commands():
    first, second = _blocks("bash")[:2]
    assert first.strip() == "pip install -e '.[dev]' && vsprite play"
    assert second.strip() == "pip install -e '.[dev]' && python -m pytest"
    ci = (README.parent / ".ci" / "run").read_text()
    assert second.strip() in ci  # CI runs the README's test command as written


def test_readme_python_example_runs_headless():
    code = _blocks("python")[0]
    assert len(code.strip().splitlines()) <= 14  # "a 10-line example", give or take
    code = code.replace("range(300)", "range(12)")
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    pixels = namespace["pixels"]
    assert pixels.shape == (720, 1280, 3) and pixels.dtype == np.uint8
    assert namespace["world"].steps >= 5  # 12 frames at 60 Hz display = 6 steps at 30 fps


def test_readme_mini_game_runs_and_writes_what_it_says(tmp_path, monkeypatch):
    """The API section's mini game: 30 fish flocking and one keyboard fish, to PNGs."""
    from PIL import Image

    blocks = _blocks("python")
    assert len(blocks) == 2
    code = blocks[1]
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    world, hero = namespace["world"], namespace["hero"]
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"minigame-{k:03d}.png" for k in (30, 60, 90, 120, 150)]
    for name in names:
        with Image.open(tmp_path / name) as img:
            assert img.size == (640, 360) and img.mode == "RGB"
    assert world.n == 31 and world.controller[hero] != world.controller[0]
    # the hero was steered: right, then up and left from the middle of the tank
    lo, hi = world.bounds
    assert world.position[hero][1] > 0.5 * (lo[1] + hi[1]) + 0.25 * world.body_size
    # the school swims as one (the README's claim for school_settings): headings
    # agree far more than 30 random directions would (about 0.18)
    heading = world.heading[:30].astype(np.float64)
    unit = heading / np.linalg.norm(heading, axis=1, keepdims=True)
    assert np.linalg.norm(unit.mean(axis=0)) > 0.5
    # what the README says about read_pixels: (H, W, 3) uint8, top row first
    pixels = namespace["renderer"].read_pixels()
    assert pixels.shape == (360, 640, 3) and pixels.dtype == np.uint8
    with Image.open(tmp_path / "minigame-150.png") as img:
        assert np.array_equal(np.asarray(img), pixels)
