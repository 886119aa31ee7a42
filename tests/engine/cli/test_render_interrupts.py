"""`vsprite render` killed (SIGKILL) or interrupted (Ctrl-C) at several moments.

The old output survives whole, or the new one is complete; never a mixture. The
temporaries a killed run leaves are removed by the next run, and after Ctrl-C the
closing line says truthfully whether the output was written.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from vsprite.io._atomic import _write_marker

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]
#: Enough files that deleting the old folder takes a noticeable time: the moment
#: between "the old output starts to go" and "the new one is in place".
OLD_FILES = 5_000


def _render(out, frames, **kwargs):
    return subprocess.Popen([*VSPRITE, "render", "default", "--count", "1", "--size", "64x48",
                             "--frames", str(frames), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _earlier_output(folder, n=OLD_FILES):
    """An earlier vsprite PNG-folder output (marker included), made quickly."""
    folder.mkdir()
    names = [f"frame_{i:05d}.png" for i in range(n)]
    for name in names:
        (folder / name).write_bytes(b"old")
    _write_marker(folder, "png-frames")  # each file's size and SHA-256, as vsprite writes
    return set(os.listdir(folder))


def _temporaries(parent, name):
    return [p for p in parent.iterdir() if p.name.startswith(f".{name}.")]


def _wait_for(proc, condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        if proc.poll() is not None:
            pytest.fail(f"vsprite exited before the moment came: {proc.communicate()[1]}")
        time.sleep(0.002)
    proc.kill()
    pytest.fail("the moment never came")


def _moment(name, tmp_path, out, old_names):
    """The condition for killing at moment ``name``."""
    def temp_appears():
        return bool(_temporaries(tmp_path, out.name))

    def frames_written():
        return any(p.is_dir() and len(os.listdir(p)) >= 50
                   for p in _temporaries(tmp_path, out.name))

    def output_changes():  # the old folder starts to go, or the new one is in
        try:
            return len(os.listdir(out)) != len(old_names)
        except FileNotFoundError:
            return True

    return {"temp appears": temp_appears, "frames written": frames_written,
            "output changes": output_changes}[name]


def _old_or_complete_new(out, old_names, frames):
    names = set(os.listdir(out))
    if names == old_names:
        assert all((out / n).read_bytes() == b"old" for n in names if n.endswith(".png"))
        return "old"
    marker = json.loads((out / ".vsprite-output.json").read_text())
    assert names == set(marker["files"]) | {".vsprite-output.json"}, "a mixture of old and new"
    assert len(marker["files"]) == frames
    return "new"


@pytest.mark.parametrize("moment", ["temp appears", "frames written", "output changes"])
def test_sigkill_keeps_the_old_folder_or_the_complete_new_one(tmp_path, moment):
    out = tmp_path / "frames"
    old_names = _earlier_output(out)
    frames = 400 if moment == "frames written" else 5
    proc = _render(out, frames)
    _wait_for(proc, _moment(moment, tmp_path, out, old_names))
    proc.kill()
    proc.wait()
    state = _old_or_complete_new(out, old_names, frames)
    if moment != "output changes":
        assert state == "old"
    # The next run cleans up what the killed one left, and writes its own output.
    again = _render(out, 3)
    _, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert _temporaries(tmp_path, out.name) == []
    assert len(list(out.glob("*.png"))) == 3


@pytest.mark.parametrize("moment", ["temp appears", "output changes"])
def test_ctrl_c_keeps_the_old_folder_and_says_what_happened(tmp_path, moment):
    out = tmp_path / "frames"
    old_names = _earlier_output(out)
    proc = _render(out, 5)
    _wait_for(proc, _moment(moment, tmp_path, out, old_names))
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err
    state = _old_or_complete_new(out, old_names, 5)
    if proc.returncode == 0:  # it had finished when the signal came
        assert state == "new"
        return
    assert proc.returncode == 130 and len(lines) == 1, err
    if state == "old":
        assert "no output was written" in lines[0]
    else:
        assert f"wrote {out}" in lines[0]
    if moment == "temp appears":
        assert state == "old"
    # Ctrl-C cleans up after itself; at most the half-deleted old folder of a run
    # interrupted while removing it is left, and the next run removes that.
    again = _render(out, 2)
    assert again.communicate(timeout=120)[0] is not None and again.returncode == 0
    assert _temporaries(tmp_path, out.name) == []


def test_sigkill_during_an_mp4_leaves_the_old_file_and_the_next_run_cleans_up(tmp_path):
    out = tmp_path / "clip.mp4"
    out.write_bytes(b"the previous clip")
    proc = _render(out, 2000)
    _wait_for(proc, lambda: any(p.stat().st_size > 0 for p in _temporaries(tmp_path, out.name)))
    proc.kill()
    proc.wait()
    assert out.read_bytes() == b"the previous clip"
    assert _temporaries(tmp_path, out.name)  # what SIGKILL leaves ...
    again = _render(out, 3)
    _, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    assert _temporaries(tmp_path, out.name) == []  # ... the next run removes
    assert out.stat().st_size > 1000
