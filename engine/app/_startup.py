"""Opening the window before the simulation is ready: no silent wait on a first run.

On a machine where numba has not compiled vsprite's kernels yet, making the world
(its steering tables) and its first step compile for 10-40 s. :func:`build_while_drawing`
does that work on a background thread while the window is already open and
drawn: the tank's background plate with a line saying what is happening. The
window stays responsive (Esc or closing it quits at once). With a warm numba cache
the thread is done within a second and nothing of this shows.
"""

from __future__ import annotations

import threading
import time

import numpy as np

#: Readout while the kernels compile.
STARTING_TEXT = ("starting: compiling the simulation kernels for this CPU (first run only, "
                 "about 20 s)")
#: Seconds between two looks at the window's events while the build runs.
_FRAME_INTERVAL = 0.1
#: Seconds between two placeholder frames: the compile thread needs the CPU, and
#: a still picture with a seconds counter needs no more.
_REDRAW_INTERVAL = 1.0
#: Seconds the build may take before placeholder frames are drawn.
_FIRST_WAIT = 1.0


def build_while_drawing(window, bundle, build, warm=None, text: str = STARTING_TEXT,
                        on_picture=None):
    """Run ``build()`` (then ``warm(result)``) on a thread while ``window`` shows the plate.

    Parameters
    ----------
    window : Window
        Open; its GL context is used from this (the calling) thread only.
    bundle : Bundle
        Whose background plate the placeholder frames show.
    build : callable
        Makes the thing that takes long (a :class:`~vsprite.app.Player`); touches no GL.
    warm : callable, optional
        Called with ``build()``'s result on the same thread: e.g. one simulation
        step, so that the kernels of a step are compiled before the first frame.
    text : str
        The readout of the placeholder frames.
    on_picture : callable, optional
        Called with ``window`` after each placeholder frame is drawn, before it is
        shown (``window.read_pixels()`` reads it then).

    Returns
    -------
    The result of ``build()``, or ``None`` if the window was closed meanwhile.
    Exceptions of ``build``/``warm`` are raised here, in the calling thread.
    """
    outcome = {}

    def work():
        try:
            made = build()
            if warm is not None:
                warm(made)
            outcome["value"] = made
            _report("player-ready")
        except BaseException as exc:  # handed to the main thread  # noqa: BLE001
            outcome["error"] = exc

    thread = threading.Thread(target=work, name="vsprite-startup", daemon=True)
    thread.start()
    # A warm cache: done within a second (a few tenths), before a placeholder
    # would be worth its renderer; a cold one shows the window from here on.
    thread.join(_FIRST_WAIT)
    if thread.is_alive():
        _draw_until_done(window, bundle, thread, text, on_picture)
    if window.should_close and thread.is_alive():
        return None  # closed while compiling: the daemon thread dies with the process
    thread.join()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def _draw_until_done(window, bundle, thread, text, on_picture=None) -> None:
    from ..render import Camera, Renderer
    from ._framing import background_for

    renderer = Renderer(window.ctx, bundle, size=None, background=background_for(bundle))
    no_positions = np.zeros((0, 3), np.float32)
    no_sprites = np.zeros(0, np.int32)
    try:
        started = time.monotonic()
        drawn_size, drawn_at = None, None
        while thread.is_alive() and not window.should_close:
            size = window.framebuffer_size
            now = time.monotonic()
            # A still picture: drawn again only when resized, or once a second for the
            # counter, so that the compile thread keeps the CPU.
            if size != drawn_size or now - drawn_at >= _REDRAW_INTERVAL:
                window.ctx.screen.use()
                renderer.render(Camera(), no_positions, no_sprites, target=window.framebuffer,
                                size=size, text=f"{text}   {now - started:.0f} s")
                if drawn_size is None:
                    window.ctx.finish()
                    _report("first-picture")
                if on_picture is not None:
                    on_picture(window)
                window.swap()
                drawn_size, drawn_at = size, now
            window.poll()
            thread.join(_FRAME_INTERVAL)  # sleeps without the GIL
    finally:
        renderer.release()


def _report(what: str) -> None:
    """With ``VSPRITE_TIMING=1``, the wall-clock time of a start-up milestone
    (for ``bench/bench_cold_start.py``)."""
    import os
    import sys

    if os.environ.get("VSPRITE_TIMING") == "1":
        print(f"vsprite-timing {what} {time.time():.6f}", file=sys.stderr, flush=True)
