"""The glfw window under a private Xvfb server: frames, read-back, real input, clean close."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
CHECK = Path(__file__).with_name("window_check.py")


def _env(display=None):
    env = dict(os.environ)
    env.pop("WAYLAND_DISPLAY", None)
    env.pop("DISPLAY", None)
    if display:
        env["DISPLAY"] = display
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def test_window_renders_frames_reads_input_and_closes_cleanly(xvfb_display):
    proc = subprocess.run([sys.executable, str(CHECK)], env=_env(xvfb_display),
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["gl_version"] >= 330
    assert out["frames_drawn"] == 5
    w, h = out["framebuffer_size"]
    assert out["image_shape"] == [h, w, 3]
    # The red sprite sits at the projected centre; the blue clear colour elsewhere.
    assert out["projected_centre"] == [w / 2, h / 2]
    assert out["pixel_centre"] == [255, 0, 0]
    assert out["pixel_edge"] == [0, 0, 255]
    # A resized window draws at its new size, all the way to the new corner.
    assert out["resize_seen"] and out["resized_to"] == [400, 300]
    assert out["resized_shape"] == [300, 400, 3]
    assert out["resized_centre"] == [255, 0, 0] and out["resized_corner"] == [0, 0, 255]
    # Closing: a close request stops the loop; the window is destroyed, and glfw can
    # start again for a second window.
    assert out["should_close"] and out["frames_after_close_request"] == 0
    assert out["closed"]
    assert out["second_window_pixel"] == [0, 255, 0]
    assert "Traceback" not in proc.stderr
    if out["xtest"] is not True:
        pytest.skip(f"input events not checked: libXtst unavailable ({out['xtest']})")
    # Input arrived through the X server: pointer motion, key press and release, button.
    assert out["pointer_event"]
    assert out["pointer"] == pytest.approx([100, 60], abs=1)
    assert out["key_down_seen"] and out["key_up_seen"]
    assert ["right", "press"] in out["keys"] and ["right", "release"] in out["keys"]
    assert ["w", "press"] in out["keys"]
    assert out["button_down_seen"]
    assert out["buttons"][0][:2] == ["left", "press"]
    assert out["buttons"][0][2] == pytest.approx([100, 60], abs=1)


def test_no_display_is_one_clear_error():
    code = ("from vsprite.app import Window, NoDisplayError, display_available\n"
            "assert not display_available()\n"
            "try:\n    Window()\nexcept NoDisplayError as e:\n    print('ERR', e)\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_env(None), capture_output=True,
                          text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ERR no display")
