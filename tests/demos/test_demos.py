"""The demos run as a developer would run them: in a window (Xvfb), or say why not."""

import sys
from pathlib import Path

import pytest

DEMOS = Path(__file__).resolve().parents[2] / "demos"


@pytest.mark.parametrize("demo, extra", [
    ("mouse_fish.py", []),
    ("keyboard.py", []),
    ("flocking.py", ["--count", "120"]),
    ("two_species.py", []),
])
def test_demo_runs_in_a_window(run_in_display, demo, extra):
    proc = run_in_display([sys.executable, str(DEMOS / demo), "--frames", "20", *extra])
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip() == ""


@pytest.mark.parametrize("demo", ["mouse_fish.py", "keyboard.py", "flocking.py",
                                  "two_species.py"])
def test_demo_without_a_display_says_so_in_one_line(run_without_display, demo):
    proc = run_without_display([sys.executable, str(DEMOS / demo), "--frames", "5"])
    assert proc.returncode == 2  # a user error, as every vsprite command
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0]
    assert lines[0].startswith(f"{Path(demo).stem}: error: ")


def test_demo_with_a_bad_bundle_says_so_in_one_line(run_without_display, tmp_path):
    bad = tmp_path / "fish.vsb"
    bad.write_bytes(b"PK\x03\x04 truncated")
    proc = run_without_display([sys.executable, str(DEMOS / "keyboard.py"), "--bundle", str(bad)])
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "Traceback" not in proc.stderr
