"""`vsprite animate`: rendering through the engine's renderer, --plan, --report, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vsprite.precompute.animate import build_problem, load_scene, plan_scene
from vsprite.precompute.animate._render import frame_schedule, render_frames, scene_camera
from vsprite.precompute.cli import main

SCENE = """
units = "body"
[output]
duration = 2.0
size = [160, 96]
background = [0.0, 0.0, 0.2]
[search]
beam_width = 30
iterations = 100
seed = 7
[[sprites]]
id = "a"
start = [0, 0]
[[sprites]]
id = "b"
start = [4, 0.5]
[[constraints]]
name = "swim right"
type = "velocity"
sprite = "a"
heading = 0
[[constraints]]
type = "location"
sprite = "b"
target = [0, 2]
[[constraints]]
type = "anti-collision"
"""


def test_animate_writes_video_plan_and_report(tmp_path, scene_file, swim_bundle_path, capsys):
    scene = scene_file(SCENE)
    out, plan_path = tmp_path / "out.mp4", tmp_path / "plan.json"
    rc = main(["animate", str(swim_bundle_path), str(scene), "-o", str(out), "--plan",
               str(plan_path), "--report"])
    assert rc == 0
    report = capsys.readouterr().out
    for needle in ("smoothness", "swim right", "location#1", "anti-collision#2", "collisions",
                   "beam search (width 30)", "hill climbing"):
        assert needle in report
    import av

    with av.open(str(out)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) == 50  # 2 s at the bundle's 25 fps
    assert frames[0].shape == (96, 160, 3)
    plan = json.loads(plan_path.read_text())
    assert plan["format"] == "vsprite-plan" and plan["steps"] == 50
    assert [s["id"] for s in plan["sprites"]] == ["a", "b"]
    a = plan["sprites"][0]
    assert len(a["sprite"]) == len(a["position"]) == len(a["source_frame"]) == 50
    # Positions integrate the chosen sprites' velocities (ground plane: v along -z).
    from vsprite.bundle import load_bundle

    bundle = load_bundle(swim_bundle_path)
    pos = np.array(a["position"])
    step = np.diff(pos, axis=0)
    vel = bundle.velocity[np.array(a["sprite"])[1:]]
    np.testing.assert_allclose(step[:, 0], vel[:, 0], atol=2e-3)
    np.testing.assert_allclose(-step[:, 2], vel[:, 1], atol=2e-3)
    assert plan["cost"]["total"] == pytest.approx(
        sum(s["cost"]["total"] for s in plan["sprites"]))


def test_plan_only_and_output_frame_rate(tmp_path, scene_file, swim_bundle_path):
    scene = scene_file(SCENE)
    plan_path = tmp_path / "plan.json"
    assert main(["animate", str(swim_bundle_path), str(scene), "--plan", str(plan_path),
                 "--iterations", "0"]) == 0
    assert plan_path.exists()
    frames = tmp_path / "frames"
    assert main(["animate", str(swim_bundle_path), str(scene), "-o", str(frames),
                 "--fps", "10", "--iterations", "0", "--size", "64x48"]) == 0
    assert len(sorted(frames.glob("frame_*.png"))) == 20  # 2 s at 10 fps


@pytest.mark.parametrize("edit, key", [
    (('type = "anti-collision"', 'type = "teleport"'), ":26: constraints[2].type: unknown "
                                                       "constraint type 'teleport'"),
    (('sprite = "b"', 'sprite = "c"'), ":23: constraints[1].sprite: no sprite 'c'"),
])
def test_bad_scene_is_one_line_and_writes_nothing(tmp_path, scene_file, swim_bundle_path,
                                                  capsys, edit, key):
    scene = scene_file(SCENE.replace(*edit))
    out = tmp_path / "out.mp4"
    rc = main(["animate", str(swim_bundle_path), str(scene), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith(f"vsprite animate: error: {scene}{key}")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [scene]


def test_missing_bundle_and_default_output(tmp_path, scene_file, swim_bundle_path, capsys,
                                           monkeypatch):
    scene = scene_file(SCENE)
    assert main(["animate", str(tmp_path / "none.vsb"), str(scene), "--report"]) == 2
    assert "none.vsb" in capsys.readouterr().err
    # no -o, --plan or --report: the video goes to ./SCENE.mp4, named on stdout
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["animate", str(swim_bundle_path), str(scene), "--size", "64x48"]) == 0
    assert [p.name for p in work.iterdir()] == [scene.stem + ".mp4"]
    assert f"wrote {scene.stem}.mp4" in capsys.readouterr().out


def test_rendered_sprites_are_where_the_plan_puts_them(scene_file, swim_bundle, gl):
    scene = load_scene(scene_file(SCENE))
    problem = build_problem(scene, swim_bundle)
    plan = plan_scene(scene, swim_bundle, problem=problem, iterations=0, progress=False)
    camera = scene_camera(plan)
    world = plan.world_positions()
    background = np.array([0, 0, 51])
    step, frac, _ = frame_schedule(plan)
    assert np.all(frac == 0)  # output fps = bundle fps: one step per frame
    tiles = swim_bundle.tile_bounds.astype(float)
    size = swim_bundle.tile_size / swim_bundle.tile_scale
    assert swim_bundle.meta["plane"] == "ground"
    for k, frame in enumerate(render_frames(plan, ctx=gl, progress=False)):
        if k % 10:
            continue
        for i in range(2):
            # A floor's billboard stands on its lowest opaque row (the position):
            # the middle of the opaque part is that far above it, along the
            # camera's up (billboards face the camera).
            y0, y1 = tiles[plan.sprites[i, step[k]], [1, 3]]
            up = (y1 - (y0 + y1) / 2) / swim_bundle.tile_size * size
            x, y = camera.project(world[i, step[k]] + up * camera.basis()[1])
            # There: opaque fish colour.
            patch = frame[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].reshape(-1, 3)
            assert np.abs(patch.astype(int) - background).sum(axis=1).max() > 60
        corner = frame[:3, :3].reshape(-1, 3).astype(int)
        assert np.abs(corner - background).max() <= 2
