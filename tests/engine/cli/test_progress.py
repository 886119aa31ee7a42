"""Progress: ETAs that start after warm-up, lines when stderr is no terminal, -q."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import pytest

from vsprite.io import _progress
from vsprite.io import progress


class _Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


class _Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def clock(monkeypatch):
    fake = _Clock()
    monkeypatch.setattr(_progress.time, "monotonic", fake)
    return fake


@pytest.fixture(autouse=True)
def _loud():
    _progress.set_quiet(False)
    yield
    _progress.set_quiet(False)


def test_lines_when_not_a_terminal_with_an_eta_from_after_the_warm_up(clock, monkeypatch):
    """First item 100 s (numba compiling), then 1 s each: after 11 of 100 the ETA
    is about 89 s, not the 890 s that counting the first item would give."""
    monkeypatch.setenv("VSPRITE_PROGRESS_INTERVAL", "0")
    out = io.StringIO()
    bar = progress(total=100, desc="rendering", unit="frame", file=out)
    clock.now += 100
    bar.update(1)
    for _ in range(10):
        clock.now += 1
        bar.update(1)
    lines = out.getvalue().splitlines()
    assert lines[0] == "vsprite: rendering: 1/100 frames (1%), warming up"
    assert lines[-1] == ("vsprite: rendering: 11/100 frames (11%), 1 frames/s, "
                         "about 1:29 left")
    assert "\r" not in out.getvalue()  # lines, not a bar redrawn in place
    bar.close()
    assert out.getvalue().splitlines()[-1] == "vsprite: rendering: 11/100 frames in 1:50"


def test_lines_come_every_interval_only(clock, monkeypatch):
    monkeypatch.setenv("VSPRITE_PROGRESS_INTERVAL", "5")
    out = io.StringIO()
    for _ in progress(range(40), desc="reading", unit="frame", file=out):
        clock.now += 0.5  # 20 s in all: a line about every 5 s, and one at the end
    lines = out.getvalue().splitlines()
    assert 3 <= len(lines) <= 5, lines
    assert lines[-1] == "vsprite: reading: 40/40 frames in 0:20"


def test_bar_on_a_terminal_says_warming_up_then_measures_after_it(monkeypatch):
    out = _Terminal()
    bar = progress(total=100, desc="rendering", unit="frame", file=out, mininterval=0)
    now = [bar.start_t]
    bar._time = lambda: now[0]
    now[0] += 100
    bar.update(1)
    assert "warming up" in str(bar) and "?" not in str(bar)
    for _ in range(10):
        now[0] += 1
        bar.update(1)
    text = str(bar)
    # 89 frames left at 1 frame/s: 01:29; the first item's 100 s would say 14:49
    assert "<01:29" in text and "1.00frame/s" in text, text
    bar.close()


def test_quiet_hides_bars_lines_and_notes(capsys, monkeypatch):
    monkeypatch.setenv("VSPRITE_PROGRESS_INTERVAL", "0")
    _progress.set_quiet(True)
    out = _Terminal()
    for _ in progress(range(5), desc="x", file=out):
        pass
    _progress.note("a note")
    assert out.getvalue() == "" and capsys.readouterr().err == ""


def test_a_piped_command_prints_progress_lines_and_its_result_on_stdout(tmp_path):
    env = dict(os.environ, VSPRITE_PROGRESS_INTERVAL="0")
    cmd = [sys.executable, "-m", "vsprite.precompute", "synth", "fishtank", "--frames", "20",
           "--size", "64x64"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "wrote fishtank.mp4 and fishtank.truth.npz\n"
    lines = proc.stderr.splitlines()
    assert any(re.fullmatch(r"vsprite: rendering: \d+/20 frames \(\d+%\), .*", line)
               for line in lines), proc.stderr
    assert lines[-1].startswith("vsprite: rendering: 20/20 frames in ")
    quiet = subprocess.run([*cmd, "-q", "-o", "q.mp4"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr


def test_a_first_run_says_that_kernels_compile_on_a_terminal_once(monkeypatch, tmp_path):
    """A numba cache miss: one note on a terminal's stderr, however many kernels."""
    import numba

    monkeypatch.setitem(_progress._state, "compile_notice", False)
    monkeypatch.setitem(_progress._state, "compiling", False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    _progress.compile_notice()

    @numba.njit
    def add(a, b):
        return a + b

    @numba.njit
    def twice(a):
        return add(a, a)

    try:
        assert twice(2) == 4
    finally:
        from numba.core import event

        event.unregister("numba:compile", _progress._state.pop("listener"))
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "vsprite: compiling numba kernels for this CPU (first run only"), lines
    assert str(tmp_path) in lines[0]
