"""`vsprite build`, `vsprite make` and `vsprite inspect NAME.vsb` from the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vsprite.bundle import load_bundle
from vsprite.precompute.cli import main
from vsprite.precompute.extract import SpriteSet, save_sprites
from vsprite.precompute.graph.synthetic import swimming_sprites


@pytest.fixture(scope="module")
def sprites_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("build") / "fish.sprites"
    s = swimming_sprites(600, tile=24, seed=5)
    save_sprites(path, s.meta, s.arrays())
    return path


def _error_line(capsys):
    err = capsys.readouterr().err.strip()
    # A value outside an option's limits is argparse's line: "vsprite build: error: ...".
    assert err.startswith(("vsprite build: error: ", "vsprite make: error: ")), err
    assert "\n" not in err and "Traceback" not in err
    return err


def test_build_writes_a_bundle_and_inspect_reports_it(sprites_file, tmp_path, capsys):
    out = tmp_path / "fish.vsb"
    assert main(["build", str(sprites_file), "-o", str(out), "--top-k", "16",
                 "--blend-frames", "4", "--directions", "8"]) == 0
    bundle = load_bundle(out)
    assert bundle.blend_frames == 4 and bundle.value_direction.shape[:2] == (8, 5)
    assert bundle.meta["options"]["top_k"] == 16
    capsys.readouterr()

    assert main(["inspect", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    for key in ("kind", "sprites", "edges", "directions", "blend_frames"):
        assert key in info
    assert info["kind"] == "bundle"
    assert info["sprites"] == bundle.n_sprites and info["edges"] == bundle.n_edges
    assert info["directions"] == 8 and info["blend_frames"] == 4
    assert info["mean_successors"] == pytest.approx(bundle.n_edges / bundle.n_sprites)
    assert 0 < info["scc_fraction"] <= 1
    # Coverage: sprites moving within +-22.5 degrees of each direction, counted directly.
    v = bundle.velocity.astype(np.float64)
    heading = np.degrees(np.arctan2(v[:, 1], v[:, 0])) % 360
    moving = np.hypot(v[:, 0], v[:, 1]) >= info["still_speed"]
    east = int(np.sum(moving & ((heading <= 22.5) | (heading >= 337.5))))
    north = int(np.sum(moving & (np.abs(heading - 90) <= 22.5)))
    assert info["coverage"]["E"] == east and info["coverage"]["N"] == north

    # Held goal headings: the 16 of the quality report, each either held or not.
    assert sorted(info["held_goals_deg"] + info["unheld_goals_deg"]) == [22.5 * k
                                                                         for k in range(16)]

    assert main(["inspect", str(out)]) == 0
    text = capsys.readouterr().out
    assert "sprites" in text and "coverage" in text and "blend frames 4" in text
    assert f"the footage holds {len(info['held_goals_deg'])} of 16 goal headings" in text


def test_build_default_output_is_beside_the_input(sprites_file, tmp_path, capsys):
    local = tmp_path / "tank.sprites"
    local.write_bytes(sprites_file.read_bytes())
    assert main(["build", str(local)]) == 0
    assert (tmp_path / "tank.vsb").is_file()
    assert "successors per sprite" in capsys.readouterr().out


def test_inspect_plots(sprites_file, tmp_path, capsys):
    out = tmp_path / "fish.vsb"
    assert main(["build", str(sprites_file), "-o", str(out)]) == 0
    plots = tmp_path / "plots"
    sheet = tmp_path / "sheet.png"
    assert main(["inspect", str(out), "--plots", str(plots), "--sheet", str(sheet)]) == 0
    from PIL import Image

    for name in ("costs.png", "coverage.png", "rollouts.png"):
        img = np.asarray(Image.open(plots / name).convert("RGB"))
        assert img.shape[0] > 300 and img.shape[1] > 300
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20, name
    assert sheet.is_file()
    # The distance heat map is darkest ("cheap") on its diagonal: D[i, i] = 0.
    costs = np.asarray(Image.open(plots / "costs.png").convert("RGB")).astype(int)
    panel = costs[28:428, 0:400]
    diagonal = panel[np.arange(5, 395), np.arange(5, 395)]
    off = panel[np.arange(5, 395), (np.arange(5, 395) + 200) % 400]
    assert diagonal.sum(axis=1).mean() < off.sum(axis=1).mean() - 100


# ------------------------------------------------------------------ bad input

def _build_fails(capsys, args, out):
    assert main(["build", *args, "-o", str(out)]) == 2
    line = _error_line(capsys)
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}*"))  # no temporary left behind
    return line


def test_corrupt_and_truncated_sprites_files(sprites_file, tmp_path, capsys):
    out = tmp_path / "out.vsb"
    corrupt = tmp_path / "corrupt.sprites"
    corrupt.write_bytes(np.random.default_rng(0).bytes(5000))
    assert "corrupt.sprites" in _build_fails(capsys, [str(corrupt)], out)
    truncated = tmp_path / "truncated.sprites"
    data = sprites_file.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    assert "truncated.sprites" in _build_fails(capsys, [str(truncated)], out)
    missing = tmp_path / "missing.sprites"
    assert "no such file" in _build_fails(capsys, [str(missing)], out)


def test_file_of_the_wrong_kind(sprites_file, tmp_path, capsys):
    bundle = tmp_path / "fish.vsb"
    assert main(["build", str(sprites_file), "-o", str(bundle)]) == 0
    capsys.readouterr()
    out = tmp_path / "again.vsb"
    line = _build_fails(capsys, [str(bundle)], out)
    assert "'bundle'" in line and "'sprites'" in line
    text = tmp_path / "notes.sprites"
    text.write_text("not a sprites file\n")
    assert "not a vsprite file" in _build_fails(capsys, [str(text)], out)


def _subset(s: SpriteSet, count: int) -> SpriteSet:
    arrays = {k: v[:count] for k, v in s.arrays().items()}
    return SpriteSet(s.meta, arrays)


def test_too_few_sprites(tmp_path, capsys):
    few = tmp_path / "few.sprites"
    s = _subset(swimming_sprites(40, tile=16, seed=2), 10)
    save_sprites(few, s.meta, s.arrays())
    line = _build_fails(capsys, [str(few)], tmp_path / "few.vsb")
    assert "only 10 sprites" in line


def test_footage_whose_graph_has_no_cycle(tmp_path, capsys):
    # One run of unrelated noise tiles: no jump is as good as the original
    # transition, so the graph is a single chain.
    s = swimming_sprites(80, tile=16, seed=2, run_length=(80, 80))
    arrays = s.arrays()
    rng = np.random.default_rng(9)
    arrays["tiles"] = rng.integers(0, 256, size=arrays["tiles"].shape, dtype=np.uint8)
    path = tmp_path / "noise.sprites"
    save_sprites(path, s.meta, arrays)
    line = _build_fails(capsys, [str(path)], tmp_path / "noise.vsb")
    assert "no cycle" in line


def test_bad_options(sprites_file, tmp_path, capsys):
    out = tmp_path / "o.vsb"
    assert "--alpha" in _build_fails(capsys, [str(sprites_file), "--alpha", "1.5"], out)
    assert "--top-k" in _build_fails(capsys, [str(sprites_file), "--top-k", "0"], out)
    assert "weight" in _build_fails(capsys, [str(sprites_file), "--image-weight", "-1"], out)
    nowhere = tmp_path / "no" / "such" / "dir" / "o.vsb"
    assert main(["build", str(sprites_file), "-o", str(nowhere)]) == 2
    assert "does not exist" in _error_line(capsys)


# ------------------------------------------------------------- end to end

@pytest.fixture(scope="module")
def tank_bundle(tmp_path_factory):
    """Synthetic fish-tank footage -> `vsprite make` -> bundle (about 10 s)."""
    synth = pytest.importorskip("vsprite.assets.synth")
    pytest.importorskip("vsprite.precompute.cli.extract")
    folder = tmp_path_factory.mktemp("tank")
    video, _ = synth.write_fishtank(folder / "tank.mp4", frames=900, seed=1, size=(320, 240))
    out = folder / "tank.vsb"
    sprites = folder / "tank.sprites"
    assert main(["make", str(video), "-o", str(out), "--keep-sprites", str(sprites)]) == 0
    return out, sprites


def test_make_on_synthetic_tank_steers_the_fish(tank_bundle):
    out, sprites = tank_bundle
    assert sprites.is_file()
    bundle = load_bundle(out)
    stats = bundle.meta["stats"]
    assert stats["scc_fraction"] >= 0.9
    assert stats["mean_successors"] >= 3
    arrays, alpha, blend = bundle.arrays(), bundle.alpha, bundle.blend_frames
    offsets, target = arrays["edge_offsets"], arrays["edge_target"]
    cost = arrays["edge_cost"].astype(np.float64)
    values = arrays["value_direction"].astype(np.float64)
    rng = np.random.default_rng(0)
    starts = rng.integers(0, bundle.n_sprites, size=20)
    coverage = stats["coverage"]
    for d, theta in enumerate(bundle.directions.astype(np.float64)):
        if coverage[d] < 0.03 * bundle.n_sprites:
            continue
        errors = []
        for s in starts:
            i = int(s)
            for step in range(blend + 100):
                a, b = offsets[i], offsets[i + 1]
                j = target[a:b]
                level = max(blend - step, 0)
                if level:
                    f = cost[a:b] + alpha * values[d, level - 1, j]
                else:
                    f = cost[a:b] + arrays["direction_cost"][d, j] + alpha * values[d, 0, j]
                i = int(j[np.argmin(f)])
                if step >= blend:
                    vx, vy = bundle.velocity[i]
                    err = np.angle(np.exp(1j * (np.arctan2(vy, vx) - theta)))
                    errors.append(abs(np.degrees(err)))
        assert np.mean(errors) <= 20.0, f"direction {np.degrees(theta):.0f}"


def test_make_rejects_bad_build_options_before_extracting(tmp_path, capsys):
    pytest.importorskip("vsprite.precompute.cli.extract")
    out = tmp_path / "x.vsb"
    video = tmp_path / "missing.mp4"
    assert main(["make", str(video), "-o", str(out), "--alpha", "2"]) == 2
    assert "--alpha" in _error_line(capsys)
    assert not out.exists()


def test_make_on_real_footage_gives_a_safe_steerable_bundle(opencv_sample, tmp_path, capsys):
    """Pedestrians in OpenCV's vtest.avi: invariants, and steering where they walk."""
    pytest.importorskip("vsprite.precompute.cli.extract")
    from scipy.sparse.csgraph import connected_components

    from vsprite.precompute.graph import EdgeList, bellman_residual

    video = opencv_sample("vtest.avi")
    out = tmp_path / "walkers.vsb"
    assert main(["make", str(video), "-o", str(out), "--end", "#300"]) == 0
    bundle = load_bundle(out)
    graph = EdgeList(bundle.edge_offsets, bundle.edge_target, bundle.edge_cost)
    assert np.diff(bundle.edge_offsets).min() >= 1
    count, _ = connected_components(graph.to_sparse(), directed=True, connection="strong")
    assert count == 1
    scale = float(bundle.value_direction.max())
    for d in range(len(bundle.directions)):
        assert bellman_residual(graph, bundle.value_direction[d, 0], bundle.alpha,
                                bundle.direction_cost[d]) <= 1e-6 * scale
    stats = bundle.meta["stats"]
    best = int(np.argmax(stats["coverage"]))
    assert stats["rollout_heading_error_deg"][best] <= 20.0
