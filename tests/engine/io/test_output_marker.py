"""The output marker proves what it owns: each file vsprite wrote is recorded with its
size and SHA-256, and replacing a folder removes only files that still match.

A folder with a forged ``.vsprite-output.json`` listing a user's file used to make
``vsprite render -o FOLDER`` delete that file. Now a forged or old marker, a file
edited since vsprite wrote it, or anything unlisted keeps the folder whole, and the
command refuses in one line: before any work, and again at the swap.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from vsprite.errors import VspriteError
from vsprite.io import atomic_output, check_output_path, open_video_writer
from vsprite.io import _atomic
from vsprite.io._atomic import MARKER, remove_stale_temporaries

from folder_testkit import snapshot, write_frames

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]




def _record(data: bytes) -> dict:
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _marker(folder, files, **extra):
    (folder / MARKER).write_text(json.dumps({"written_by": "vsprite", "marker": 2,
                                             "kind": "png-frames", "files": files, **extra}))


def _users_folder(tmp_path, name="mine"):
    folder = tmp_path / name
    folder.mkdir()
    (folder / "holiday.jpg").write_bytes(b"the user's photo")
    return folder


def _render(out, timeout=120):
    return subprocess.run([*VSPRITE, "render", "--frames", "2", "--size", "64x48", "-o",
                           str(out)], capture_output=True, text=True, timeout=timeout)


def _one_line(result) -> str:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("vsprite render: error: "), result.stderr
    return lines[0]


# ----------------------------------------------------------------- forged markers

def test_a_forged_marker_of_the_old_kind_no_longer_deletes_a_users_file(tmp_path):
    # The attack as found: a names-only marker listing the user's file.
    folder = _users_folder(tmp_path)
    (folder / MARKER).write_text(json.dumps({"written_by": "vsprite", "kind": "png-frames",
                                             "files": ["holiday.jpg"]}))
    before = snapshot(folder)
    line = _one_line(_render(folder))
    assert f"{folder}: the folder's {MARKER} records no sizes or hashes" in line
    assert "delete the folder yourself or choose another name" in line
    assert snapshot(folder) == before
    assert sorted(os.listdir(tmp_path)) == ["mine"]  # no temporaries left either


def test_a_forged_marker_with_a_made_up_hash_is_refused_and_the_file_kept(tmp_path):
    folder = _users_folder(tmp_path)
    _marker(folder, {"holiday.jpg": {"size": len(b"the user's photo"), "sha256": "0" * 64}})
    before = snapshot(folder)
    line = _one_line(_render(folder))
    assert f"{folder}: 'holiday.jpg' is not the file vsprite wrote" in line
    assert snapshot(folder) == before
    with pytest.raises(VspriteError, match="is not the file vsprite wrote"):
        check_output_path(folder, directory=True)


@pytest.mark.parametrize("files", [
    {"../outside.txt": _record(b"x")}, {"sub/inner.txt": _record(b"x")},
    {"holiday.jpg": {"size": -1, "sha256": "0" * 64}},
    {"holiday.jpg": {"size": 16}}, ["holiday.jpg"], "holiday.jpg"])
def test_a_marker_that_is_not_valid_is_refused(tmp_path, files):
    folder = _users_folder(tmp_path)
    (tmp_path / "outside.txt").write_bytes(b"x")
    _marker(folder, files)
    before = snapshot(tmp_path)
    with pytest.raises(VspriteError, match=r"mine: the folder's \.vsprite-output\.json (is "
                                           r"not a valid|records no sizes)"):
        write_frames(folder, 1)
    assert snapshot(tmp_path) == before


def test_a_listed_link_to_a_users_file_is_refused_even_with_the_right_hash(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_bytes(b"keep me")
    folder = tmp_path / "frames"
    folder.mkdir()
    os.symlink(target, folder / "frame_00000.png")
    _marker(folder, {"frame_00000.png": _record(b"keep me")})
    with pytest.raises(VspriteError, match="'frame_00000.png' is not the file vsprite wrote "
                                           r"\(it is now a link or special file\)"):
        write_frames(folder, 1)
    assert target.read_bytes() == b"keep me" and os.path.islink(folder / "frame_00000.png")


def test_a_marker_that_is_a_fifo_is_refused_without_blocking(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    os.mkfifo(folder / MARKER)
    done = threading.Event()

    def unblock():  # a regression fails instead of hanging the suite
        if not done.wait(10):
            try:
                os.close(os.open(folder / MARKER, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass

    threading.Thread(target=unblock, daemon=True).start()
    start = time.monotonic()
    try:
        with pytest.raises(VspriteError, match="holds files vsprite did not write"):
            check_output_path(folder, directory=True)
    finally:
        done.set()
    assert time.monotonic() - start < 5, "blocked on the FIFO until it was opened"


# ----------------------------------------------------------------- edited files

@pytest.mark.parametrize("edit", ["same size", "longer", "shorter"])
def test_a_file_edited_after_vsprite_wrote_it_is_refused_and_kept(tmp_path, edit):
    out = tmp_path / "frames"
    write_frames(out, 3)
    frame = out / "frame_00001.png"
    data = frame.read_bytes()
    frame.write_bytes({"same size": data[:-1] + bytes([data[-1] ^ 1]),
                       "longer": data + b"the user's notes",
                       "shorter": data[:10]}[edit])
    before = snapshot(out)
    with pytest.raises(VspriteError, match=r"frames: 'frame_00001\.png' is not the file "
                                           r"vsprite wrote \(its size or contents changed"):
        write_frames(out, 2, value=100)
    assert snapshot(out) == before
    assert sorted(os.listdir(tmp_path)) == ["frames"]
    line = _one_line(_render(out))
    assert "'frame_00001.png' is not the file vsprite wrote" in line
    assert snapshot(out) == before


def test_an_edit_during_the_work_is_caught_at_the_swap(tmp_path):
    out = tmp_path / "frames"
    write_frames(out, 3)
    with pytest.raises(VspriteError, match="'frame_00002.png' is not the file vsprite wrote"):
        with open_video_writer(out, fps=10) as writer:
            writer.write(np.zeros((16, 16, 3), np.uint8))
            (out / "frame_00002.png").write_bytes(b"painted over by the user")
    assert (out / "frame_00002.png").read_bytes() == b"painted over by the user"
    assert len(list(out.glob("*.png"))) == 3
    assert sorted(os.listdir(tmp_path)) == ["frames"]  # the new output is discarded whole


def test_a_file_added_during_the_work_is_caught_at_the_swap(tmp_path):
    out = tmp_path / "frames"
    write_frames(out, 2)
    with pytest.raises(VspriteError, match=r"holds files vsprite did not write \(such as "
                                           r"'notes\.txt'\)"):
        with atomic_output(out, directory=True) as tmp:
            (tmp / "frame_00000.png").write_bytes(b"new")
            (out / "notes.txt").write_text("mine")
    assert (out / "notes.txt").read_text() == "mine"
    assert sorted(os.listdir(tmp_path)) == ["frames"]


def test_a_file_changed_between_the_check_and_the_removal_is_kept_aside(tmp_path, monkeypatch,
                                                                         capsys):
    # The narrowest window: after the swap-time check, before the old folder's files
    # are removed. Each is removed only if it is still the very file checked.
    out = tmp_path / "frames"
    write_frames(out, 3)
    swap = _atomic._swap_in_folder

    def swap_then_edit(tmp, path):
        old = swap(tmp, path)
        (old / "frame_00001.png").write_bytes(b"changed at the last moment")
        return old

    monkeypatch.setattr(_atomic, "_swap_in_folder", swap_then_edit)
    write_frames(out, 1, value=50)
    assert sorted(p.name for p in out.glob("*.png")) == ["frame_00000.png"]
    kept = tmp_path / "frames.kept"
    assert sorted(os.listdir(kept)) == [MARKER, "frame_00001.png"]
    assert (kept / "frame_00001.png").read_bytes() == b"changed at the last moment"
    assert sorted(os.listdir(tmp_path)) == ["frames", "frames.kept"]
    assert "frames.kept" in capsys.readouterr().err


# ----------------------------------------------------------------- genuine outputs

def test_a_genuine_earlier_output_is_replaced(tmp_path):
    out = tmp_path / "frames"
    write_frames(out, 5)
    write_frames(out, 2, value=100)
    assert sorted(p.name for p in out.glob("*.png")) == ["frame_00000.png", "frame_00001.png"]
    assert sorted(os.listdir(tmp_path)) == ["frames"]
    marker = json.loads((out / MARKER).read_text())
    assert marker["marker"] == 2 and sorted(marker["files"]) == [
        "frame_00000.png", "frame_00001.png"]


def test_a_genuine_earlier_render_is_replaced_by_render(tmp_path):
    out = tmp_path / "frames"
    first = _render(out)
    assert first.returncode == 0, first.stderr
    (out / "frame_00001.png").unlink()  # a frame the user deleted is no obstacle
    again = _render(out)
    assert again.returncode == 0, again.stderr
    assert sorted(os.listdir(out)) == [MARKER, "frame_00000.png", "frame_00001.png"]
    assert sorted(os.listdir(tmp_path)) == ["frames"]


def test_a_stale_swapped_out_folder_loses_only_what_its_marker_proves(tmp_path):
    # A run killed after the swap, before the old folder was removed, leaves it under a
    # temporary's name. The next run removes vsprite's files from it, nothing else.
    out = tmp_path / "frames"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    write_frames(tmp_path / "a", 2)
    parked = tmp_path / f".frames.vsprite-{dead.pid}-abcd1234.tmp"
    os.rename(tmp_path / "a", parked)
    write_frames(tmp_path / "b", 1)  # a second killed run's, with a user's file put in
    (tmp_path / "b" / "notes.txt").write_text("mine")
    stale_user = tmp_path / f".frames.vsprite-{dead.pid}-efgh5678.tmp"
    os.rename(tmp_path / "b", stale_user)
    assert remove_stale_temporaries(out) == [parked]
    assert not parked.exists() and not stale_user.exists()
    kept = tmp_path / "frames.kept"
    assert sorted(os.listdir(kept)) == [MARKER, "notes.txt"]
    assert (kept / "notes.txt").read_text() == "mine"
