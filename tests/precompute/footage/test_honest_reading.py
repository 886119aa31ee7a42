"""Honest input reading: a variable frame rate is resampled to a constant one and
said so; a file cut short says how many frames were read of how many declared.

The clips are made here with PyAV. Each frame carries its own number as eight
black/white blocks, so a test can tell which source frame the reader showed.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

from vsprite.errors import VspriteError
from vsprite.precompute.footage import add_footage_options, footage_from_args, open_footage

W, H = 64, 48
BLOCK = W // 8


def coded(number: int) -> np.ndarray:
    """A frame showing ``number`` (0-255) as eight 8-pixel-wide blocks, high bit first."""
    frame = np.full((H, W, 3), 40, np.uint8)
    for bit in range(8):
        if number >> (7 - bit) & 1:
            frame[8:40, bit * BLOCK + 1:(bit + 1) * BLOCK - 1] = 230
    return frame


def number_of(frame: np.ndarray) -> int:
    value = 0
    for bit in range(8):
        block = frame[12:36, bit * BLOCK + 2:(bit + 1) * BLOCK - 2]
        value = value << 1 | int(block.mean() > 135)
    return value


def write(path, pts, time_base=1000, codec="mpeg4", container_format=None, options=None):
    """Encode frame ``j`` (showing ``j % 256``) at presentation time ``pts[j] / time_base``."""
    import av

    pix = "yuvj420p" if codec == "mjpeg" else "yuv420p"
    out = av.open(str(path), "w", format=container_format, options=options or {})
    stream = out.add_stream(codec, rate=30)
    stream.width, stream.height, stream.pix_fmt = W, H, pix
    stream.time_base = stream.codec_context.time_base = Fraction(1, time_base)
    for j, p in enumerate(pts):
        frame = av.VideoFrame.from_ndarray(coded(j % 256), format="rgb24").reformat(format=pix)
        frame.pts, frame.time_base = int(p), Fraction(1, time_base)
        for packet in stream.encode(frame):
            out.mux(packet)
    for packet in stream.encode():
        out.mux(packet)
    out.close()
    return path


def cut(path, share, name=None):
    """A copy of the first ``share`` of ``path``'s bytes."""
    data = path.read_bytes()
    target = path.with_name(name or f"cut_{path.name}")
    target.write_bytes(data[:int(len(data) * share)])
    return target


def shown_at_ticks(pts_ms, fps):
    """The rule, written out exactly: tick k shows the last frame whose time, rounded to
    the tick grid (halves up, as ffmpeg -vsync cfr), is at most k."""
    pts = [Fraction(int(p) - int(pts_ms[0]), 1000) for p in pts_ms]
    last = Fraction(int(np.median(np.diff(pts_ms))), 1000)
    n = round((pts[-1] + last) * Fraction(fps))
    slots = [int(t * Fraction(fps) + Fraction(1, 2)) for t in pts]  # floor: times >= 0
    return [max(j for j, s in enumerate(slots) if s <= k) for k in range(n)]


# Durations drawn from 17/33/33/50 ms: a phone's variable rate around 30 fps.
def _irregular_ms(n=150, seed=3):
    rng = np.random.default_rng(seed)
    return np.concatenate([[0], np.cumsum(rng.choice([17, 33, 33, 50], n - 1))]).astype(int)


NOTE_VFR = re.compile(r"^(?P<file>\S+): variable frame rate \(frame durations (?P<lo>[\d.]+)-"
                      r"(?P<hi>[\d.]+) ms\); resampled to a constant (?P<fps>[\d.]+) fps, "
                      r"(?P<rep>\d+) frames repeated and (?P<drop>\d+) dropped$")
NOTE_CUT = re.compile(r"^(?P<file>\S+): the file ends early: (?P<read>\d+) of (?P<declared>\d+) "
                      r"declared frames read; the rest is missing \(a copy cut short\?\)$")


# --- variable frame rate ----------------------------------------------------------------


@pytest.mark.parametrize("suffix,codec", [(".mkv", "mpeg4"), (".mp4", "libx264")])
def test_variable_rate_is_resampled_to_the_frame_shown_at_each_tick(tmp_path, suffix, codec):
    pts = _irregular_ms()
    path = write(tmp_path / f"vfr{suffix}", pts, codec=codec)
    expected = shown_at_ticks(pts, 30)
    clip = open_footage(path)
    assert clip.fps == 30.0
    assert clip.frame_count == len(expected)
    got = list(clip)
    assert [i for i, _ in got] == list(range(len(expected)))
    assert [number_of(f) for _, f in got] == expected
    # Repeats are separate arrays: the caller may keep and change each.
    assert len({id(f) for _, f in got}) == len(got)
    (line,) = clip.notes
    m = NOTE_VFR.match(line)
    assert m, line
    assert m["file"] == str(path) and (m["lo"], m["hi"], m["fps"]) == ("17", "50", "30")
    assert int(m["rep"]) == len(expected) - len(set(expected)) > 0
    assert int(m["drop"]) == len(pts) - len(set(expected)) > 0


