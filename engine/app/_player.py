"""The demo behind ``vsprite play`` and ``vsprite render``: a tank of sprites, drawn.

A :class:`Player` owns a :class:`~vsprite.sim.World` with its sprites, the camera
that looks into the tank and the inputs of the current controller. It runs either
in a window (:meth:`Player.run_window`: Esc quits, Space pauses, F12 saves a
screenshot, C cycles controllers) or headless (:meth:`Player.frames`), where the
mouse and the keyboard are played by a seeded script so a clip shows what the
interactive demo does.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import VspriteError
from ..render import Camera, Renderer
from ..sim import FlockSettings, World
from ._framing import background_for, camera_for, foreground_for

#: Controllers ``vsprite play --control`` offers, in the order C cycles them.
CONTROLS = ("mouse", "keyboard", "flock")
_COMPASS = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")
#: The scripted pointer's spots by quarters of the picture's rows, lowest first:
#: near, far, nearish, farish (:meth:`Player.scripted_spot`).
_SPOT_BANDS = (0, 3, 1, 2)
# The scripted keyboard of a headless clip: each compass direction, then free play.
_KEY_SCRIPT = (("right",), ("right", "up"), ("up",), ("left", "up"), ("left",),
               ("left", "down"), ("down",), ("right", "down"), ())


def school_settings(body: float) -> FlockSettings:
    """Flocking that forms one coherent school of fish ``body`` units long: wider
    neighbourhoods, closer spacing and stronger alignment than the defaults
    (order parameter about 0.95 after 3 s for 200 fish of the default bundle)."""
    return FlockSettings(neighbour_radius=6.0 * body, separation_radius=1.2 * body,
                         separation=3.0, alignment=1.5, cohesion=1.0,
                         fear_radius=3.0 * body, hunt_radius=10.0 * body)


def school_scale(world: World, count: int, coverage: float = 0.6) -> float:
    """Size of ``count`` creatures relative to the footage so they fit the tank.

    Full size while their billboards cover at most ``coverage`` of the tank's
    motion plane; smaller (down to 1/8) for a school of hundreds, which then reads
    as a school of small fish instead of a packed crowd.
    """
    lo, hi = (np.asarray(b, np.float64) for b in world.bounds)
    extent = hi - lo
    plane_area = extent[0] * (extent[1] if world.plane == "image" else extent[2])
    fit = math.sqrt(coverage * plane_area / (count * world.body_size ** 2))
    return float(min(1.0, max(0.125, fit)))


class Player:
    """A tank of sprites of one or several bundles, under one controller.

    Parameters
    ----------
    bundle : Bundle or list of Bundle
        The sprites: one species, or several sharing the tank (the first one's
        background, camera and frame rate set the scene).
    control : {"mouse", "keyboard", "flock"}
        Who steers: the pointer, the arrow keys / WASD, or Reynolds flocking.
    count : int or list of int, optional
        Number of sprites, per bundle for several; default 1, or 200 for
        ``"flock"``, for each bundle not given a count.
    size : (int, int)
        Viewport size in pixels.
    seed : int
        Seeds the world and the scripted inputs of headless clips.
    temperature : float
        Choice temperature of the world (0 = greedy).
    shadows : bool
        Soft shadows on the tank floor.
    scale : float or "fit"
        Creature size relative to the footage: 1 (default) is true size;
        ``"fit"`` shrinks a crowd to fit the tank (:func:`school_scale`; the
        factor is in :attr:`scale`).
    foreground : ndarray, optional
        A mask of the plate's foreground objects (:func:`foreground_for`):
        creatures pass behind them.
    """

    def __init__(self, bundle, control: str = "mouse", count: int | None = None,
                 size=(1280, 720), seed: int = 0, temperature: float = 0.0,
                 shadows: bool = False, scale: float | str = 1.0, foreground=None,
                 identity: str | None = None):
        if control not in CONTROLS:
            raise VspriteError(f"unknown control {control!r} (choose from {', '.join(CONTROLS)})")
        bundles = list(bundle) if isinstance(bundle, (list, tuple)) else [bundle]
        counts = _counts(count, len(bundles), 200 if control == "flock" else 1)
        #: The first bundle: its background, camera and frame rate set the scene.
        self.bundle = bundles[0]
        self.size = (int(size[0]), int(size[1]))
        self.world = World(bundles, seed=seed, temperature=temperature,
                           **({} if identity is None else {"identity": identity}))
        if scale == "fit":
            scale = school_scale(self.world, sum(counts))
        scale = float(scale)
        if not (math.isfinite(scale) and scale > 0):
            raise VspriteError(f"scale must be finite and > 0, got {scale!r}")
        #: Creature size relative to the footage (1: true size).
        self.scale = scale
        for species, n in enumerate(counts):
            self.world.add(n, controller=control, scale=scale, bundle=species)
        self.world.set_flocking(school_settings(self.world.body_size * scale))
        self.control = control
        self.shadows = bool(shadows) or self.world.plane == "ground"
        self._rng = np.random.default_rng([seed, 0xC11])
        self._pointer = None
        self.camera = self.make_camera(self.size)
        self.foreground_mask = foreground
        #: Draw the readout (fps, sprites, controller) over the picture:
        #: ``vsprite play --hud`` (default), ``vsprite render --hud`` (off by default).
        self.hud = True
        if foreground is not None:
            foreground_for(self.bundle, foreground)  # checked now, not when drawing starts

    # -- scene --------------------------------------------------------------------
    def make_camera(self, size) -> Camera:
        """The camera for a viewport of ``size`` pixels."""
        return camera_for(self.world, size)

    def make_renderer(self, ctx, size=None) -> Renderer:
        """A renderer for this tank on ``ctx`` (plate background, optional shadows)."""
        shadows = float(self.world.bounds[0][1]) if self.shadows else None
        foreground = (None if self.foreground_mask is None
                      else foreground_for(self.bundle, self.foreground_mask))
        return Renderer(ctx, list(self.world.bundles), size=size,
                        background=background_for(self.bundle), shadows=shadows,
                        foreground=foreground)

    def resize(self, size) -> None:
        self.size = (int(size[0]), int(size[1]))
        self.camera = self.make_camera(self.size)

    # -- controllers ----------------------------------------------------------------
    def set_control(self, control: str) -> None:
        """Switch every sprite to ``control``."""
        if control not in CONTROLS:
            raise VspriteError(f"unknown control {control!r}")
        self.control = control
        self.world.set_controller(None, control)
        if control != "keyboard":
            self.world.set_keyboard_goal(None)

    def cycle_control(self) -> str:
        """Switch to the next controller in :data:`CONTROLS`; return its name."""
        self.set_control(CONTROLS[(CONTROLS.index(self.control) + 1) % len(CONTROLS)])
        return self.control

    def pointer_to_world(self, px: float, py: float):
        """The world point under pixel ``(px, py)`` on the first sprite's motion plane."""
        point = self._plane_point(px, py)
        if point is None:
            return None
        lo, hi = self.world.bounds
        return np.clip(point, lo, hi)

    def _plane_point(self, px: float, py: float):
        """Where the ray through pixel ``(px, py)`` meets the first sprite's motion
        plane, inside the tank or not; None where it never does (above the horizon)."""
        first = self.world.position[0]
        if self.world.plane == "image":
            point = self.camera.unproject_to_plane(px, py, plane_z=float(first[2]))
        else:  # ground: intersect the floor y = const
            origin, ray = self.camera.ray(px, py)
            if abs(ray[1]) < 1e-9:
                return None
            t = (float(first[1]) - origin[1]) / ray[1]
            point = origin + t * ray if t > 0 else np.full(3, np.nan)
        return point if np.isfinite(point).all() else None

    def goal_text(self) -> str:
        """The current goal, for the readout."""
        if self.control == "flock":
            return "flocking"
        if self.control == "mouse":
            if self._pointer is None:
                return "no pointer"
            u, v = self.world.to_plane(self._pointer)
            return f"pointer ({u:.0f}, {v:.0f})"
        goal = self.world.keyboard_goal
        if goal is None:
            return "free play"
        sector = int(round(math.atan2(goal[1], goal[0]) / (math.pi / 4))) % 8
        # A wall takes the held direction's part into it away (World.wall_slide):
        # say so, so that a turn along the glass does not look like broken keys.
        steered = self.world.goal[0] if self.world.n else goal
        if float(np.dot(steered, goal)) < math.cos(math.radians(20)):
            return f"{_COMPASS[sector]} (along the wall)"
        return _COMPASS[sector]

    def readout(self, fps: float) -> str:
        return (f"{fps:4.0f} fps   {self.world.n} sprites   {self.control}: "
                f"{self.goal_text()}")

    # -- inputs ---------------------------------------------------------------------
    def apply_window_input(self, pressed_keys, pointer_px) -> None:
        """Feed the window's keys and pointer to the world."""
        if self.control == "keyboard":
            self.world.set_keys(pressed_keys)
        elif self.control == "mouse":
            self._pointer = self.pointer_to_world(*pointer_px) if pointer_px else None
            self.world.set_pointer(self._pointer)

    def apply_scripted_input(self, t: float) -> None:
        """Headless stand-in for a person at time ``t`` seconds: the pointer jumps
        to a new spot every 4 s, near the camera and far from it in turn (see
        :meth:`scripted_spot`); the keys walk round the compass, 1.5 s each."""
        if self.control == "mouse":
            slot = int(t // 4.0)
            if getattr(self, "_slot", None) != slot:
                self._slot = slot
                self._pointer = self.scripted_spot(slot)
            self.world.set_pointer(self._pointer)
        elif self.control == "keyboard":
            self.world.set_keys(_KEY_SCRIPT[int(t // 1.5) % len(_KEY_SCRIPT)])

    def scripted_spot(self, slot: int) -> np.ndarray:
        """The scripted pointer's spot number ``slot``: a seeded pick among the
        points of the motion plane the camera shows (:meth:`visible_spots`), by
        their row in the picture from the lowest quarter, the highest, the second
        lowest and the second highest in turn. On a floor that is near the camera,
        far, nearish, farish: a walker grows and shrinks over a clip instead of
        staying where the tank's middle is, which perspective puts far away."""
        spots = self.visible_spots()
        if not len(spots):
            return self._middle_spot()
        rows = self.camera.project(spots)[:, 1]
        quarters = np.array_split(np.argsort(-rows), 4)  # lowest in the picture first
        band = quarters[_SPOT_BANDS[slot % len(_SPOT_BANDS)]]
        if not len(band):  # fewer than four spots
            band = quarters[0]
        return spots[band[self._rng.integers(len(band))]].copy()

    def visible_spots(self, across: int = 12) -> np.ndarray:
        """Points of the first sprite's motion plane under an ``across`` x ``across``
        grid of pixels spread over the picture, kept where they are inside the tank
        and clear of its walls (where a creature steers away): ``(N, 3)``."""
        w, h = self.size
        fractions = (np.arange(across) + 0.5) / across
        points = [self._plane_point(fx * w, fy * h) for fy in fractions for fx in fractions]
        points = np.array([p for p in points if p is not None]).reshape(-1, 3)
        lo, hi = self._clear_of_walls()
        inside = ((points >= lo) & (points <= hi)).all(axis=1)
        return points[inside]

    def _clear_of_walls(self):
        """The tank less a tenth of its wall margin (where a creature steers away) on
        the motion plane's two axes, at most a fifth of the tank each side. Only a
        tenth: near a floor's camera a world unit is many pixels, and the whole
        margin would keep the pointer off the bottom of the picture."""
        lo, hi = (np.asarray(b, np.float64) for b in self.world.bounds)
        inset = np.minimum(0.1 * self.world.wall_margin, 0.2 * (hi - lo))
        inset[1 if self.world.plane == "ground" else 2] = 0.0  # across the plane: none
        return lo + inset, hi - inset

    def _middle_spot(self) -> np.ndarray:
        """A seeded spot in the middle half of the tank, on the first sprite's plane:
        the pointer's spot when the camera shows none of the plane."""
        lo, hi = (np.asarray(b, np.float64) for b in self.world.bounds)
        spot = self._rng.uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo))
        spot[2] = self.world.position[0][2]  # on the fish's own plane
        if self.world.plane == "ground":
            spot[1] = self.world.position[0][1]
        return spot

    # -- headless -------------------------------------------------------------------
    def frames(self, ctx, count: int, fps: float | None = None):
        """Render ``count`` frames headless at ``fps`` (default: the footage's rate).

        Yields ``(H, W, 3)`` uint8 frames. Mouse and keyboard are scripted (see
        :meth:`apply_scripted_input`); in mouse mode a ring marks the pointer.
        """
        fps = self.bundle.fps if fps is None else float(fps)
        renderer = self.make_renderer(ctx, size=self.size)
        try:
            for i in range(int(count)):
                t = i / fps
                self.apply_scripted_input(t)
                alpha = self.world.advance(1.0 / fps)
                renderer.render(self.camera, self.world.draw_positions(alpha), self.world.sprite,
                                scale=self.world.scale, bundle_index=self.world.bundle_index,
                                text=self.readout(fps) if self.hud else None)
                frame = renderer.read_pixels()
                if i == 0:  # one simulation step done, one frame drawn
                    _report_first_frame()
                if self.control == "mouse" and self._pointer is not None:
                    frame = self._mark(frame, self.camera.project(self._pointer[None])[0])
                yield frame
        finally:
            renderer.release()

    @staticmethod
    def _mark(frame: np.ndarray, xy, radius: int = 9) -> np.ndarray:
        """Draw a white ring at pixel ``xy`` (the scripted pointer)."""
        h, w = frame.shape[:2]
        if not np.isfinite(xy).all():
            return frame
        x0, y0 = int(round(xy[0])), int(round(xy[1]))
        ys, xs = np.ogrid[max(y0 - radius - 1, 0):min(y0 + radius + 2, h),
                          max(x0 - radius - 1, 0):min(x0 + radius + 2, w)]
        ring = np.abs(np.hypot(xs - x0, ys - y0) - radius) < 1.2
        if ring.size:
            frame = frame.copy()
            frame[ys.min():ys.max() + 1, xs.min():xs.max() + 1][ring] = 255
        return frame

    # -- window ---------------------------------------------------------------------
    def run_window(self, window, max_frames: int | None = None,
                   screenshot_dir: str | Path = ".") -> int:
        """Run interactively in ``window`` until it closes (or ``max_frames``).

        Esc quits, Space pauses, F12 saves ``vsprite-screenshot-NNN.png`` into
        ``screenshot_dir`` (its full path is printed on stdout and shown in the
        readout for a few seconds), C cycles the controller. Returns the frames drawn.
        """
        from PIL import Image

        renderer = self.make_renderer(window.ctx)
        state = {"paused": False, "shot": False, "saved": None, "saved_until": 0.0}
        first = [True]

        def on_key(key, action, _mods):
            if action != "press":
                return
            if key == "escape":
                window.request_close()
            elif key == "space":
                state["paused"] = not state["paused"]
            elif key == "f12":
                state["shot"] = True
            elif key == "c":
                self.cycle_control()

        window.on_key(on_key)
        try:
            def frame(dt):
                size = window.framebuffer_size
                if size != self.size:
                    self.resize(size)
                self.apply_window_input(window.pressed_keys, window.pointer)
                alpha = self.world.advance(0.0 if state["paused"] else dt)
                text = self.readout(window.fps) + ("   [paused]" if state["paused"] else "")
                if state["saved"] and time.monotonic() < state["saved_until"]:
                    text += f"   saved {state['saved']}"
                if not self.hud:
                    text = None
                renderer.render(self.camera, self.world.draw_positions(alpha), self.world.sprite,
                                scale=self.world.scale, bundle_index=self.world.bundle_index,
                                target=window.framebuffer, size=size, text=text)
                if first[0] and self.world.steps > 0:  # first frame after a simulation step
                    first[0] = False
                    window.ctx.finish()
                    _report_first_frame()
                if state["shot"]:
                    state["shot"] = False
                    path = _next_free(Path(screenshot_dir).absolute(),
                                      "vsprite-screenshot-{:03d}.png")
                    Image.fromarray(window.read_pixels()).save(path)
                    print(f"saved {path}", flush=True)
                    state["saved"], state["saved_until"] = path, time.monotonic() + 4.0

            return window.run(frame, max_frames=max_frames)
        finally:
            renderer.release()


def _counts(count, bundles: int, default: int) -> list[int]:
    """Sprites per bundle: ``count`` (an int, or one per bundle, the missing ones
    ``default``), each at least 1."""
    given = [] if count is None else list(count) if isinstance(count, (list, tuple)) else [count]
    if len(given) > bundles:
        raise VspriteError(f"{len(given)} counts for {bundles} bundle"
                           f"{'s' if bundles > 1 else ''}: give at most one --count per bundle")
    counts = [int(c) for c in given] + [default] * (bundles - len(given))
    for c in counts:
        if c < 1:
            raise VspriteError(f"--count must be at least 1, got {c}")
    return counts


def _report_first_frame() -> None:
    """With ``VSPRITE_TIMING=1``, print when the first frame was drawn (for
    ``bench/bench_cold_start.py``, which measures start-up)."""
    if os.environ.get("VSPRITE_TIMING") == "1":
        print(f"vsprite-timing first-frame {time.time():.6f}", file=sys.stderr, flush=True)


def _next_free(folder: Path, pattern: str) -> Path:
    i = 1
    while (folder / pattern.format(i)).exists():
        i += 1
    return folder / pattern.format(i)
