"""Reading footage: videos, image folders, GIFs; ranges, streaming, bad input."""

from __future__ import annotations

import argparse
import tracemalloc

import numpy as np
import pytest
from PIL import Image

from vsprite.errors import VspriteError
from vsprite.precompute.footage import add_footage_options, footage_from_args, open_footage


def _frames(n=12, size=(64, 48)):
    w, h = size
    out = []
    for t in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[..., 0] = 20 * t % 256
        f[8:24, 4 + 3 * t:20 + 3 * t] = (255, 255, 255)
        out.append(f)
    return out


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    from vsprite.io import open_video_writer

    path = tmp_path_factory.mktemp("footage") / "clip.mp4"
    with open_video_writer(path, fps=25) as w:
        for f in _frames(40):
            w.write(f)
    return path


def test_video_properties_and_frames(video):
    clip = open_footage(video)
    assert clip.fps == 25
    assert clip.size == (64, 48)
    assert clip.frame_count == 40
    got = list(clip)
    assert [i for i, _ in got] == list(range(40))
    assert all(f.shape == (48, 64, 3) and f.dtype == np.uint8 for _, f in got)
    # Decoded pixels are close to what was encoded (the white square moves).
    ref = _frames(40)
    assert np.abs(got[10][1].astype(int) - ref[10]).mean() < 8


def test_video_range(video):
    clip = open_footage(video, start=5, end=9)
    assert clip.frame_count == 4
    assert [i for i, _ in clip] == [5, 6, 7, 8]
    full = dict(open_footage(video))
    for i, f in clip:
        np.testing.assert_array_equal(f, full[i])


def test_select_skips_conversion_but_keeps_numbers(video):
    clip = open_footage(video)
    assert [i for i, _ in clip.frames(select=lambda i: i % 10 == 3)] == [3, 13, 23, 33]


def test_prefetch_gives_the_same_frames(video):
    clip = open_footage(video)
    plain = list(clip.frames())
    threaded = list(clip.frames(prefetch=3))
    assert [i for i, _ in plain] == [i for i, _ in threaded]
    for (_, a), (_, b) in zip(plain, threaded):
        np.testing.assert_array_equal(a, b)
    # Leaving early stops the decoding thread.
    it = clip.frames(prefetch=2)
    next(it)
    it.close()


def test_dropping_a_prefetching_iterator_stops_its_thread(video):
    import gc
    import threading
    import time

    def decoders():
        return [t for t in threading.enumerate() if t.name == "footage-decoder"]

    before = len(decoders())
    it = open_footage(video).frames(prefetch=2)
    next(it)
    assert len(decoders()) == before + 1
    del it
    gc.collect()
    deadline = time.monotonic() + 3.0
    while len(decoders()) > before and time.monotonic() < deadline:
        time.sleep(0.02)
    assert len(decoders()) == before


@pytest.mark.parametrize("kind", ["video", "images", "gif"])
def test_sample_spreads_frames_over_the_range(video, tmp_path, kind):
    if kind == "video":
        clip = open_footage(video, start=3)
    elif kind == "images":
        for t, f in enumerate(_frames(20)):
            Image.fromarray(f).save(tmp_path / f"f{t}.png")
        clip = open_footage(tmp_path, start=3)
    else:
        frames = [Image.fromarray(f) for f in _frames(20)]
        frames[0].save(tmp_path / "a.gif", save_all=True, append_images=frames[1:],
                       duration=40)
        clip = open_footage(tmp_path / "a.gif", start=3)
    indices, stack = clip.sample(6)
    total = clip.frame_count
    assert stack.shape == (len(indices), 48, 64, 3) and stack.dtype == np.uint8
    assert 3 <= len(indices) <= 6
    assert np.all(np.diff(indices) > 0) and indices[0] >= 3 and indices[-1] < 3 + total
    assert indices[-1] - indices[0] >= total // 2  # spread, not bunched at the start
    every = dict(clip)
    for i, f in zip(indices, stack):
        np.testing.assert_array_equal(f, every[int(i)])


