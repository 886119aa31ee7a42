"""A folder given as output is replaced only if vsprite wrote it: `vsprite synth -o DIR`
and `vsprite render -o DIR` used to delete DIR whole, the user's files included."""

from __future__ import annotations

import re

import subprocess
import sys

import pytest

from vsprite.precompute.cli import main


def _users_folder(path):
    path.mkdir()
    (path / "holiday.jpg").write_bytes(b"the user's photo")
    (path / "notes").mkdir()
    (path / "notes" / "todo.txt").write_text("keep me")
    return path


def _assert_untouched(path):
    assert (path / "holiday.jpg").read_bytes() == b"the user's photo"
    assert (path / "notes" / "todo.txt").read_text() == "keep me"
    assert sorted(p.name for p in path.iterdir()) == ["holiday.jpg", "notes"]


def _one_error_line(err):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and re.match(r"vsprite [a-z ]+: error: ", lines[0]), err
    assert "did not write" in lines[0]
    return lines[0]


def test_synth_refuses_a_folder_of_the_users(tmp_path, capsys):
    folder = _users_folder(tmp_path / "mine")
    assert main(["synth", "fishtank", "-o", str(folder), "--frames", "3",
                 "--size", "64x64"]) != 0
    assert str(folder) in _one_error_line(capsys.readouterr().err)
    _assert_untouched(folder)
    assert not (tmp_path / "mine.truth.npz").exists()


def test_synth_replaces_its_own_earlier_folder(tmp_path, capsys):
    out = tmp_path / "frames"
    assert main(["synth", "fishtank", "-o", str(out), "--frames", "4", "--size", "64x64"]) == 0
    assert main(["synth", "fishtank", "-o", str(out), "--frames", "2", "--size", "64x64"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["frame_00000.png", "frame_00001.png"]


@pytest.mark.parametrize("command", ["render", "texture"])
def test_render_and_texture_refuse_a_folder_of_the_users(tmp_path, command):
    folder = _users_folder(tmp_path / "mine")
    if command == "render":
        argv = ["render", "--frames", "2", "--size", "64x48", "-o", str(folder)]
    else:
        clip = tmp_path / "clip.mp4"
        assert main(["synth", "periodic", "-o", str(clip), "--frames", "40"]) == 0
        argv = ["texture", str(clip), "-o", str(folder), "--seconds", "1"]
    result = subprocess.run([sys.executable, "-m", "vsprite.precompute", *argv], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    _one_error_line(result.stderr)
    _assert_untouched(folder)
