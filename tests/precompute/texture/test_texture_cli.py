"""`vsprite texture` and `vsprite inspect NAME.vtx` end to end, bad input included."""

import json

import numpy as np
import pytest
from PIL import Image

from vsprite.assets.synth._periodic import periodic_clip
from vsprite.texture import load_texture
from vsprite.precompute.cli import main
from vsprite.precompute.footage import open_footage


@pytest.fixture(scope="module")
def clip_folder(tmp_path_factory):
    """A short periodic clip as a PNG folder (lossless, so costs are exact)."""
    folder = tmp_path_factory.mktemp("clip") / "periodic"
    periodic_clip(frames=64, size=(48, 36), period=16).write(folder)
    return folder


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("mode, output", [("random", "out.mp4"), ("loop", "out.gif"),
                                          ("symmetric", "frames"), ("hybrid", "out.mp4")])
def test_every_mode_writes_its_output(tmp_path, capsys, clip_folder, mode, output):
    target = tmp_path / output
    code, out, err = run(capsys, "texture", clip_folder, "-o", target, "--mode", mode,
                         "--seconds", 2, "--crossfade", 2, "--fps", 24)
    assert code == 0, err
    assert f"mode {mode}" in out
    clip = open_footage(target)
    count = sum(1 for _ in clip)
    if mode == "loop":
        loop = int(out.split("loop of ")[1].split()[0])
        assert count % loop == 0 and count >= 2 * 24 * 0.9  # whole cycles covering 2 s
    else:
        assert count == 48  # 2 s at 24 fps


def test_save_graph_is_deterministic_and_inspect_reads_it(tmp_path, capsys, clip_folder):
    a = tmp_path / "a.vtx"
    written = []
    for _ in range(2):
        code, out, err = run(capsys, "texture", clip_folder, "-o", a, "--save-graph",
                             "--mode", "loop", "--max-length", 40)
        assert code == 0, err
        written.append(a.read_bytes())
    assert written[0] == written[1]
    texture = load_texture(a)
    assert texture.mode == "loop" and texture.loop_frames.shape[0] % 16 == 0
    code, out, _ = run(capsys, "inspect", a, "--json")
    info = json.loads(out)
    assert info["kind"] == "texture"
    assert info["frames"] == 64 and info["edges"] == texture.n_edges
    assert info["jumps"] == info["edges"] - info["original_edges"] > 0
    assert info["loop_length"] == texture.loop_frames.shape[0]
    code, out, _ = run(capsys, "inspect", a, "--plots", tmp_path / "plots")
    assert code == 0 and "video texture" in out and "loop" in out
    matrix = np.asarray(Image.open(tmp_path / "plots" / "distance_matrix.png").convert("RGB"))
    arcs = np.asarray(Image.open(tmp_path / "plots" / "jumps.png").convert("RGB"))
    # The diagonal (D[i, i] = 0) is black; frames a period apart are dark too.
    scale = (matrix.shape[0] - 48) // 64
    centre = lambda i, j: matrix[24 + int((i + 0.5) * scale), 24 + int((j + 0.5) * scale)]
    assert centre(30, 30).max() < 10 and centre(10, 26).max() < 60
    assert centre(10, 18).min() > 100
    blue = (arcs[..., 2] > 180) & (arcs[..., 0] < 80)
    assert blue.sum() > 50  # the loop's jump is drawn


def test_a_vtx_name_implies_save_graph_and_other_names_do_not(tmp_path, capsys, clip_folder):
    code, _, err = run(capsys, "texture", clip_folder, "-o", tmp_path / "t.vtx")
    assert code == 0, err
    assert load_texture(tmp_path / "t.vtx").n_frames == 64
    code, _, err = run(capsys, "texture", clip_folder, "-o", tmp_path / "t.mp4", "--save-graph")
    assert code == 2 and "NAME.vtx" in err and not (tmp_path / "t.mp4").exists()


def one_line_error(err):
    lines = [line for line in err.splitlines() if line.strip()]
    # An option outside its limits is argparse's line: "vsprite texture: error: ...".
    assert len(lines) == 1 and lines[0].startswith("vsprite texture: error:"), err
    assert "Traceback" not in err
    return lines[0]


def test_a_clip_too_short_is_refused_without_output(tmp_path, capsys):
    short = tmp_path / "short"
    periodic_clip(frames=5, size=(32, 24)).write(short)
    out = tmp_path / "out.mp4"
    code, _, err = run(capsys, "texture", short, "-o", out)
    assert code == 2
    line = one_line_error(err)
    assert str(short) in line and "only 5 frames" in line
    assert not out.exists() and list(tmp_path.glob(".out*")) == []


def test_an_unreadable_file_is_refused_without_output(tmp_path, capsys):
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"\x00\x01 this is not a video " * 50)
    for output in ("out.mp4", "out.vtx"):
        code, _, err = run(capsys, "texture", bad, "-o", tmp_path / output)
        assert code == 2
        assert str(bad) in one_line_error(err)
        assert not (tmp_path / output).exists()
    code, _, err = run(capsys, "texture", tmp_path / "missing.mp4", "-o", tmp_path / "x.mp4")
    assert code == 2 and "no such file" in one_line_error(err)


def test_bad_options_are_refused_before_reading(tmp_path, capsys, clip_folder):
    for argv, message in [(["--alpha", "1.5"], "--alpha"), (["--sigma", "0"], "--sigma"),
                          (["--seconds", "-1"], "--seconds"), (["--window", "0"], "--window")]:
        code, _, err = run(capsys, "texture", clip_folder, "-o", tmp_path / "o.mp4", *argv)
        assert code == 2 and message in one_line_error(err)
    code, _, err = run(capsys, "texture", clip_folder, "-o", tmp_path / "o.xyz")
    assert code == 2 and "unknown output format" in one_line_error(err)
    code, _, err = run(capsys, "texture", clip_folder, "-o", tmp_path / "no" / "o.mp4")
    assert code == 2 and "does not exist" in one_line_error(err)
