"""Only regular files are read as files: FIFOs, devices, sockets and folders given as
inputs are refused in one line before they are opened, and no read goes past the size
a file had when it was opened.

``vsprite inspect FIFO`` and ``inspect /dev/zero`` used to hang for over 60 s, and
``vsprite render /dev/zero`` read until the memory killer stopped it at 21 GB. Every
command runs here as a subprocess with a timeout, so a hang fails the test instead of
hanging the suite; the FIFOs, devices and sockets are real.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from vsprite.errors import VspriteError
from vsprite.io import check_input_file, open_input, read_input

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs (POSIX)")

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]
#: Seconds a refused command may take: a hang is a failure, not a stuck suite.
TIMEOUT = 30
KINDS = {"fifo": "a FIFO", "zero": "a character device", "urandom": "a character device",
         "socket": "a socket"}


@pytest.fixture
def short_dir():
    """A folder with a short path (a unix socket's path is limited to ~107 bytes)."""
    folder = tempfile.mkdtemp(prefix="vs-", dir="/tmp" if os.path.isdir("/tmp") else None)
    yield Path(folder)
    shutil.rmtree(folder, ignore_errors=True)


def _special(kind: str, folder: Path, name: str) -> Path:
    """A real special file of ``kind`` named ``name`` (devices are the system's own)."""
    if kind == "zero":
        return Path("/dev/zero")
    if kind == "urandom":
        return Path("/dev/urandom")
    path = folder / name
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.bind(os.fspath(path))  # the socket file stays after close
    elif kind == "dir":
        path.mkdir()
    else:
        raise ValueError(kind)
    return path


def _refusal(path, kind: str, expected: str) -> str:
    if kind == "dir":
        return f"{path}: is a folder, not a file; give {expected}"
    return f"{path}: not a regular file ({KINDS[kind]}); give {expected}"


def _vsprite(*argv, cwd=None):
    """Run a command; a hang past TIMEOUT seconds fails the test."""
    start = time.monotonic()
    try:
        result = subprocess.run([*VSPRITE, *map(str, argv)], capture_output=True, text=True,
                                timeout=TIMEOUT, cwd=cwd, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"vsprite {' '.join(map(str, argv))} still ran after {TIMEOUT} s (hangs)")
    return result, time.monotonic() - start


def _one_line_refusal(result, command: str, message: str) -> None:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [f"vsprite {command}: error: {message}"], result.stderr


# ----------------------------------------------------------------- the helper

@pytest.mark.parametrize("kind", ["fifo", "zero", "socket", "dir"])
def test_check_input_file_refuses_each_kind_in_one_line_without_opening(kind, short_dir):
    path = _special(kind, short_dir, "in.vsb")
    with pytest.raises(VspriteError) as info:
        check_input_file(path, "a .vsb bundle file")
    assert str(info.value) == _refusal(path, kind, "a .vsb bundle file")


def test_check_input_file_accepts_regular_files_and_folders_where_asked(tmp_path):
    (tmp_path / "a.bin").write_bytes(b"abc")
    assert check_input_file(tmp_path / "a.bin").st_size == 3
    assert check_input_file(tmp_path, folders=True)
    with pytest.raises(VspriteError, match=r"missing\.vsb: no such scene file$"):
        check_input_file(tmp_path / "missing.vsb", missing="no such scene file")


def _unblock_after(fifo: Path, seconds: float) -> threading.Timer:
    """If a reader blocks on ``fifo``, open its other end after ``seconds``, so that a
    regression fails the test instead of hanging it."""
    def writer():
        try:
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:  # no reader waiting: nothing blocked
            pass

    timer = threading.Timer(seconds, writer)
    timer.daemon = True
    timer.start()
    return timer


def test_open_input_on_a_fifo_is_refused_at_once(tmp_path):
    fifo = _special("fifo", tmp_path, "in.vsb")
    timer = _unblock_after(fifo, 10)
    start = time.monotonic()
    try:
        with pytest.raises(VspriteError, match=r"not a regular file \(a FIFO\)"):
            open_input(fifo, "a .vsb bundle file")
    finally:
        timer.cancel()
    assert time.monotonic() - start < 5


def test_a_fifo_swapped_in_after_the_check_is_refused_without_blocking(tmp_path, monkeypatch):
    # The race: the path is a regular file when checked and a FIFO when opened.
    import vsprite.io._inputs as inputs

    fifo = _special("fifo", tmp_path, "in.vsb")
    monkeypatch.setattr(inputs, "check_input_file", lambda *a, **k: None)
    timer = _unblock_after(fifo, 10)
    start = time.monotonic()
    try:
        with pytest.raises(VspriteError, match=r"in\.vsb: not a regular file \(a FIFO\)"):
            inputs.open_input(fifo, "a .vsb bundle file")
    finally:
        timer.cancel()
    assert time.monotonic() - start < 5


def test_reads_end_at_the_size_the_file_had_when_opened(tmp_path):
    path = tmp_path / "growing.bin"
    path.write_bytes(b"x" * 100)
    with open_input(path) as f:
        with open(path, "ab") as more:  # the file grows while it is read
            more.write(b"y" * 1000)
        assert f.seek(0, os.SEEK_END) == 100
        f.seek(0)
        assert f.read() == b"x" * 100
        f.seek(50)
        assert f.read(1000) == b"x" * 50
        assert f.read() == b""
    assert read_input(path) == b"x" * 100 + b"y" * 1000  # opened afresh: its size now


def test_read_input_refuses_a_file_over_its_limit_before_reading(tmp_path):
    path = tmp_path / "big.toml"
    path.write_bytes(b"a = 1\n" * 100)
    with pytest.raises(VspriteError, match=r"big\.toml: 600 bytes is more than the 100 bytes"):
        read_input(path, "a scene file", limit=100)


def test_every_loader_refuses_each_special_file_in_one_line(short_dir):
    """The library's loaders (not only the command line), in one subprocess with a
    timeout: bundles, sprite files, textures, any vsprite file, scenes, footage."""
    cases = {}
    for kind in ("fifo", "zero", "urandom", "socket", "dir"):
        for loader, suffix in (("load_bundle", ".vsb"), ("load_sprites", ".sprites"),
                               ("load_texture", ".vtx"), ("read_meta", ".vsb"),
                               ("load_scene", ".toml"), ("open_footage", ".mp4")):
            folder = short_dir / f"{kind}-{loader}"
            folder.mkdir()
            cases[f"{kind} {loader}"] = (loader, os.fspath(_special(kind, folder,
                                                                    "in" + suffix)))
    script = """if True:
        import json, sys
        from vsprite.bundle import load_bundle, read_meta
        from vsprite.precompute.extract import load_sprites
        from vsprite.texture import load_texture
        from vsprite.precompute.animate import load_scene
        from vsprite.precompute.footage import open_footage
        from vsprite.errors import VspriteError
        out = {}
        for key, (loader, path) in json.loads(sys.argv[1]).items():
            try:
                globals()[loader](path)
                out[key] = "loaded"
            except VspriteError as exc:
                out[key] = str(exc)
        print(json.dumps(out))
    """
    try:
        result = subprocess.run([sys.executable, "-c", script, json.dumps(cases)],
                                capture_output=True, text=True, timeout=TIMEOUT * 2)
    except subprocess.TimeoutExpired:
        pytest.fail("a loader hangs on a special file")
    assert result.returncode == 0, result.stderr
    messages = json.loads(result.stdout)
    expected = {"load_bundle": "a .vsb bundle file", "load_sprites": "a .sprites file",
                "load_texture": "a .vtx video texture file",
                "read_meta": "a vsprite file (.vsb, .sprites or .vtx)",
                "load_scene": "a scene file (.toml)"}
    for key, (loader, path) in cases.items():
        kind = key.split()[0]
        if loader == "open_footage" and kind == "dir":
            # Footage may be a folder of frames: this one is empty.
            assert messages[key].startswith(f"{path}: folder holds no images"), messages[key]
            continue
        want = expected.get(loader, "a video file, a GIF or a folder of images")
        assert messages[key] == _refusal(path, kind, want), key


# ----------------------------------------------------------------- every command

@pytest.mark.parametrize("kind", ["fifo", "zero", "urandom", "socket", "dir"])
def test_inspect_refuses_a_special_file_at_once(kind, short_dir):
    path = _special(kind, short_dir, "in.vsb")
    result, seconds = _vsprite("inspect", path)
    _one_line_refusal(result, "inspect", _refusal(path, kind,
                                                  "a vsprite file (.vsb, .sprites or .vtx)"))


@pytest.mark.parametrize("kind", ["fifo", "zero", "dir"])
def test_render_refuses_a_special_bundle_before_reading(kind, tmp_path):
    path = _special(kind, tmp_path, "in.vsb")
    result, _ = _vsprite("render", path, "--frames", 2, "--size", "64x48",
                         "-o", tmp_path / "out.mp4")
    _one_line_refusal(result, "render", _refusal(path, kind, "a .vsb bundle file"))
    assert not (tmp_path / "out.mp4").exists()


@pytest.mark.parametrize("kind", ["fifo", "zero"])
def test_build_refuses_a_special_sprites_file(kind, tmp_path):
    path = _special(kind, tmp_path, "in.sprites")
    result, _ = _vsprite("build", path, "-o", tmp_path / "out.vsb")
    _one_line_refusal(result, "build", _refusal(path, kind, "a .sprites file"))


@pytest.mark.parametrize("command, kind, name", [
    ("texture", "fifo", "in.mp4"), ("texture", "zero", ""), ("texture", "fifo", "in.gif"),
    ("extract", "urandom", ""), ("make", "fifo", "in.mp4")])
def test_footage_commands_refuse_a_special_video(command, kind, name, tmp_path):
    path = _special(kind, tmp_path, name)
    out = tmp_path / {"texture": "out.vtx", "extract": "out.sprites", "make": "out.vsb"}[command]
    result, _ = _vsprite(command, path, "-o", out)
    _one_line_refusal(result, command, _refusal(path, kind, "a video file, a GIF or a folder "
                                                            "of images"))
    assert not out.exists()


@pytest.mark.parametrize("kind", ["fifo", "zero", "dir"])
def test_animate_refuses_a_special_scene_file(kind, tmp_path):
    path = _special(kind, tmp_path, "scene.toml")
    result, _ = _vsprite("animate", "default", path, "-o", tmp_path / "out.mp4")
    _one_line_refusal(result, "animate", _refusal(path, kind, "a scene file (.toml)"))


_SCENE = """
[output]
duration = 0.5
{background}
[search]
beam_width = 5
iterations = 0
[[sprites]]
id = "fish"
start = [0, 0]
{constraint}
"""


@pytest.mark.parametrize("where", ["background", "mask"])
def test_animate_refuses_a_fifo_the_scene_names_as_an_image(where, tmp_path):
    _special("fifo", tmp_path, "picture.png")
    text = _SCENE.format(
        background='background = "picture.png"' if where == "background" else "",
        constraint='[[constraints]]\ntype = "area"\nmask = "picture.png"'
        if where == "mask" else "")
    (tmp_path / "scene.toml").write_text(text)
    result, _ = _vsprite("animate", "default", "scene.toml", "-o", "out.mp4", cwd=tmp_path)
    assert result.returncode != 0 and "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    key = "output.background" if where == "background" else "constraints[0].mask"
    assert re.fullmatch(rf"vsprite animate: error: scene\.toml:\d+: {re.escape(key)}: "
                        rf"picture\.png: not a regular file \(a FIFO\); give an image file",
                        lines[0]), lines[0]


def test_render_refuses_a_fifo_as_its_foreground_mask(tmp_path):
    path = _special("fifo", tmp_path, "mask.png")
    result, _ = _vsprite("render", "--foreground", path, "--frames", 2, "--size", "64x48",
                         "-o", tmp_path / "out.mp4")
    _one_line_refusal(result, "render", _refusal(path, "fifo", "a mask image file (PNG)"))


def test_extract_refuses_a_fifo_as_its_background_image(tmp_path):
    clip = tmp_path / "clip.mp4"
    made = subprocess.run([*VSPRITE, "synth", "fishtank", "-o", str(clip), "--frames", "6",
                           "--size", "64x64"], capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr
    path = _special("fifo", tmp_path, "plate.png")
    result, _ = _vsprite("extract", clip, "--background", path, "-o", tmp_path / "x.sprites")
    _one_line_refusal(result, "extract", _refusal(path, "fifo", "a background image file"))
