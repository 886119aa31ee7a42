"""A glfw window with an OpenGL 3.3 core context, input state and a frame loop."""

from __future__ import annotations

import os
import sys
import time
from typing import Callable

import numpy as np

from ..errors import VspriteError


class NoDisplayError(VspriteError):
    """No window can be opened here (no display server, or no GL driver for it)."""


def display_available() -> bool:
    """Whether a display server is advertised (``DISPLAY`` or ``WAYLAND_DISPLAY`` on Linux).

    A cheap check that opens nothing; :class:`Window` still raises
    :class:`NoDisplayError` if the display cannot be used.
    """
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _key_names() -> dict[int, str]:
    import glfw

    names = {}
    for attr in dir(glfw):
        if attr.startswith("KEY_") and attr not in ("KEY_UNKNOWN", "KEY_LAST"):
            names.setdefault(int(getattr(glfw, attr)), attr[4:].lower())
    return names


_BUTTON_NAMES = {0: "left", 1: "right", 2: "middle"}
_ACTIONS = {0: "release", 1: "press", 2: "repeat"}

# glfw keeps one process-wide state; count our windows to know when to terminate it.
_open_windows = 0
_last_glfw_error = [""]


def _on_glfw_error(code, description):
    text = description.decode(errors="replace") if isinstance(description, bytes) else description
    _last_glfw_error[0] = f"{text} (glfw error {code:#x})"


