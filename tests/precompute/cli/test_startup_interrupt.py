"""Ctrl-C while vsprite is still importing (numpy, numba: a second on a cold start)
is one line and exit 130, never a KeyboardInterrupt traceback.

The signal is sent once numpy's extension module is mapped into the process, so
it lands in vsprite's own start-up imports rather than in Python's ``site`` set-up
(which no program can guard), and again a little later.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: The checkout these tests belong to comes first on the path, whatever the cwd.
ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[3])}
COMMANDS = {
    "build": ["build", "missing.sprites"],
    "synth": ["synth", "fishtank", "-o", "tank.mp4", "--frames", "2"],
    "render": ["render", "--frames", "2", "-o", "out.mp4"],
    "texture": ["texture", "missing.mp4", "-o", "out.mp4"],
    "animate": ["animate", "default", "missing.toml", "--report"],
}


def _numpy_loaded(pid) -> bool:
    try:
        return "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("delay", [0.0, 0.05, 0.15])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_ctrl_c_during_start_up_is_one_line(tmp_path, command, delay):
    proc = subprocess.Popen([sys.executable, "-m", "vsprite.precompute", *COMMANDS[command]],
                            cwd=tmp_path, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while not _numpy_loaded(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.001)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    # 130, or death by SIGINT itself (what a shell reports as 130): CPython ends
    # that way when the signal lands while the interpreter is already exiting.
    if proc.returncode in (130, -signal.SIGINT):
        assert len(lines) == 1 and "interrupted" in lines[0], err
    else:  # it got to its (one-line) error about the missing input first
        assert proc.returncode == 2 and len(lines) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
