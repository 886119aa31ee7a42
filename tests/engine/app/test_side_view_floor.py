"""A person walking across a side view: ``--plane auto`` finds the floor line and
playback keeps the walker on it, not in the sky (issue 12)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vsprite.app import camera_for
from vsprite.bundle import load_bundle
from vsprite.render import Renderer
from vsprite.sim import World

W, H = 240, 160
FLOOR_ROW = 130          # the walker's lowest row
BODY = (14, 46)          # width, height in pixels


def _walker_clip(folder, frames=150, seed=0):
    """A striped upright walker pacing left and right along one floor line, over a
    textured wall and floor (a side view at the walker's height)."""
    rng = np.random.default_rng(seed)
    wall = np.zeros((H, W, 3), np.float32)
    wall[:FLOOR_ROW - 20] = (150, 160, 175)
    wall[FLOOR_ROW - 20:] = (120, 100, 80)
    wall += rng.normal(0, 6, wall.shape)
    folder.mkdir()
    for t in range(frames):
        img = wall + rng.normal(0, 2, wall.shape)
        phase = (t % 100) / 100.0
        x = 30 + (180 * (2 * phase if phase < 0.5 else 2 - 2 * phase))
        x0, x1 = int(x), int(x) + BODY[0]
        y0 = FLOOR_ROW + 1 - BODY[1]
        img[y0:FLOOR_ROW + 1, x0:x1] = (40, 60, 200)
        img[y0:y0 + 12, x0:x1] = (230, 190, 160)            # a head
        leg = 4 if (t // 4) % 2 else -4                     # stepping legs
        img[FLOOR_ROW - 12:FLOOR_ROW + 1, x0 + 2 + max(leg, 0):x0 + 6 + max(leg, 0)] = (20, 20, 20)
        Image.fromarray(np.clip(img, 0, 255).astype(np.uint8)).save(folder / f"{t:04d}.png")
    return folder


@pytest.fixture(scope="module")
def walker_bundle(tmp_path_factory):
    from vsprite.precompute.extract import extract_sprites
    from vsprite.precompute.graph import BuildOptions, build_bundle

    clip = _walker_clip(tmp_path_factory.mktemp("walker") / "frames")
    sprites = extract_sprites(clip, plane="auto", progress=False)
    built = build_bundle(sprites, BuildOptions(), source="walker", progress=False)
    return sprites, load_bundle(built.save(clip.parent / "walker.vsb"))


def test_auto_plane_finds_the_floor_of_a_side_view(walker_bundle):
    sprites, bundle = walker_bundle
    assert sprites.meta["plane"] == "ground"
    assert "one line" in sprites.meta["plane_evidence"]
    assert bundle.meta["camera"]["horizon_row"] < FLOOR_ROW


def test_the_walker_stays_on_the_floor_line(walker_bundle, gl):
    _, bundle = walker_bundle
    world = World(bundle, seed=3)
    world.add(1, controller="free")
    camera = camera_for(world, (W, H))
    renderer = Renderer(gl, bundle, size=(W, H), clear_color=(1.0, 0.0, 1.0))
    feet = []
    for _ in range(40):
        world.step(5)
        renderer.render(camera, world.position, world.sprite)
        drawn = np.abs(renderer.read_pixels().astype(np.int16) - (255, 0, 255)).max(axis=2) > 60
        rows = np.flatnonzero(drawn.any(axis=1))
        assert len(rows), "the walker left the picture"
        feet.append(rows.max())
    feet = np.array(feet)
    # On the floor line, within a few pixels, the whole time: never in the sky.
    assert np.abs(feet - FLOOR_ROW).max() <= 6, feet
