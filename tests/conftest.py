"""Shared fixtures: real sample footage (OpenCV's clips), a headless GL context, Xvfb."""

from __future__ import annotations

import os
import select
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_OPENCV_DATA = "usr/share/doc/opencv-doc/examples/data"
_CACHE = ROOT / ".cache" / "opencv-doc"


def _find_opencv_sample(name: str) -> Path | None:
    candidates = []
    if os.environ.get("VSPRITE_OPENCV_DATA"):
        candidates.append(Path(os.environ["VSPRITE_OPENCV_DATA"]) / name)
    candidates += [Path("/") / _OPENCV_DATA / name, _CACHE / _OPENCV_DATA / name]
    for path in candidates:
        if path.is_file():
            return path
    return None


def _fetch_opencv_doc() -> None:
    """Download Debian's opencv-doc and unpack it (no install) into .cache/."""
    if shutil.which("apt-get") is None or shutil.which("dpkg") is None:
        return
    _CACHE.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run(["apt-get", "download", "opencv-doc"], cwd=_CACHE.parent, check=True,
                       capture_output=True, timeout=300)
        for deb in _CACHE.parent.glob("opencv-doc_*.deb"):
            subprocess.run(["dpkg", "-x", str(deb), str(_CACHE)], check=True, timeout=300)
            deb.unlink()
    except (subprocess.SubprocessError, OSError):
        pass


@pytest.fixture(scope="session")
def opencv_sample():
    """Return a function ``name -> Path`` for OpenCV's sample clips (vtest.avi, tree.avi).

    The clips come from Debian's ``opencv-doc`` package; ``.ci/run`` fetches it, and
    this fixture fetches it too when it is missing. The clips are never committed.
    """

    def get(name: str) -> Path:
        path = _find_opencv_sample(name)
        if path is None:
            _fetch_opencv_doc()
            path = _find_opencv_sample(name)
        if path is None:
            pytest.skip(f"OpenCV sample {name} not available (Debian package opencv-doc)")
        return path

    return get


@pytest.fixture(scope="session")
def gl():
    """One headless EGL context for every test that draws.

    No skip when EGL is missing: CI installs Mesa, and a drawing test that
    quietly skipped would prove nothing.
    """
    from vsprite.render import create_headless_context

    ctx = create_headless_context()
    yield ctx
    ctx.release()


@pytest.fixture(scope="session")
def xvfb_display():
    """Start Xvfb on a free display number (it picks one: -displayfd) and yield ":N"."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        [xvfb, "-displayfd", str(write_fd), "-screen", "0", "640x480x24", "-nolisten", "tcp",
         "-noreset"],
        pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(write_fd)
    try:
        ready, _, _ = select.select([read_fd], [], [], 20.0)
        number = os.read(read_fd, 64).decode().strip() if ready else ""
        if not number:
            proc.kill()
            raise RuntimeError(f"Xvfb did not start: {proc.stderr.read().decode()[-500:]}")
        yield f":{number}"
    finally:
        os.close(read_fd)
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def run_in_display(xvfb_display):
    """Return ``run(args, **kw)``: run a command with DISPLAY set to the private Xvfb."""

    def run(args, timeout=120, **kwargs):
        env = dict(os.environ)
        env.pop("WAYLAND_DISPLAY", None)
        env["DISPLAY"] = xvfb_display
        return subprocess.run(args, env=env, capture_output=True, text=True, timeout=timeout,
                              **kwargs)

    return run


@pytest.fixture
def run_without_display():
    """Return ``run(args, **kw)``: run a command with no display at all."""

    def run(args, timeout=120, **kwargs):
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
        return subprocess.run(args, env=env, capture_output=True, text=True, timeout=timeout,
                              **kwargs)

    return run

