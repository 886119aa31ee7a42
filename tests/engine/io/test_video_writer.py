"""Frame writers: decodable files, exact frame counts, determinism, atomicity."""

import os

import av
import numpy as np
import pytest
from PIL import Image

from vsprite.errors import VspriteError
from vsprite.io import open_video_writer


def _frames(n, shape=(96, 128)):
    """A smooth picture (video codecs are lossy on noise) with a moving square."""
    y, x = np.mgrid[:shape[0], :shape[1]]
    base = np.stack([x * 255 // shape[1], y * 255 // shape[0], (x + y) % 256], -1)
    frames = []
    for i in range(n):
        f = base.astype(np.uint8)
        f[20:40, 3 * i % shape[1]:3 * i % shape[1] + 20] = (255, 255, 0)
        frames.append(f)
    return frames


def _busy():
    # Heavy numpy work between frames: x264 driven from this thread used to give a
    # different bitstream each run under exactly this pattern.
    a = np.random.default_rng(0).random((300, 300))
    for _ in range(3):
        a = np.tanh(a @ a.T / 300)


def test_mp4_is_decodable_and_byte_identical_between_runs(tmp_path):
    frames = _frames(30)
    outputs = []
    for k in range(3):
        path = tmp_path / f"v{k}.mp4"
        with open_video_writer(path, fps=30) as writer:
            for f in frames:
                _busy()
                writer.write(f)
        outputs.append(path.read_bytes())
    assert outputs[0] == outputs[1] == outputs[2]
    with av.open(str(tmp_path / "v0.mp4")) as c:
        decoded = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(decoded) == 30
    assert np.abs(decoded[10].astype(int) - frames[10]).mean() < 4


def test_odd_sizes_are_padded_for_video(tmp_path):
    with open_video_writer(tmp_path / "odd.mp4", fps=25) as writer:
        for f in _frames(5, shape=(51, 77)):
            writer.write(f)
    with av.open(str(tmp_path / "odd.mp4")) as c:
        stream = c.streams.video[0]
        assert (stream.width, stream.height) == (78, 52)


def test_gif_and_png_folder(tmp_path):
    frames = _frames(4)
    with open_video_writer(tmp_path / "a.gif", fps=10) as writer:
        for f in frames:
            writer.write(f)
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == 4
    with open_video_writer(tmp_path / "pngs", fps=10) as writer:
        for f in frames:
            writer.write(f)
    files = sorted((tmp_path / "pngs").glob("*.png"))
    assert [p.name for p in files] == [f"frame_{i:05d}.png" for i in range(4)]
    # Besides the frames, only the marker that makes the folder vsprite's own.
    assert {p.name for p in (tmp_path / "pngs").iterdir()} - {p.name for p in files} == {
        ".vsprite-output.json"}
    assert (np.asarray(Image.open(files[2])) == frames[2]).all()


@pytest.mark.parametrize("name", ["x.mp4", "x.gif", "folder"])
def test_a_failure_mid_way_leaves_nothing_behind(tmp_path, name):
    with pytest.raises(RuntimeError):
        with open_video_writer(tmp_path / name, fps=10) as writer:
            writer.write(_frames(1)[0])
            raise RuntimeError("interrupted")
    assert os.listdir(tmp_path) == []


def test_unknown_suffix_and_missing_folder_are_one_line_errors(tmp_path):
    with pytest.raises(VspriteError, match="unknown output format '.xyz'"):
        with open_video_writer(tmp_path / "x.xyz", fps=10):
            pass
    with pytest.raises(VspriteError, match="does not exist"):
        with open_video_writer(tmp_path / "nope" / "x.mp4", fps=10):
            pass