def test_streaming_memory_does_not_grow(tmp_path):
    from vsprite.io import open_video_writer

    path = tmp_path / "long.mp4"
    frames = _frames(12, size=(320, 240))
    with open_video_writer(path, fps=30) as w:
        for t in range(300):
            w.write(frames[t % 12])
    clip = open_footage(path)
    tracemalloc.start()
    n = 0
    for _, f in clip.frames(prefetch=4):
        n += 1
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert n == 300
    assert peak < 20 * 320 * 240 * 3  # a handful of frames, not 300


def test_image_folder_in_natural_order(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    ref = _frames(12)
    for t, f in enumerate(ref):
        Image.fromarray(f).save(folder / f"img_{t}.png")  # img_10 sorts after img_9
    (folder / "notes.txt").write_text("not an image")
    clip = open_footage(folder, fps=12)
    assert clip.fps == 12 and clip.frame_count == 12 and clip.size == (64, 48)
    for i, f in clip:
        np.testing.assert_array_equal(f, ref[i])
    assert [i for i, _ in open_footage(folder, start=10)] == [10, 11]


def test_image_folder_with_a_different_size(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for t, f in enumerate(_frames(3)):
        Image.fromarray(f).save(folder / f"{t:03d}.png")
    Image.new("RGB", (10, 10)).save(folder / "003.png")
    clip = open_footage(folder)
    with pytest.raises(VspriteError, match="003.png is 10x10, but the clip is 64x48"):
        list(clip)


def test_animated_gif(tmp_path):
    path = tmp_path / "anim.gif"
    colours = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0)]
    images = [Image.new("RGB", (32, 24), c) for c in colours]
    images[0].save(path, save_all=True, append_images=images[1:], duration=100, loop=0)
    clip = open_footage(path)
    assert clip.frame_count == 4 and clip.size == (32, 24)
    assert clip.fps == pytest.approx(10.0)
    got = [f[5, 5].tolist() for _, f in clip]
    assert got == [list(c) for c in colours]


@pytest.mark.parametrize("suffix, codec", [(".avi", "mpeg4"), (".mkv", "libx264")])
def test_zero_frame_video(tmp_path, suffix, codec):
    import av

    path = tmp_path / f"empty{suffix}"
    c = av.open(str(path), "w")
    s = c.add_stream(codec, rate=30)
    s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
    c.start_encoding()
    c.close()
    with pytest.raises(VspriteError, match=f"empty{suffix}: video has no frames"):
        open_footage(path)


@pytest.mark.parametrize("content, message", [
    (b"hello, this is text\n" * 20, "not a video file"),
    (b"", "not a video file \\(empty file\\)"),
])
def test_not_a_video(tmp_path, content, message):
    path = tmp_path / "clip.mp4"
    path.write_bytes(content)
    with pytest.raises(VspriteError, match=f"clip.mp4: {message}"):
        open_footage(path)


def test_bad_paths_and_ranges(tmp_path, video):
    with pytest.raises(VspriteError, match="missing.mp4: no such file"):
        open_footage(tmp_path / "missing.mp4")
    empty = tmp_path / "nothing"
    empty.mkdir()
    with pytest.raises(VspriteError, match="folder holds no images"):
        open_footage(empty)
    Image.new("RGB", (8, 8)).save(tmp_path / "one.png")
    with pytest.raises(VspriteError, match="single image is not footage"):
        open_footage(tmp_path / "one.png")
    with pytest.raises(VspriteError, match="no frames in the range --start 100"):
        open_footage(video, start=100)
    with pytest.raises(VspriteError, match="empty frame range"):
        open_footage(video, start=5, end=5)


def test_shared_command_line_options(video):
    parser = argparse.ArgumentParser()
    parser.add_argument("input")
    add_footage_options(parser)
    # --start as a frame number, --end in seconds (0.48 s at 12.5 fps = frame 6)
    args = parser.parse_args([str(video), "--start", "#2", "--end", "0.48", "--fps", "12.5"])
    clip = footage_from_args(args, args.input)
    assert clip.fps == 12.5 and [i for i, _ in clip] == [2, 3, 4, 5]
    with pytest.raises(SystemExit):
        parser.parse_args([str(video), "--start", "-1"])
