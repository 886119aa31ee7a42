"""Atomic outputs on real files: folders swapped in whole, the user's folders never
deleted, stale temporaries of killed runs removed (only theirs), write failures one line."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from vsprite.errors import VspriteError
from vsprite.io import atomic_output, open_video_writer
from vsprite.io._atomic import MARKER, remove_stale_temporaries

from folder_testkit import snapshot, write_frames




def _dead_pid():
    """The id of a process that has just exited (and so runs no more)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_png_folder_carries_a_marker_listing_what_vsprite_wrote(tmp_path):
    write_frames(tmp_path / "frames", 3)
    marker = json.loads((tmp_path / "frames" / MARKER).read_text())
    assert marker["written_by"] == "vsprite" and marker["kind"] == "png-frames"
    assert sorted(marker["files"]) == [f"frame_{i:05d}.png" for i in range(3)]
    for name, record in marker["files"].items():  # each with its size and SHA-256
        data = (tmp_path / "frames" / name).read_bytes()
        assert record == {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def test_an_earlier_vsprite_folder_is_replaced_whole(tmp_path):
    out = tmp_path / "frames"
    write_frames(out, 5)
    write_frames(out, 2, value=100)
    assert sorted(p.name for p in out.glob("*.png")) == ["frame_00000.png", "frame_00001.png"]
    assert sorted(os.listdir(tmp_path)) == ["frames"]  # no temporaries, no old folder


@pytest.mark.parametrize("extra", ["notes.txt", "sub/inner.txt", "frame_00099.png"])
def test_a_folder_holding_anything_of_the_users_is_refused_and_kept(tmp_path, extra):
    out = tmp_path / "frames"
    write_frames(out, 2)
    (out / extra).parent.mkdir(exist_ok=True)
    (out / extra).write_text("mine")
    before = snapshot(out)
    with pytest.raises(VspriteError, match="did not write"):
        write_frames(out, 1)
    assert snapshot(out) == before
    assert (out / extra).read_text() == "mine"


def test_a_folder_without_a_marker_is_refused(tmp_path):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "frame_00000.png").write_bytes(b"the user's own picture")
    with pytest.raises(VspriteError, match="photos: the folder exists and holds files"):
        write_frames(out, 1)
    assert (out / "frame_00000.png").read_bytes() == b"the user's own picture"


def test_an_empty_folder_may_be_filled(tmp_path):
    (tmp_path / "frames").mkdir()
    write_frames(tmp_path / "frames", 2)
    assert len(list((tmp_path / "frames").glob("*.png"))) == 2


def test_an_error_while_writing_leaves_the_old_folder_untouched(tmp_path):
    out = tmp_path / "frames"
    write_frames(out, 4)
    before = snapshot(out)
    with pytest.raises(RuntimeError):
        with open_video_writer(out, fps=10) as writer:
            writer.write(np.zeros((16, 16, 3), np.uint8))
            raise RuntimeError("boom")
    assert snapshot(out) == before
    assert sorted(os.listdir(tmp_path)) == ["frames"]


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    out = tmp_path / "out.mp4"
    out.write_bytes(b"old output")
    dead = _dead_pid()
    stale_file = tmp_path / f".out.mp4.vsprite-{dead}-abcd1234.tmp.mp4"
    stale_file.write_bytes(b"x" * 100)
    stale_dir = tmp_path / f".out.mp4.vsprite-{dead}-efgh5678.tmp"
    stale_dir.mkdir()
    (stale_dir / "frame_00000.png").write_bytes(b"x")
    other = tmp_path / f".other.mp4.vsprite-{dead}-abcd1234.tmp.mp4"  # another output's
    other.write_bytes(b"x")
    user = tmp_path / ".out.mp4.backup"  # not a temporary name
    user.write_bytes(b"x")
    with atomic_output(out) as tmp:
        tmp.write_bytes(b"new output")
    assert out.read_bytes() == b"new output"
    assert not stale_file.exists() and not stale_dir.exists()
    assert other.exists() and user.exists()


def test_temporaries_of_running_processes_are_kept(tmp_path):
    out = tmp_path / "out.mp4"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        busy = tmp_path / f".out.mp4.vsprite-{sleeper.pid}-abcd1234.tmp.mp4"
        busy.write_bytes(b"being written by another run")
        assert remove_stale_temporaries(out) == []
        assert busy.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    assert remove_stale_temporaries(out) == [busy]


def test_an_old_folder_parked_mid_swap_is_put_back(tmp_path):
    # A run killed between the two renames of the fallback swap (filesystems without
    # renameat2): the old output is parked under a temporary name, the path is empty.
    out = tmp_path / "frames"
    write_frames(out, 3)
    before = snapshot(out)
    parked = tmp_path / f".frames.vsprite-{_dead_pid()}-abcd1234.old"
    os.rename(out, parked)
    remove_stale_temporaries(out)
    assert snapshot(out) == before and not parked.exists()


def test_a_filesystem_that_refuses_the_write_is_one_line(tmp_path):
    # /proc passes os.access() for root and still refuses to create anything.
    if not os.access("/proc", os.W_OK):
        pytest.skip("needs a /proc that access() calls writable (root)")
    with pytest.raises(VspriteError, match=r"^/proc/out\.mp4: cannot write output"):
        with atomic_output("/proc/out.mp4") as tmp:
            tmp.write_bytes(b"x")
    with pytest.raises(VspriteError, match="cannot write output"):
        write_frames("/proc/frames", 1)


def test_an_error_inside_the_temporary_is_one_line(tmp_path):
    out = tmp_path / "frames"
    with pytest.raises(VspriteError, match="frames: cannot write output"):
        with atomic_output(out, directory=True) as tmp:
            os.rmdir(tmp)  # the folder vanishes under the writer
            (tmp / "frame_00000.png").write_bytes(b"x")
    assert os.listdir(tmp_path) == []