def test_variable_rate_ranges_and_samples_count_constant_ticks(tmp_path):
    pts = _irregular_ms()
    path = write(tmp_path / "vfr.mkv", pts)
    expected = shown_at_ticks(pts, 30)
    part = open_footage(path, start=40, end=70)
    assert part.frame_count == 30
    assert [(i, number_of(f)) for i, f in part] == [(k, expected[k]) for k in range(40, 70)]
    # --start in seconds is a tick of the constant rate: 2.0 s is tick 60.
    parser = argparse.ArgumentParser()
    add_footage_options(parser)
    args = parser.parse_args(["--start", "2.0", "--end", "2.5"])
    timed = footage_from_args(args, path)
    assert (timed.start, timed.end, timed.fps) == (60, 75, 30.0)
    assert [number_of(f) for _, f in timed] == expected[60:75]
    # sample() (extraction's first pass) numbers frames the same way.
    indices, stack = open_footage(path).sample(12)
    assert len(indices) == 12 and indices.max() < len(expected)
    assert [number_of(f) for f in stack] == [expected[i] for i in indices]


def test_regular_stalls_are_a_variable_rate(tmp_path):
    # Every tenth frame held 100 ms: the mean rate absorbs it, the durations do not.
    steps = [100 if j % 10 == 9 else 33 for j in range(119)]
    pts = np.concatenate([[0], np.cumsum(steps)])
    clip = open_footage(write(tmp_path / "stall.mkv", pts))
    expected = shown_at_ticks(pts, 30)
    assert clip.frame_count == len(expected) > len(pts)
    assert [number_of(f) for _, f in clip] == expected
    m = NOTE_VFR.match(clip.notes[0])
    assert m and int(m["rep"]) == len(expected) - len(set(expected)) >= 20
    assert int(m["drop"]) == len(pts) - len(set(expected))


def _constant_rate_cases():
    cases = {}
    for fps in (25, 30, 60, 120, 30000 / 1001):
        cases[f"{fps:.4g}fps-ms-rounded"] = ([round(j * 1000 / fps) for j in range(90)], 1000)
    cases["30fps-1/90000"] = ([round(j * 90000 / 30) for j in range(90)], 90000)
    for at in (1, 45, 88):  # one dropped frame, early, middle or late
        cases[f"one-dropped-at-{at}"] = ([round(j * 1000 / 30) for j in range(91) if j != at],
                                         1000)
    rng = np.random.default_rng(5)  # webcam-like timestamp jitter, +-5 ms
    cases["jitter-5ms"] = ([round(j * 1000 / 30 + rng.uniform(-5, 5)) for j in range(90)], 1000)
    return cases


@pytest.mark.parametrize("case", sorted(_constant_rate_cases()))
def test_constant_rate_files_give_no_note(tmp_path, capfd, case):
    # A false positive would print a note for every user's ordinary clip.
    pts, time_base = _constant_rate_cases()[case]
    suffix, codec, fmt = ((".ts", "libx264", "mpegts") if time_base == 90000
                          else (".mkv", "mpeg4", None))
    path = write(tmp_path / f"cfr{suffix}", pts, time_base=time_base, codec=codec,
                 container_format=fmt)
    clip = open_footage(path)
    got = [number_of(f) for _, f in clip]
    assert got == list(range(len(pts)))  # read in order, nothing repeated or dropped
    assert getattr(clip, "notes", ()) in ([], ())
    assert "variable frame rate" not in capfd.readouterr().err


@pytest.mark.parametrize("suffix", [".mp4", ".mkv", ".avi", ".webm", ".mov"])
def test_the_projects_own_videos_give_no_note(tmp_path, capfd, suffix):
    from vsprite.io import open_video_writer

    path = tmp_path / f"clip{suffix}"
    with open_video_writer(path, fps=30000 / 1001) as w:
        for j in range(60):
            w.write(coded(j))
    clip = open_footage(path)
    assert [number_of(f) for _, f in clip] == list(range(60))
    assert getattr(clip, "notes", ()) in ([], ())
    assert "vsprite:" not in capfd.readouterr().err


# --- files cut short --------------------------------------------------------------------


@pytest.mark.parametrize("name,codec,options", [
    ("clip.avi", "mpeg4", None),
    ("clip.avi", "mjpeg", None),
    ("clip.mp4", "libx264", {"movflags": "faststart"}),  # index first: frames declared
])
def test_a_file_cut_short_says_how_many_frames_were_read(tmp_path, name, codec, options):
    path = write(tmp_path / name, range(200), time_base=30, codec=codec, options=options)
    short = cut(path, 0.6)
    clip = open_footage(short)
    got = list(clip)
    # Every frame yielded is whole and in place; the count is the one announced.
    assert [number_of(f) for _, f in got] == [i for i, _ in got] == list(range(len(got)))
    assert clip.frame_count == len(got)
    assert 0.2 * 200 < len(got) < 0.7 * 200  # (an MP4's index takes bytes too)
    (line,) = clip.notes
    m = NOTE_CUT.match(line)
    assert m, line
    assert (m["file"], int(m["read"]), int(m["declared"])) == (str(short), len(got), 200)


