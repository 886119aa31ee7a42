"""`vsprite play` on a first run: the window is open and drawn while the kernels compile."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
CHECK = Path(__file__).with_name("startup_check.py")


def _run(display, mode):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["DISPLAY"] = display
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, str(CHECK), mode], env=env, capture_output=True,
                          text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_plate_is_drawn_while_the_build_runs_on_a_thread(xvfb_display):
    out = _run(xvfb_display, "ok")
    assert out["made"] == "player" and out["build_thread"] == "vsprite-startup"
    # the window shows the plate after a second, and again each second (its counter)
    assert out["pictures"] >= 2, out
    assert out["shape"] == [180, 320, 3]
    # the picture is the tank's plate (the readout covers little of it), not black
    # or a clear colour
    assert np.abs(np.subtract(out["mean_rgb"], out["plate_rgb"])).max() < 25, out


def test_an_error_of_the_build_reaches_the_caller(xvfb_display):
    out = _run(xvfb_display, "error")
    assert out["made"] == "error: bad.png: cannot read the foreground mask"


def test_closing_the_window_while_starting_returns_at_once(xvfb_display):
    out = _run(xvfb_display, "close")
    assert out["made"] is None and out["pictures"] == 3
    assert out["seconds"] < 20  # did not wait for the 30 s build