class Window:
    """A window to draw into, with keyboard and mouse state.

    Parameters
    ----------
    size : (int, int)
        Window size in screen coordinates.
    title : str
    vsync : bool
        Wait for the display's refresh on :meth:`swap` (swap interval 1).
    visible : bool
        Show the window (hidden windows still render).
    resizable : bool

    Attributes
    ----------
    ctx : moderngl.Context
        The window's GL context (3.3 core).
    pressed_keys : set of str
        Keys held now, by name: ``"left" "right" "up" "down" "w" "a" "s" "d" "space"
        "escape" "f12"`` ... (glfw's ``KEY_*`` names in lower case).
    mouse_buttons : set of str
        Mouse buttons held now: ``"left" "right" "middle"``.
    fps : float
        Frames per second, smoothed over about half a second, while :meth:`run` runs.

    Raises
    ------
    NoDisplayError
        If there is no display, or no window with a 3.3 core context can be made.

    Notes
    -----
    Callbacks registered with :meth:`on_key`, :meth:`on_mouse_button`,
    :meth:`on_pointer`, :meth:`on_scroll` and :meth:`on_resize` run inside
    :meth:`poll` on the calling thread. Use the window as a context manager, or call
    :meth:`close`, to destroy it and release glfw.
    """

    def __init__(self, size=(1280, 720), title: str = "vsprite", vsync: bool = True,
                 visible: bool = True, resizable: bool = True):
        import glfw
        import moderngl

        global _open_windows
        self._glfw = glfw
        self.pressed_keys: set[str] = set()
        self.mouse_buttons: set[str] = set()
        self.fps = 0.0
        self.frames = 0
        self._callbacks: dict[str, list[Callable]] = {
            "key": [], "mouse_button": [], "pointer": [], "scroll": [], "resize": []}
        self._key_names = _key_names()
        self._handle = None
        self._holds_glfw = False
        self.ctx = None

        glfw.set_error_callback(_on_glfw_error)
        _last_glfw_error[0] = ""
        if not display_available():
            raise NoDisplayError("no display: DISPLAY (or WAYLAND_DISPLAY) is not set, "
                                 "so no window can be opened")
        if not glfw.init():
            reason = _last_glfw_error[0] or "glfw could not start"
            raise NoDisplayError(f"cannot open a window: {reason}")
        _open_windows += 1
        self._holds_glfw = True
        try:
            glfw.default_window_hints()
            glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
            glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
            glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
            glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
            glfw.window_hint(glfw.DEPTH_BITS, 24)
            glfw.window_hint(glfw.VISIBLE, bool(visible))
            glfw.window_hint(glfw.RESIZABLE, bool(resizable))
            w, h = int(size[0]), int(size[1])
            handle = glfw.create_window(w, h, str(title), None, None)
            if not handle:
                raise NoDisplayError(
                    f"cannot open a window with an OpenGL 3.3 core context: "
                    f"{_last_glfw_error[0] or 'glfw could not create it'}")
            self._handle = handle
            glfw.make_context_current(handle)
            glfw.swap_interval(1 if vsync else 0)
            self.ctx = moderngl.create_context(require=330)
        except BaseException:
            self.close()
            raise

        glfw.set_key_callback(handle, self._key_event)
        glfw.set_mouse_button_callback(handle, self._mouse_button_event)
        glfw.set_cursor_pos_callback(handle, self._cursor_event)
        glfw.set_scroll_callback(handle, self._scroll_event)
        glfw.set_framebuffer_size_callback(handle, self._resize_event)
        glfw.set_window_focus_callback(handle, self._focus_event)

    # -- state --------------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        return self._handle is not None

    @property
    def handle(self):
        """The raw glfw window handle (for glfw calls not wrapped here)."""
        return self._handle

    @property
    def framebuffer(self):
        """The window's default framebuffer (moderngl), to pass as a render target."""
        return self.ctx.screen

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        """Drawable size in pixels (larger than :attr:`size` on HiDPI screens)."""
        return tuple(self._glfw.get_framebuffer_size(self._handle))

    @property
    def size(self) -> tuple[int, int]:
        """Window size in screen coordinates."""
        return tuple(self._glfw.get_window_size(self._handle))

    def _to_pixels(self, x: float, y: float) -> tuple[float, float]:
        ww, wh = self._glfw.get_window_size(self._handle)
        fw, fh = self._glfw.get_framebuffer_size(self._handle)
        return (x * fw / ww if ww else x, y * fh / wh if wh else y)

    @property
    def pointer(self) -> tuple[float, float]:
        """Pointer position in framebuffer pixels from the top-left corner (queried now)."""
        return self._to_pixels(*self._glfw.get_cursor_pos(self._handle))

    @property
    def should_close(self) -> bool:
        """True once the user closed the window or :meth:`request_close` was called."""
        return self._handle is None or bool(self._glfw.window_should_close(self._handle))

    def request_close(self) -> None:
        """Ask the loop to stop after the current frame."""
        if self._handle is not None:
            self._glfw.set_window_should_close(self._handle, True)

    def set_title(self, title: str) -> None:
        self._glfw.set_window_title(self._handle, str(title))

    # -- callbacks ----------------------------------------------------------------
    def on_key(self, callback: Callable[[str, str, int], None]) -> Callable:
        """Call ``callback(key, action, mods)`` on key events; ``action`` is
        ``"press"``, ``"release"`` or ``"repeat"``. Returns the callback (decorator use)."""
        self._callbacks["key"].append(callback)
        return callback

    def on_mouse_button(self, callback: Callable[[str, str, tuple], None]) -> Callable:
        """Call ``callback(button, action, (x, y))``, position in framebuffer pixels."""
        self._callbacks["mouse_button"].append(callback)
        return callback

    def on_pointer(self, callback: Callable[[float, float], None]) -> Callable:
        """Call ``callback(x, y)`` when the pointer moves (framebuffer pixels)."""
        self._callbacks["pointer"].append(callback)
        return callback

    def on_scroll(self, callback: Callable[[float, float], None]) -> Callable:
        """Call ``callback(dx, dy)`` on scroll-wheel events."""
        self._callbacks["scroll"].append(callback)
        return callback

    def on_resize(self, callback: Callable[[int, int], None]) -> Callable:
        """Call ``callback(width, height)`` when the framebuffer changes size."""
        self._callbacks["resize"].append(callback)
        return callback

    def _emit(self, kind: str, *args) -> None:
        for callback in self._callbacks[kind]:
            callback(*args)

    def key_name(self, key: int) -> str:
        """Name of a glfw key code (``"key<code>"`` for unnamed keys)."""
        return self._key_names.get(int(key), f"key{int(key)}")

    def _key_event(self, _handle, key, _scancode, action, mods):
        name = self.key_name(key)
        if action == self._glfw.PRESS:
            self.pressed_keys.add(name)
        elif action == self._glfw.RELEASE:
            self.pressed_keys.discard(name)
        self._emit("key", name, _ACTIONS.get(action, str(action)), int(mods))

    def _mouse_button_event(self, _handle, button, action, _mods):
        name = _BUTTON_NAMES.get(button, f"button{button + 1}")
        if action == self._glfw.PRESS:
            self.mouse_buttons.add(name)
        else:
            self.mouse_buttons.discard(name)
        self._emit("mouse_button", name, _ACTIONS.get(action, str(action)), self.pointer)

    def _cursor_event(self, _handle, x, y):
        self._emit("pointer", *self._to_pixels(x, y))

    def _scroll_event(self, _handle, dx, dy):
        self._emit("scroll", float(dx), float(dy))

    def _resize_event(self, _handle, width, height):
        self._emit("resize", int(width), int(height))

    def _focus_event(self, _handle, focused):
        if not focused:  # releases are not delivered to an unfocused window
            self.pressed_keys.clear()
            self.mouse_buttons.clear()

    # -- the loop -----------------------------------------------------------------
    def poll(self) -> None:
        """Process pending window events (runs the callbacks)."""
        self._glfw.poll_events()

    def swap(self) -> None:
        """Show the frame drawn into :attr:`framebuffer`."""
        self._glfw.swap_buffers(self._handle)

    def read_pixels(self) -> np.ndarray:
        """The window's back buffer as ``(H, W, 3)`` uint8 RGB, top row first.

        Call it after drawing and before :meth:`swap` (e.g. for a screenshot).
        """
        from ..render import read_framebuffer

        return read_framebuffer(self.ctx.screen, self.framebuffer_size)

    def run(self, frame: Callable[[float], None], max_frames: int | None = None) -> int:
        """Call ``frame(dt)`` once per displayed frame until the window should close.

        ``dt`` is the wall time in seconds since the previous frame (0 for the
        first). ``frame`` draws into :attr:`framebuffer`; the loop then swaps buffers
        and polls events. Stops after ``max_frames`` frames if given. Returns the
        number of frames drawn.
        """
        drawn = 0
        last = time.perf_counter()
        dt = 0.0
        while not self.should_close and (max_frames is None or drawn < max_frames):
            self.ctx.screen.use()
            frame(dt)
            self.swap()
            self.poll()
            drawn += 1
            self.frames += 1
            now = time.perf_counter()
            dt, last = now - last, now
            if dt > 0:  # exponential smoothing over roughly half a second
                k = min(1.0, dt / 0.5)
                self.fps = (1.0 / dt) if self.fps == 0.0 else (1 - k) * self.fps + k / dt
        return drawn

    def close(self) -> None:
        """Destroy the window (and shut glfw down once no window is left). Idempotent."""
        global _open_windows
        glfw = self._glfw
        if self.ctx is not None:
            self.ctx.release()
            self.ctx = None
        if self._handle is not None:
            glfw.destroy_window(self._handle)
            self._handle = None
        if self._holds_glfw:
            self._holds_glfw = False
            _open_windows -= 1
            if _open_windows == 0:
                glfw.terminate()

    def __enter__(self) -> "Window":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # last resort; prefer close() or `with`
        try:
            if self._handle is not None:
                self.close()
        except Exception:
            pass
