"""``-o -``: standard output, the same way for every command.

Videos (``render``, ``texture``, ``animate``) stream a fragmented MP4 that a pipe
can carry (``vsprite render -o - | ffplay -``); files (``extract``, ``build``,
``make``, ``texture --save-graph``) are copied to standard output once complete.
Every other output option refuses ``-`` in one line. No command creates a file
or folder named ``-``, the result line goes to stderr when stdout carries the
output, a terminal on stdout is refused before any work, and the temporary copy
of a file output is gone afterwards.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import av
import pytest

from vsprite.precompute.cli import main

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))))


def vsprite(*args, cwd, stdout=subprocess.PIPE, tmpdir=None, timeout=600):
    env = dict(os.environ)
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    return subprocess.run([*VSPRITE, *map(str, args), "-q"], cwd=cwd, stdout=stdout,
                          stderr=subprocess.PIPE, env=env, timeout=timeout)


def decoded_frames(data: bytes) -> int:
    with av.open(io.BytesIO(data), format="mp4") as container:
        return sum(1 for _ in container.decode(video=0))


def one_error_line(stderr: str, *needles) -> str:
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    lines = [line for line in stderr.splitlines()
             if line.strip() and not line.startswith("vsprite: warning: ")]
    assert len(lines) == 1, stderr
    assert re.match(r"vsprite [a-z ]+: error: ", lines[0]), lines[0]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def private_tmp(tmp_path):
    """$TMPDIR for the command: where a file output's temporary copy goes."""
    folder = tmp_path / "tmpdir"
    folder.mkdir()
    return folder


def no_dash(folder) -> None:
    assert not os.path.lexists(os.path.join(folder, "-"))


# ----------------------------------------------------------------- videos stream

def test_render_streams_a_fragmented_mp4(tmp_path):
    result = vsprite("render", "--frames", "12", "--size", "96x64", "-o", "-", cwd=tmp_path)
    err = result.stderr.decode()
    assert result.returncode == 0, err
    assert decoded_frames(result.stdout) == 12
    assert b"moof" in result.stdout[:4096]  # fragments: playable while it arrives
    assert "wrote standard output (12 frames, 96x64)" in err  # the result line: stderr
    assert os.listdir(tmp_path) == []


