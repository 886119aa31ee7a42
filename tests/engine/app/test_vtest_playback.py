"""Real floor footage (OpenCV's vtest.avi) played through the footage's camera.

Each sprite is drawn alone where it was filmed (issue 12); its rendered height,
measured from the pixels, must follow the footage's height at that image row.
"""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.app import camera_for
from vsprite.bundle import load_bundle
from vsprite.render import Renderer
from vsprite.sim import World


@pytest.fixture(scope="module")
def walkers(opencv_sample, tmp_path_factory):
    from vsprite.precompute.extract import extract_sprites
    from vsprite.precompute.graph import BuildOptions, build_bundle

    # --plane auto (the default) must see the floor.
    sprites = extract_sprites(opencv_sample("vtest.avi"), objects=8, end=300, progress=False)
    built = build_bundle(sprites, BuildOptions(), source="vtest.sprites", progress=False)
    path = built.save(tmp_path_factory.mktemp("vtest") / "vtest.vsb")
    return sprites, load_bundle(path)


def test_bundle_records_the_footage_camera(walkers):
    sprites, bundle = walkers
    assert sprites.meta["plane"] == "ground", sprites.meta["plane_evidence"]
    assert "per 100 rows" in sprites.meta["plane_evidence"]
    camera = bundle.meta["camera"]
    assert camera["horizon_row"] == pytest.approx(sprites.meta["horizon_row"], abs=1e-3)
    assert camera["focal_px"] == pytest.approx(sprites.meta["focal_px"], rel=1e-4)
    assert camera["height"] > 0
    # The camera law holds for the sprites: depth * (feet row - horizon) = height.
    gap = sprites.bbox[:, 3] - 0.5 - camera["horizon_row"]
    implied = sprites.depth * gap
    assert np.median(np.abs(implied / camera["height"] - 1)) < 0.1


def test_rendered_height_follows_the_footage_height_at_each_row(walkers, gl):
    sprites, bundle = walkers
    frame_w, frame_h = bundle.meta["frame_size"]
    size = (int(frame_w), int(frame_h))
    world = World(bundle)
    camera = camera_for(world, size)
    # Magenta behind: dark clothes stand out from it (from black they would not).
    renderer = Renderer(gl, bundle, size=size, clear_color=(1.0, 0.0, 1.0))
    focal = bundle.meta["camera"]["focal_px"]
    rng = np.random.default_rng(0)
    originals = np.flatnonzero(bundle.mirrored == 0)
    picks = rng.choice(originals, size=min(120, len(originals)), replace=False)
    rows, rendered, filmed = [], [], []
    for i in picks:
        src = int(bundle.source_index[i])
        x = float(sprites.position[src, 0])
        point = np.array([[x, 0.0, -focal * float(bundle.depth[i])]], np.float32)
        renderer.render(camera, point, np.array([i]))
        img = renderer.read_pixels()
        drawn = np.abs(img.astype(np.int16) - (255, 0, 255)).max(axis=2) > 40
        ys = np.flatnonzero(drawn.any(axis=1))
        if len(ys) == 0:
            continue
        rows.append(float(sprites.bbox[src, 3]))
        rendered.append(ys.max() + 1 - ys.min())
        filmed.append(float(sprites.bbox[src, 3] - sprites.bbox[src, 1]))
    rows, rendered, filmed = map(np.array, (rows, rendered, filmed))
    assert len(rows) >= 100
    # The footage's height-against-row line, and the render's, by row band.
    line = np.poly1d(np.polyfit(rows, filmed, 1))
    assert line.coeffs[0] > 0.1  # people lower in the picture are taller
    for band in np.array_split(np.argsort(rows), 3):  # far, middle, near
        ratio = np.median(rendered[band]) / np.median(line(rows[band]))
        assert ratio == pytest.approx(1.0, abs=0.15), (rows[band].mean(), ratio)
    renderer.release()
