"""Run under Xvfb by test_startup.py: the window draws while a slow build runs."""

import json
import sys
import threading
import time

import numpy as np

import vsprite
from vsprite.app._startup import build_while_drawing

mode = sys.argv[1]
bundle = vsprite.load_bundle()
pictures, threads = [], []


def build():
    threads.append(threading.current_thread().name)
    # A first run: the kernels compile here. The "ok" build lasts until the window
    # has drawn twice (at most 60 s), so that a loaded machine cannot race the check.
    if mode == "ok":
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and len(pictures) < 2:
            time.sleep(0.05)
    else:
        time.sleep(30.0 if mode == "close" else 3.5)
    if mode == "error":
        raise vsprite.VspriteError("bad.png: cannot read the foreground mask")
    return "player"


def picture(window):
    pictures.append(window.read_pixels())
    if mode == "close" and len(pictures) == 3:
        window.request_close()


with vsprite.Window(size=(320, 180)) as window:
    started = time.monotonic()
    try:
        made = build_while_drawing(window, bundle, build, on_picture=picture)
    except vsprite.VspriteError as exc:
        made = f"error: {exc}"
    seconds = time.monotonic() - started
plate = bundle.background.reshape(-1, 3).mean(axis=0)
first = pictures[0] if pictures else np.zeros((1, 1, 3), np.uint8)
print(json.dumps({
    "made": made, "seconds": seconds, "pictures": len(pictures),
    "build_thread": threads[0], "shape": list(first.shape),
    "mean_rgb": first.reshape(-1, 3).mean(axis=0).tolist(), "plate_rgb": plate.tolist(),
}))
