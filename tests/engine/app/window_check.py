"""Run by test_window.py in a subprocess with DISPLAY set to a private Xvfb.

Opens a window, renders frames with the billboard renderer, reads them back, sends
real X input events through the XTEST extension, closes, and prints one JSON line.
"""

import ctypes
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "render"))
from render_testkit import RED, box_tile, bundle_from_tiles  # noqa: E402

from vsprite.app import Window  # noqa: E402
from vsprite.render import Camera, Renderer  # noqa: E402


class XTest:
    """Fake keyboard and pointer input at the X server (libXtst), as a user would."""

    def __init__(self):
        self.x11 = ctypes.cdll.LoadLibrary("libX11.so.6")
        self.xtst = ctypes.cdll.LoadLibrary("libXtst.so.6")
        self.x11.XOpenDisplay.restype = ctypes.c_void_p
        self.x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        self.x11.XKeysymToKeycode.restype = ctypes.c_ubyte
        self.x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        self.x11.XFlush.argtypes = [ctypes.c_void_p]
        self.x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        self.xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int,
                                                ctypes.c_ulong]
        self.xtst.XTestFakeMotionEvent.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                                                   ctypes.c_int, ctypes.c_ulong]
        self.xtst.XTestFakeButtonEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int,
                                                   ctypes.c_ulong]
        self.dpy = self.x11.XOpenDisplay(None)
        if not self.dpy:
            raise RuntimeError("XOpenDisplay failed")

    def key(self, keysym: int, down: bool):
        code = self.x11.XKeysymToKeycode(self.dpy, keysym)
        self.xtst.XTestFakeKeyEvent(self.dpy, code, int(down), 0)
        self.x11.XFlush(self.dpy)

    def move(self, x: int, y: int):
        self.xtst.XTestFakeMotionEvent(self.dpy, -1, x, y, 0)
        self.x11.XFlush(self.dpy)

    def button(self, number: int, down: bool):
        self.xtst.XTestFakeButtonEvent(self.dpy, number, int(down), 0)
        self.x11.XFlush(self.dpy)

    def close(self):
        self.x11.XCloseDisplay(self.dpy)


def pump(window, until, seconds=3.0):
    """Poll events until ``until()`` holds (X delivers asynchronously)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        window.poll()
        if until():
            return True
        time.sleep(0.01)
    return False


def main():
    import glfw

    out = {}
    tile = box_tile(32, RED, (4, 4, 28, 28))
    bundle = bundle_from_tiles(tile[None])
    with Window(size=(320, 240), title="vsprite test", vsync=False) as window:
        out["renderer"] = window.ctx.info["GL_RENDERER"]
        out["gl_version"] = window.ctx.version_code
        out["framebuffer_size"] = list(window.framebuffer_size)
        fw, fh = window.framebuffer_size
        renderer = Renderer(window.ctx, bundle, size=None, clear_color=(0, 0, 1))
        cam = Camera(position=(0, 0, 100), target=(0, 0, 0), size=(fw, fh))
        frames = []

        def frame(dt):
            renderer.render(cam, np.array([[0, 0, 0]], np.float32), np.array([0]),
                            target=window.framebuffer, size=(fw, fh), text="fps")
            if len(frames) == 3:
                frames.append(window.read_pixels())
            else:
                frames.append(None)

        out["frames_drawn"] = window.run(frame, max_frames=5)
        img = frames[3]
        out["pixel_centre"] = img[fh // 2, fw // 2].tolist()
        out["pixel_edge"] = img[fh - 5, fw - 5].tolist()
        out["image_shape"] = list(img.shape)
        out["projected_centre"] = cam.project([0, 0, 0]).tolist()

        # Real input through the X server.
        keys, buttons, moves = [], [], []
        window.on_key(lambda k, a, m: keys.append((k, a)))
        window.on_mouse_button(lambda b, a, pos: buttons.append((b, a, list(pos))))
        window.on_pointer(lambda x, y: moves.append((x, y)))
        wx, wy = glfw.get_window_pos(window.handle)
        try:
            x = XTest()
        except (OSError, RuntimeError) as exc:  # libXtst missing: input is not checked
            out["xtest"] = str(exc)
            x = None
        if x is not None:
            out["xtest"] = True
            try:
                x.move(wx + 100, wy + 60)
                out["pointer_event"] = pump(window, lambda: bool(moves))
                out["pointer"] = list(window.pointer)
                x.key(0xFF53, True)  # XK_Right
                out["key_down_seen"] = pump(window, lambda: "right" in window.pressed_keys)
                x.key(0xFF53, False)
                out["key_up_seen"] = pump(window, lambda: "right" not in window.pressed_keys)
                x.key(ord("w"), True)
                x.key(ord("w"), False)
                pump(window, lambda: ("w", "release") in keys)
                x.button(1, True)
                out["button_down_seen"] = pump(window, lambda: "left" in window.mouse_buttons)
                x.button(1, False)
                pump(window, lambda: "left" not in window.mouse_buttons)
            finally:
                x.close()
        out["keys"] = keys
        out["buttons"] = buttons

        # Resizing: the framebuffer-size callback fires and frames follow the new size.
        sizes = []
        window.on_resize(lambda w, h: sizes.append((w, h)))
        glfw.set_window_size(window.handle, 400, 300)
        out["resize_seen"] = pump(window, lambda: bool(sizes))
        out["resized_to"] = list(window.framebuffer_size)
        fw, fh = window.framebuffer_size
        cam.size = (fw, fh)
        renderer.render(cam, np.array([[0, 0, 0]], np.float32), np.array([0]),
                        target=window.framebuffer, size=(fw, fh))
        img = window.read_pixels()
        out["resized_shape"] = list(img.shape)
        out["resized_centre"] = img[fh // 2, fw // 2].tolist()
        out["resized_corner"] = img[fh - 3, fw - 3].tolist()
        window.swap()

        window.request_close()
        out["should_close"] = window.should_close
        out["frames_after_close_request"] = window.run(frame, max_frames=5)
        renderer.release()
    out["closed"] = not window.is_open
    window.close()  # idempotent
    # A clean close lets a second window open and close again in the same process.
    with Window(size=(64, 48), visible=False) as second:
        second.ctx.clear(0, 1, 0)
        out["second_window_pixel"] = second.read_pixels()[24, 32].tolist()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
