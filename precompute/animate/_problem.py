"""A scene bound to a bundle: time steps, start states and compiled constraint terms."""

from __future__ import annotations

import numpy as np

from vsprite.errors import VspriteError

from . import _terms as T
from ._curves import make_curve
from ._graph import body_length, build_graph, cost_unit
from ._scene import Scene


class Problem:
    """Everything the searches need, built by :func:`build_problem`.

    Attributes
    ----------
    scene : Scene
    bundle : vsprite.bundle.Bundle
    graph : AnimGraph
        With backward nodes if any constraint allows backward playback.
    fps : float
        Planning rate: the bundle's frame rate (one transition per step).
    n : int
        Steps (states) per sprite: ``round(duration * fps)``; state ``t`` is shown
        at ``t / fps`` seconds.
    body : float
        Body length in world units (:func:`body_length`).
    unit : float
        Cost unit: the bundle's mean non-zero transition cost.
    scale : float
        World units per scene unit (1, or ``body`` with ``units = "body"``).
    starts : ndarray (S, 2)
        Start positions in the motion plane (world units).
    offplane : ndarray (S,)
        The coordinate off the motion plane (world z for "image", y for "ground").
    start_nodes : ndarray (S,)
        Fixed start node of each sprite, or -1 for a free start.
    terms : list of Term
    order : list of int
        Planning order: a followed sprite before its followers.
    """

    def __init__(self, scene: Scene, bundle):
        self.scene = scene
        self.bundle = bundle
        self.plane = str(bundle.meta.get("plane", "image"))
        if self.plane not in ("image", "ground"):
            raise VspriteError(f"{bundle.path or 'bundle'}: unknown motion plane "
                               f"{self.plane!r}")
        backward = any(c.type == "backward" for c in scene.constraints)
        self.graph = build_graph(bundle, backward=backward)
        self.fps = float(bundle.fps)
        self.n = max(2, int(round(scene.output.duration * self.fps)))
        self.body = body_length(bundle)
        self.unit = cost_unit(bundle)
        speed = np.hypot(*np.asarray(bundle.velocity, dtype=np.float64).T)
        self.still_speed = 0.25 * float(np.median(speed)) if speed.size else 1e-6
        self.max_speed = max(float(np.percentile(speed, 99)) if speed.size else 1.0, 1e-6)
        self.typical_speed = max(float(np.median(speed)) if speed.size else 1.0, 1e-6)
        self.scale = self.body if scene.units == "body" else 1.0
        self.n_sprites = len(scene.sprites)
        self.ids = [s.id for s in scene.sprites]
        self.starts = np.array([[s.start[0] * self.scale, s.start[1] * self.scale]
                                for s in scene.sprites], dtype=np.float64)
        self.offplane = np.array([0.0 if s.offplane is None else s.offplane * self.scale
                                  for s in scene.sprites], dtype=np.float64)
        self.start_nodes = np.array([self._start_node(s) for s in scene.sprites], np.int64)
        self.terms: list[T.Term] = []
        for spec in scene.constraints:
            self.terms.extend(self._compile(spec))
        if self.graph.has_backward:
            for i in range(self.n_sprites):
                allowed = np.zeros(self.n, dtype=bool)
                for term in self.terms:
                    if isinstance(term, T.BackwardTerm) and term.involves(i):
                        allowed |= term.active
                if not allowed.all():
                    self.terms.append(T.BackwardForbiddenTerm(self, ~allowed, i))
        self.order = self._planning_order()

    # -------------------------------------------------------------------- helpers
    def step_of(self, seconds: float) -> int:
        """The step shown at ``seconds`` (clamped to the animation)."""
        return int(min(max(round(seconds * self.fps), 0), self.n - 1))

    def active(self, interval) -> np.ndarray:
        a, b = self.step_of(interval[0]), self.step_of(interval[1])
        mask = np.zeros(self.n, dtype=bool)
        mask[a:b + 1] = True
        return mask

    def _start_node(self, s) -> int:
        bundle = self.bundle
        n = bundle.n_sprites
        if s.start_sprite is not None:
            if s.start_sprite >= n:
                raise self.scene.error(s.path + ("start_sprite",),
                                       f"sprite {s.start_sprite} is not in the bundle "
                                       f"(it has sprites 0..{n - 1})")
            return int(s.start_sprite)
        if s.start_frame is not None:
            frames = np.asarray(bundle.frame)
            mirrored = np.asarray(bundle.mirrored)
            hit = np.flatnonzero((frames == s.start_frame) & (mirrored == 0))
            if not hit.size:
                hit = np.flatnonzero(frames == s.start_frame)
            if not hit.size:
                raise self.scene.error(s.path + ("start_frame",),
                                       f"no sprite of the bundle comes from source frame "
                                       f"{s.start_frame} (frames {int(frames.min())}.."
                                       f"{int(frames.max())}, with gaps)")
            return int(hit[0])
        return -1

    def _planning_order(self) -> list[int]:
        deps = {i: set() for i in range(self.n_sprites)}
        for term in self.terms:
            if isinstance(term, T.FollowTerm):
                for f in term.followers:
                    deps[f].add(term.leader)
        order, placed = [], set()
        while len(order) < self.n_sprites:
            ready = [i for i in range(self.n_sprites)
                     if i not in placed and deps[i] <= placed]
            if not ready:  # a cycle of followers: break it in scene order
                ready = [min(i for i in range(self.n_sprites) if i not in placed)]
            order.append(ready[0])
            placed.add(ready[0])
        return order

    def terms_for(self, i: int, planned) -> list:
        return [t for t in self.terms if t.relevant(i, planned)]

    # ----------------------------------------------------------------- compiling
    def _compile(self, spec) -> list:
        o = spec.options
        w = spec.weight * self.unit
        act = self.active(spec.time)
        sc = self.scale
        if spec.type == "location":
            cap = None if o["cap"] is None else o["cap"] * sc
            if "target_sprite" in o:
                return [T.FollowTerm(spec, self, w, act, spec.sprites, o["target_sprite"],
                                     np.asarray(o["offset"]) * sc, cap)]
            return [T.LocationTerm(spec, self, w, act, spec.sprites,
                                   np.asarray(o["target"]) * sc, cap)]
        if spec.type == "path":
            pts = np.asarray(o["points"], dtype=np.float64) * sc
            rough = float(np.sqrt((np.diff(pts, axis=0) ** 2).sum(axis=1)).sum())
            spacing = max(min(self.body / 4, self.max_speed / 2), rough / 20000, 1e-6)
            try:
                curve = make_curve(pts, o["curve"], spacing)
            except ValueError as exc:
                raise self.scene.error(spec.path + ("points",), str(exc)) from None
            if o["timing"] == "none":
                return [T.PathTerm(spec, self, w, act, spec.sprites, curve,
                                   o["heading_weight"], o["progress_weight"], self.max_speed)]
            seconds = np.arange(self.n) / self.fps
            if o["timing"] == "even":
                a, b = spec.time
                arc = curve.length * np.clip((seconds - a) / (b - a), 0.0, 1.0)
            else:
                times = np.asarray(o["times"], dtype=np.float64)
                arc = np.interp(seconds, times, curve.knots)
            return [T.TimedPathTerm(spec, self, w, act, spec.sprites, curve, arc,
                                    o["heading_weight"])]
        if spec.type == "anti-collision":
            dmin = self.body if o["min_distance"] is None else o["min_distance"] * sc
            return [T.CollisionTerm(spec, self, w, act, spec.sprites, dmin)]
        if spec.type == "frame":
            allowed = self._allowed_sprites(spec)
            return [T.FrameTerm(spec, self, w, act, spec.sprites, allowed)]
        if spec.type == "area":
            if "polygon" in o:
                return [T.AreaTerm(spec, self, w, act, spec.sprites,
                                   polygon=np.asarray(o["polygon"]) * sc)]
            mask, extent = self._load_mask(spec)
            return [T.AreaTerm(spec, self, w, act, spec.sprites, mask=mask, extent=extent)]
        if spec.type == "velocity":
            return [T.VelocityTerm(spec, self, w, act, spec.sprites, o["angle"])]
        if spec.type == "backward":
            return [T.BackwardTerm(spec, self, w, act, spec.sprites,
                                   o["reverse_cost"] * self.unit)]
        raise AssertionError(spec.type)

    def _allowed_sprites(self, spec) -> np.ndarray:
        b = self.bundle
        n = b.n_sprites
        allowed = np.zeros(n, dtype=bool)
        o = spec.options
        for a, z in o.get("frames", ()):
            allowed |= (b.frame >= a) & (b.frame <= z)
        for k, (a, z) in enumerate(o.get("indices", ())):
            if a >= n:
                raise self.scene.error(spec.path + ("indices", k),
                                       f"sprite {a} is not in the bundle (it has sprites "
                                       f"0..{n - 1})")
            allowed[a:z + 1] = True
        for a, z in o.get("runs", ()):
            allowed |= (b.run >= a) & (b.run <= z)
        if not allowed.any():
            key = next(k for k in ("frames", "indices", "runs") if k in o)
            raise self.scene.error(spec.path + (key,), "no sprite of the bundle matches these "
                                                       "poses")
        return allowed

    def _load_mask(self, spec):
        from vsprite.io import image_alpha, image_grey, open_image, open_input, quiet_pillow

        o = spec.options
        path = self.scene.base_dir / o["mask"]
        try:
            # A regular file only (not a FIFO or a device), read no further than its
            # size, within the pixel budget, 16-bit grey by its true range.
            with open_input(path, "an image file", missing="no such image") as f, \
                    quiet_pillow(), open_image(f, path) as img:
                arr = image_alpha(img, path)  # transparency marks the area where there is any
                if arr is None:
                    arr = image_grey(img, path)
        except VspriteError as exc:  # missing, not a regular file, unreadable, too large
            raise self.scene.error(spec.path + ("mask",), str(exc)) from None
        mask = arr >= 128
        if not mask.any():
            raise self.scene.error(spec.path + ("mask",), f"{path} marks no area (every "
                                                          f"pixel is dark or transparent)")
        h, w = mask.shape
        if o["extent"] is None:
            extent = (-w / 2, -h / 2, w / 2, h / 2)
        else:
            extent = tuple(x * self.scale for x in o["extent"])
        return mask, extent

    # -------------------------------------------------------------------- output
    def world_positions(self, plane_positions: np.ndarray, i: int) -> np.ndarray:
        """Motion-plane positions ``(..., 2)`` of sprite ``i`` as world points ``(..., 3)``."""
        p = np.asarray(plane_positions, dtype=np.float64)
        out = np.empty(p.shape[:-1] + (3,))
        if self.plane == "image":
            out[..., 0], out[..., 1], out[..., 2] = p[..., 0], p[..., 1], self.offplane[i]
        else:
            out[..., 0], out[..., 1], out[..., 2] = p[..., 0], self.offplane[i], -p[..., 1]
        return out


def build_problem(scene: Scene, bundle) -> Problem:
    """Bind a parsed scene to a loaded bundle (bundle-dependent checks happen here)."""
    return Problem(scene, bundle)
