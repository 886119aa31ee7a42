"""`vsprite render A.vsb B.vsb --count N --count M`: several species in one tank."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import vsprite
from vsprite.app import Player
from vsprite.bundle import save_bundle
from vsprite.errors import VspriteError

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]


def run_vsprite(*args, cwd):
    return subprocess.run([*VSPRITE, *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def blue_fish(tmp_path_factory):
    """The shipped fish with pure blue tiles: a second species no other pixel matches."""
    fish = vsprite.load_bundle()
    arrays = fish.arrays()
    tiles = arrays["tiles"].copy()
    tiles[..., 0] = 0
    tiles[..., 1] = 0
    tiles[..., 2] = tiles[..., 3]          # premultiplied: pure blue where opaque
    arrays["tiles"] = tiles
    return save_bundle(tmp_path_factory.mktemp("species") / "blue.vsb", fish.meta, arrays)


def _blue_pixels(frame: np.ndarray) -> int:
    r, g, b = (frame[..., i].astype(np.int16) for i in range(3))
    return int(((b > 150) & (r < 40) & (g < 40)).sum())


def test_player_puts_each_count_in_its_own_species(blue_fish):
    player = Player([vsprite.load_bundle(), vsprite.load_bundle(blue_fish)], control="flock",
                    count=[5, 2])
    assert np.bincount(player.world.bundle_index, minlength=2).tolist() == [5, 2]
    # A bundle without a count gets the control's default.
    player = Player([vsprite.load_bundle(), vsprite.load_bundle(blue_fish)], control="mouse",
                    count=[3])
    assert np.bincount(player.world.bundle_index, minlength=2).tolist() == [3, 1]
    with pytest.raises(VspriteError, match="3 counts for 2 bundles"):
        Player([vsprite.load_bundle(), vsprite.load_bundle(blue_fish)], count=[1, 2, 3])


def test_render_draws_both_species(blue_fish, tmp_path):
    out = tmp_path / "frames"
    proc = run_vsprite("render", "default", blue_fish, "--count", "6", "--count", "3",
                   "--control", "flock", "--frames", "6", "--size", "480x270", "-o", out,
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    last = np.asarray(Image.open(sorted(out.iterdir())[-1]).convert("RGB"))
    assert _blue_pixels(last) > 200              # the blue species is drawn ...
    alone = tmp_path / "alone"
    proc = run_vsprite("render", "default", "--count", "6", "--control", "flock", "--frames", "6",
                   "--size", "480x270", "-o", alone, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    last = np.asarray(Image.open(sorted(alone.iterdir())[-1]).convert("RGB"))
    assert _blue_pixels(last) < 20               # ... and nothing else is that blue


def test_more_counts_than_bundles_is_one_line(tmp_path):
    proc = run_vsprite("render", "default", "--count", "2", "--count", "3", "--frames", "1",
                   "-o", tmp_path / "x.mp4", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "vsprite render: error: 2 counts for 1 bundle: give at most one --count per bundle"]
    assert not (tmp_path / "x.mp4").exists()


def test_an_output_folder_holding_the_second_bundle_is_refused(blue_fish, tmp_path):
    """PNG frames replace their folder as a whole: the second bundle in it would go."""
    proc = run_vsprite("render", "default", blue_fish, "--frames", "1", "-o", blue_fish.parent,
                   cwd=tmp_path)
    assert proc.returncode == 2
    assert "BUNDLE 2" in proc.stderr
    assert blue_fish.exists()