def test_an_mp4_cut_before_its_index_is_refused_in_one_line(tmp_path):
    path = write(tmp_path / "clip.mp4", range(120), time_base=30, codec="libx264")
    with pytest.raises(VspriteError) as err:
        open_footage(cut(path, 0.6))
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{tmp_path / 'cut_clip.mp4'}: the file ends early: its index")
    assert "moov" in message


def test_an_avi_cut_before_its_frames_is_refused_with_the_counts(tmp_path):
    import av

    path = write(tmp_path / "clip.avi", range(100), time_base=30)
    with av.open(str(path)) as c:
        first = next(p for p in c.demux(video=0) if p.size)
    short = path.with_name("head.avi")
    short.write_bytes(path.read_bytes()[:first.pos + first.size // 2])
    with pytest.raises(VspriteError) as err:
        open_footage(short)
    assert str(err.value) == (f"{short}: the file ends early: 0 of 100 declared frames can be "
                              f"read, too few to use (a copy cut short?)")


def test_real_clip_cut_short(opencv_sample, tmp_path):
    vtest = opencv_sample("vtest.avi")
    full = open_footage(vtest)
    assert full.frame_count == 795 and getattr(full, "notes", ()) in ([], ())
    short = tmp_path / "vtest.avi"
    short.write_bytes(vtest.read_bytes()[:int(vtest.stat().st_size * 0.6)])
    clip = open_footage(short)
    decoded = []  # every frame's number, without converting any to RGB
    list(clip.frames(select=lambda i: decoded.append(i) and False))
    read = len(decoded)
    assert decoded == list(range(read))
    assert clip.frame_count == read and 0.5 * 795 < read < 0.7 * 795
    assert clip.notes == [f"{short}: the file ends early: {read} of 795 declared frames read; "
                          f"the rest is missing (a copy cut short?)"]
    # The frames that were read are the clip's own.
    same = dict(open_footage(vtest, start=read - 2, end=read))
    for i, rgb in open_footage(short, start=read - 2):
        np.testing.assert_array_equal(rgb, same[i])


# --- the command line -------------------------------------------------------------------


def vsprite(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "vsprite.precompute", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def tank_frames(tmp_path_factory):
    """Frames of a small synthetic fish tank (a creature extraction finds)."""
    import av

    from vsprite.assets.synth import write_fishtank

    path = tmp_path_factory.mktemp("tank") / "tank.avi"
    write_fishtank(path, frames=90, seed=4, size=(240, 180))
    with av.open(str(path)) as c:
        return path, [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]


def _notes(stderr, pattern):
    return [line for line in stderr.splitlines() if pattern.match(line.removeprefix("vsprite: "))]


def test_extract_notes_a_file_cut_short_once(tank_frames, tmp_path):
    path, _ = tank_frames
    short = cut(path, 0.7, name="short.avi")
    r = vsprite("extract", short, "-o", tmp_path / "s.sprites", "--tile", "48",
                "--start", "0.5")  # seconds: the rate is read first, the note said once
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    (line,) = _notes(r.stderr, NOTE_CUT)
    m = NOTE_CUT.match(line.removeprefix("vsprite: "))
    assert int(m["declared"]) == 90 and 40 < int(m["read"]) < 90


def test_extract_notes_a_variable_rate_once(tank_frames, tmp_path):
    import av

    _, frames = tank_frames
    path = tmp_path / "vfr.mkv"
    pts = _irregular_ms(len(frames), seed=8)
    with av.open(str(path), "w") as out:
        stream = out.add_stream("mpeg4", rate=30)
        stream.width, stream.height, stream.pix_fmt = 240, 180, "yuv420p"
        stream.time_base = stream.codec_context.time_base = Fraction(1, 1000)
        stream.codec_context.bit_rate = 4_000_000
        for rgb, p in zip(frames, pts):
            frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
            frame.pts, frame.time_base = int(p), Fraction(1, 1000)
            out.mux(stream.encode(frame))
        out.mux(stream.encode())
    r = vsprite("extract", path, "-o", tmp_path / "v.sprites", "--tile", "48", "--start", "0.2")
    assert r.returncode == 0, r.stderr
    (line,) = _notes(r.stderr, NOTE_VFR)
    assert f"{path}: variable frame rate" in line and "constant 30 fps" in line


def test_extract_refuses_an_mp4_without_its_index_in_one_line(tmp_path):
    from vsprite.io import open_video_writer

    path = tmp_path / "clip.mp4"
    with open_video_writer(path, fps=30) as w:
        for j in range(60):
            w.write(coded(j))
    short = cut(path, 0.6)
    r = vsprite("extract", short, "-o", tmp_path / "x.sprites")
    assert r.returncode != 0
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert re.match(r"vsprite extract: error: .*cut_clip\.mp4: the file ends early: its index",
                    lines[0])
