"""Benchmark: time from `vsprite render` / `vsprite play` to the first frame.

Each run is a fresh process, as a user starts it: ``vsprite render --frames 1``
(headless, EGL) and, when Xvfb is installed, ``vsprite play`` in a window on a
private Xvfb display. Two moments are timed: the "first picture", the first frame
the window shows (on a first run, `play` opens the window and draws the tank's
plate with a "compiling" line while the kernels compile on a thread), and the
"first frame", the first frame drawn after one simulation step, so every kernel
of the step has run (the creature moves from there on). The process prints the time of its first frame
(``VSPRITE_TIMING=1`` makes it print the wall-clock time of its first frame),
measured from the moment this script launches it, so the figure includes the interpreter, imports, numba, loading the bundle, GL setup and
the first frame, but not writing the output file.

"Cold" runs point ``NUMBA_CACHE_DIR`` at an empty folder, so every numba kernel
compiles; "warm" runs reuse a cache filled by a first run. The goals: at most 3 s
warm; a first picture within 8 s cold (issue 15).

    python bench/bench_cold_start.py [--repeat 3] [--bundle FILE.vsb]
"""

from __future__ import annotations

import argparse
import os
import select
import shutil
import statistics
import subprocess
import sys
import tempfile
import time


def _first_frame_seconds(cmd, env, cwd) -> tuple[float, float]:
    """(first picture, first frame after a step), seconds from launch."""
    launched = time.time()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    if "cannot open a window" in proc.stderr:
        # play fell back to a headless clip: that would time the wrong thing
        raise SystemExit(f"{' '.join(cmd)} opened no window on {env.get('DISPLAY')}:\n"
                         f"{proc.stderr[-2000:]}")
    times = {}
    for line in proc.stderr.splitlines():
        if line.startswith("vsprite-timing "):
            _, what, stamp = line.split()
            times.setdefault(what, float(stamp) - launched)
    if "first-frame" not in times:
        raise SystemExit(f"no timing line from {' '.join(cmd)}:\n{proc.stderr[-2000:]}")
    return min(times.values()), times["first-frame"]


def _start_xvfb():
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        return None, None
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen([xvfb, "-displayfd", str(write_fd), "-screen", "0", "1280x720x24",
                             "-nolisten", "tcp"], pass_fds=(write_fd,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_fd)
    ready, _, _ = select.select([read_fd], [], [], 20.0)
    number = os.read(read_fd, 64).decode().strip() if ready else ""
    os.close(read_fd)
    if not number:
        proc.kill()
        return None, None
    return proc, f":{number}"


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--bundle", default=None, help="bundle to play (default: the fish)")
    parser.add_argument("--display", default=None,
                        help="an X display already running (default: start a private Xvfb)")
    args = parser.parse_args()

    vsprite = [sys.executable, "-m", "vsprite.precompute"]
    bundle = [args.bundle] if args.bundle else []
    xvfb, display = (None, args.display) if args.display else _start_xvfb()
    commands = {"render": [*vsprite, "render", *bundle, "--frames", "1", "-o", "first_frame"]}
    if display:
        # The window's first frames come before the first simulation step (dt = 0):
        # the timing line marks the first frame drawn after a step.
        commands["play"] = [*vsprite, "play", *bundle, "--frames", "30"]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            base = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
            base["VSPRITE_TIMING"] = "1"
            print(f"{'command':8} {'numba cache':12} {'first picture (s)':>18} "
                  f"{'first frame (s)':>16}   median of {args.repeat}")
            for name, cmd in commands.items():
                env = dict(base)
                if name == "play":
                    env["DISPLAY"] = display
                cold = []
                for i in range(args.repeat):
                    env["NUMBA_CACHE_DIR"] = os.path.join(tmp, f"cold-{name}-{i}")
                    cold.append(_first_frame_seconds(cmd, env, tmp))
                env["NUMBA_CACHE_DIR"] = os.path.join(tmp, f"warm-{name}")
                _first_frame_seconds(cmd, env, tmp)  # fills the cache
                warm = [_first_frame_seconds(cmd, env, tmp) for _ in range(args.repeat)]
                for label, values in (("cold", cold), ("warm", warm)):
                    pictures = [v[0] for v in values]
                    frames = [v[1] for v in values]
                    print(f"{name:8} {label:12} {statistics.median(pictures):18.2f} "
                          f"{statistics.median(frames):16.2f}   (runs: "
                          f"{', '.join(f'{p:.2f}/{f:.2f}' for p, f in values)})")
            print("goals: warm first frame <= 3 s; cold first picture of play <= 8 s")
    finally:
        if xvfb is not None:
            xvfb.terminate()


if __name__ == "__main__":
    main()