def test_render_to_a_pipe_is_what_a_player_reads(tmp_path):
    """``render -o - | reader``: a reader that decodes the stream as it comes."""
    reader = (f"import av, sys; c = av.open(sys.stdin.buffer, format='mp4'); "
              f"print(sum(1 for _ in c.decode(video=0)))")
    shell = (f"{' '.join(VSPRITE)} render --frames 9 --size 96x64 -o - -q | "
             f"{sys.executable} -c \"{reader}\"")
    result = subprocess.run(["bash", "-o", "pipefail", "-c", shell], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "9"
    no_dash(tmp_path)


def test_render_refuses_a_terminal_before_any_work(tmp_path):
    primary, secondary = os.openpty()
    try:
        result = vsprite("render", "--frames", "2", "--size", "96x64", "-o", "-",
                         cwd=tmp_path, stdout=secondary)
    finally:
        os.close(secondary)
        os.close(primary)
    assert result.returncode == 2
    one_error_line(result.stderr.decode(), "-o -", "terminal", "give a file name")
    assert os.listdir(tmp_path) == []


def test_a_stream_into_a_closed_pipe_is_one_line(tmp_path):
    read, write = os.pipe()
    os.close(read)
    try:
        result = vsprite("render", "--frames", "30", "--size", "96x64", "-o", "-",
                         cwd=tmp_path, stdout=write)
    finally:
        os.close(write)
    assert result.returncode == 2
    one_error_line(result.stderr.decode(), "standard output", "Broken pipe")
    assert os.listdir(tmp_path) == []


def test_a_stream_into_a_full_device_is_one_line(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "wb") as full:
        result = vsprite("render", "--frames", "30", "--size", "96x64", "-o", "-",
                         cwd=tmp_path, stdout=full)
    assert result.returncode == 2
    one_error_line(result.stderr.decode(), "standard output", "No space left on device")


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stdout")
    result = vsprite("synth", "pendulum", "--frames", "48", "--size", "64x64", "-o",
                     "pendulum.mp4", cwd=folder)
    assert result.returncode == 0, result.stderr.decode()
    return folder / "pendulum.mp4"


def test_texture_streams_a_video(pendulum, tmp_path):
    result = vsprite("texture", pendulum, "--seconds", "1", "-o", "-", cwd=tmp_path)
    err = result.stderr.decode()
    assert result.returncode == 0, err
    assert decoded_frames(result.stdout) == 24
    assert "standard output: 24 frames" in err
    assert os.listdir(tmp_path) == []


def test_animate_streams_a_video_and_reports_on_stderr(tmp_path):
    scene = os.path.join(ROOT, "demos", "scenes", "follow_curve.toml")
    result = vsprite("animate", "default", scene, "--iterations", "0", "--size", "96x64",
                     "--fps", "10", "--report", "-o", "-", cwd=tmp_path)
    err = result.stderr.decode()
    assert result.returncode == 0, err
    assert decoded_frames(result.stdout) > 0
    assert "cost" in err and "plan:" in err  # --report: stderr, as stdout is the video
    assert os.listdir(tmp_path) == []


# ----------------------------------------------------------------- files are copied

# sprites_file and small_tank: tests/engine/cli/conftest.py


def _written_file(result, tmp_path, name):
    err = result.stderr.decode()
    assert result.returncode == 0, err
    path = tmp_path / name
    path.write_bytes(result.stdout)
    return path, err


def test_build_copies_the_bundle_to_stdout(sprites_file, tmp_path, private_tmp):
    from vsprite.bundle import load_bundle

    work = tmp_path / "work"
    work.mkdir()
    result = vsprite("build", sprites_file, "-o", "-", cwd=work, tmpdir=private_tmp)
    path, err = _written_file(result, tmp_path, "piped.vsb")
    assert load_bundle(path).n_sprites == 400  # the sprites_file of conftest.py
    assert err.startswith("standard output: 400 sprites")  # the result line, on stderr
    assert os.listdir(work) == [] and os.listdir(private_tmp) == []


def test_extract_copies_the_sprites_to_stdout(small_tank, tmp_path, private_tmp):
    from vsprite.precompute.extract import load_sprites

    work = tmp_path / "work"
    work.mkdir()
    result = vsprite("extract", small_tank, "--tile", "48", "--end", "#40", "-o", "-",
                     cwd=work, tmpdir=private_tmp)
    path, err = _written_file(result, tmp_path, "piped.sprites")
    assert len(load_sprites(path).meta) > 0
    assert "wrote standard output" in err
    assert os.listdir(work) == [] and os.listdir(private_tmp) == []


def test_make_copies_the_bundle_to_stdout(small_tank, tmp_path, private_tmp):
    from vsprite.bundle import load_bundle

    work = tmp_path / "work"
    work.mkdir()
    result = vsprite("make", small_tank, "--tile", "48", "--end", "#40", "-o", "-",
                     cwd=work, tmpdir=private_tmp)
    path, err = _written_file(result, tmp_path, "piped.vsb")
    assert load_bundle(path).n_sprites > 0
    assert "standard output: " in err and " sprites (" in err
    assert os.listdir(work) == [] and os.listdir(private_tmp) == []


def test_texture_copies_the_graph_to_stdout(pendulum, tmp_path, private_tmp):
    from vsprite.texture import load_texture

    work = tmp_path / "work"
    work.mkdir()
    result = vsprite("texture", pendulum, "--save-graph", "-o", "-", cwd=work,
                     tmpdir=private_tmp)
    path, err = _written_file(result, tmp_path, "piped.vtx")
    assert load_texture(path) is not None
    assert "standard output: video texture" in err
    assert os.listdir(work) == [] and os.listdir(private_tmp) == []


def test_a_bundle_on_a_terminal_is_refused_before_any_work(sprites_file, tmp_path):
    primary, secondary = os.openpty()
    try:
        result = vsprite("build", sprites_file, "-o", "-", cwd=tmp_path, stdout=secondary,
                         timeout=60)
    finally:
        os.close(secondary)
        os.close(primary)
    assert result.returncode == 2
    one_error_line(result.stderr.decode(), "-o -", "terminal")
    assert os.listdir(tmp_path) == []


def test_a_bundle_into_a_closed_pipe_is_one_line(sprites_file, tmp_path, private_tmp):
    work = tmp_path / "work"
    work.mkdir()
    read, write = os.pipe()
    os.close(read)
    try:
        result = vsprite("build", sprites_file, "-o", "-", cwd=work, stdout=write,
                         tmpdir=private_tmp)
    finally:
        os.close(write)
    assert result.returncode == 2
    one_error_line(result.stderr.decode(), "standard output", "Broken pipe")
    assert os.listdir(work) == [] and os.listdir(private_tmp) == []


# ----------------------------------------------------------------- the others refuse

REFUSED = [
    (["synth", "fishtank", "-o", "-"], "-o -"),
    (["inspect", "default", "--sheet", "-"], "--sheet -"),
    (["inspect", "default", "--plots", "-"], "--plots -"),
    (["make", "clip.mp4", "--keep-sprites", "-"], "--keep-sprites -"),
    (["animate", "default", "scene.toml", "--plan", "-"], "--plan -"),
    (["play", "--fallback-output", "-"], "--fallback-output -"),
]


@pytest.mark.parametrize("argv, option", REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_other_outputs_refuse_stdout_in_one_line(argv, option, tmp_path, monkeypatch,
                                                  capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    one_error_line(capsys.readouterr().err, option,
                   "writing to standard output is not supported for", "give a ")
    assert os.listdir(tmp_path) == []


def test_dash_is_a_video_stream_and_dot_slash_dash_a_folder():
    from vsprite.io import output_kind

    assert output_kind("-") == "video"
    assert output_kind("./-") == "png"  # a folder named '-', for whoever wants one
