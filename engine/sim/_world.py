"""The world: every sprite's state in numpy arrays, stepped by one numba kernel."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numba
import numpy as np

from ..bundle import BUNDLE_SCHEMA, Bundle, validate
from ..errors import VspriteError
from ..kernel_threads import parallel_safe
from . import _contract as K
from ._choice import choice_tables
from ._drivers import run_flocking_steps_serial, run_steps_parallel, run_steps_serial
from ._controls import Controller, FlockSettings, Role, keys_to_goal
from ._directions import MAX_GAP_DEG, refined_tables
from ._identity import DEFAULT_IDENTITY, identity_graph

# Below this many sprites the serial kernels win: starting a parallel loop costs
# more than stepping a few thousand sprites on one core. (Measured on 2 cores,
# flocking, steps alternating with other work: parallel took 2x the serial time at
# 2,048 sprites, 1.2x at 4,096, 0.9x at 8,192 and 0.8x at 20,000.)
PARALLEL_MIN_SPRITES = 8192
#: advance() calls in a row that hit max_catch_up before it warns (one hitch,
#: such as the first frame's compilation, is not a slow simulation).
_SUSTAINED_CAPS = 3
#: World.novelty by default (units of the bundle's sigma); see World.
DEFAULT_NOVELTY = 0.05
#: Tiles each sprite remembers for the novelty penalty.
RECENT_STEPS = K.RECENT_STEPS
# Grid cells per sprite at most (a huge tank with a tiny neighbour radius would
# otherwise allocate cells that stay empty); cells then grow beyond the radius.
_MAX_CELLS_PER_SPRITE = 2
_MIN_CELL_BUDGET = 256

#: Species (bundles) one world can hold (``bundle_index`` is uint8).
MAX_BUNDLES = 255

_STATE_FIELDS = K.State._fields
_DTYPES = {"position": (np.float32, 3), "previous_position": (np.float32, 3),
           "sprite": (np.int32, 0), "goal": (np.float32, 2), "controller": (np.uint8, 0),
           "role": (np.uint8, 0), "blend": (np.int32, 0), "sector": (np.int32, 0),
           "rng": (np.uint64, 0), "heading": (np.float32, 2), "scale": (np.float32, 0),
           "scripted_goal": (np.float32, 2),
           "clamps": (np.int64, 0), "trim": (np.float32, 0),
           "flock_goal": (np.float32, 2), "flock_phase": (np.uint8, 0),
           "bundle_index": (np.uint8, 0)}
# The choice's record and the novelty memory (_contract.Memory), kept apart from
# the state so that the kernels read them under their own name.
_MEMORY_DTYPES = {"came_from": (np.int32, 0), "cost": (np.float32, 0),
                  "recent": (np.int32, K.RECENT_STEPS), "streak": (np.float32, 0),
                  "seen_bits": (np.uint64, 0)}


def _readonly(view: np.ndarray) -> np.ndarray:
    view = view.view()
    view.flags.writeable = False
    return view


def _nonnegative(name, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise VspriteError(f"{name} must be finite and >= 0, got {value!r}")
    return value


def _fraction(name, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and 0 <= value < 1):
        raise VspriteError(f"{name} must be in 0..1 (1 excluded), got {value!r}")
    return value


class _Setting:
    """A World setting that lives in the kernels' parameter array: read as a
    float, checked when set (``check(name, value)`` returns the value to store)."""

    def __init__(self, index: int, doc: str, check=_nonnegative):
        self.index = index
        self.check = check
        self.__doc__ = doc

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, world, owner=None):
        if world is None:
            return self
        return float(world._params[self.index])

    def __set__(self, world, value):
        world._params[self.index] = self.check(self.name, value)


def _bundle_name(bundle) -> str:
    return str(bundle.path.name) if getattr(bundle, "path", None) is not None else "bundle"


class World:
    """All sprites of one or more bundles, their controllers and the tank they swim in.

    Every per-sprite quantity is a numpy array, and :meth:`step` advances all
    sprites at once in compiled code: each sprite takes a goal direction from its
    controller, chooses its next sprite from the bundle's direction tables
    (interpolating the two nearest directions, with blend-in tables after a change
    of compass sector) and moves by that sprite's velocity.

    Parameters
    ----------
    bundle : Bundle, or a list of them
        A loaded sprite bundle (:func:`vsprite.load_bundle`), or several: one
        species each (a tank with fish and a crab), see :attr:`bundles` and
        :meth:`add`'s ``bundle``. The first decides the defaults (bounds, body
        size, radii) and the units of ``temperature`` and ``novelty``.
    bounds : (lo, hi), optional
        The tank, two world points (x, y, z). Default: the background plate's size
        in world units, centred on the origin, with the plate as its front face
        (z = 0) and half as deep as it is high behind it; without a plate, 16:9 and
        at least 9 billboards high, or four turning distances (a creature needs
        room to turn), centred on the origin.
    seed : int
        Seeds every sprite's random state (and default spawn positions): the same
        seed and the same calls give the same trajectories.
    temperature : float
        0 chooses the cheapest transition (greedy); above 0 draws transitions with
        weights ``exp(-(F - min F) / (sigma * temperature))``.
    wall_margin : float, optional
        Distance from a wall at which sprites start to turn away from it. Default:
        the distance a fast sprite covers while turning round, at most a quarter
        of the tank.
    capacity : int
        Initial number of sprites the arrays hold; they grow geometrically.
    novelty : float, optional
        Penalty, in units of the bundle's ``sigma``, on a transition to a tile the
        sprite showed within its last ``RECENT_STEPS`` steps (default
        :data:`DEFAULT_NOVELTY`; 0 turns it off): no short loop plays on for ever,
        while the choice stays the cheapest edge wherever that is fresh.
    max_direction_gap : float or None
        Degrees. Where two of the bundle's table directions are further apart,
        the world solves tables in between (once per bundle, see
        ``vsprite.sim._directions``), so that goals between compass directions
        are steered as well as goals on them. None: the bundle's tables alone,
        interpolated as FORMAT.md says.
    wall_slide : bool
        Player and scripted goals slide along walls (see :attr:`wall_slide`).
    identity : {"free", "similar", "character"}
        On bundles from several individuals: any transition, switches only
        between look-alikes, or each creature stays one individual where its
        sprites cover the directions (``vsprite.sim._identity``).

    Notes
    -----
    World conventions: right-handed, x right, y up, z towards the viewer; one world
    unit is one source pixel at depth 1, so a billboard is
    ``bundle.tile_size / bundle.tile_scale`` units wide. Sprites move in the
    bundle's motion plane (``bundle.meta["plane"]``): ``"image"`` is world x-y at
    the sprite's own z; ``"ground"`` is world x-z at the sprite's y, with the
    velocity's y along -z. Goals, the pointer and obstacles are taken in that
    plane's coordinates (u, v) = (x, y) or (x, -z).

    Several bundles share one world when they agree on the motion plane, the
    frame rate, the blend-in frames and the table directions (a one-line error
    says which differ). Each sprite plays only its own bundle's tiles and edges
    (:attr:`bundle_index`; :attr:`sprite` is a tile index of that bundle), so
    ``renderer.render(camera, world.draw_positions(alpha), world.sprite,
    bundle_index=world.bundle_index)`` with ``Renderer(ctx, world.bundles)``
    draws them all in one pass. A bundle's costs are scaled by the first
    bundle's ``sigma`` over its own, so that one temperature and one novelty
    mean the same to every species; flocking mixes species or keeps them
    apart (``set_flocking(species=...)``).
    """

    def __init__(self, bundle: Bundle | list[Bundle], bounds=None, seed: int = 0, temperature: float = 0.0,
                 wall_margin: float | None = None, capacity: int = 64,
                 novelty: float | None = None,
                 max_direction_gap: float | None = MAX_GAP_DEG, wall_slide: bool = True,
                 identity: str = DEFAULT_IDENTITY):
        bundles = list(bundle) if isinstance(bundle, (list, tuple)) else [bundle]
        if not bundles:
            raise VspriteError("World needs at least one bundle")
        bundle = bundles[0]
        self._check_bundle(bundle)
        self.bundle = bundle
        plane = str(bundle.meta.get("plane", "image"))
        if plane not in ("image", "ground"):
            raise VspriteError(f"{bundle.path or 'bundle'}: unknown motion plane {plane!r}")
        self.plane = plane
        self.seed = int(seed)
        self._n = 0
        self._arrays: dict[str, np.ndarray] = {}
        self._allocate(max(int(capacity), 1))
        self._identity_mode = identity
        self._max_direction_gap = (None if max_direction_gap is None else
                                   _nonnegative("max_direction_gap", max_direction_gap))
        self._bundles: list[Bundle] = []
        self._bundle_tables: list = []   # per bundle: its kernel tables alone
        self._identities: list = []      # per bundle: its identity graph
        for b in bundles:
            self._attach(b)
        self.step_seconds = 1.0 / bundle.fps
        #: Most steps one :meth:`advance` runs: a quarter second of footage (at
        #: least 5), so that footage at any frame rate plays at its true speed
        #: at any display rate, while a long stall does not snowball.
        self.max_catch_up = max(5, math.ceil(0.25 * bundle.fps))
        #: Steps :meth:`advance` dropped because of ``max_catch_up`` (it warns
        #: the first time).
        self.dropped_steps = 0
        self._capped_calls = 0   # advance calls in a row that hit max_catch_up
        self._warned_slow = False
        self._accumulator = 0.0
        self._alpha = 0.0
        self.steps = 0
        self._spawn_rng = np.random.default_rng([self.seed & 0xFFFFFFFFFFFFFFFF, 0x5EED])

        speed = np.linalg.norm(bundle.velocity, axis=1)
        #: A fast sprite's speed (90th percentile), world units per step.
        self.typical_speed = float(np.percentile(speed, 90)) if len(speed) else 1.0
        #: Billboard width in world units.
        self.body_size = bundle.tile_size / bundle.tile_scale

        self._params = np.zeros(K.N_PARAMS, np.float64)
        self._params[K.P_BLEND] = bundle.blend_frames
        self._params[K.P_PLANE] = K.PLANE_IMAGE if plane == "image" else K.PLANE_GROUND
        self._params[K.P_HYST] = 0.25 * (2 * math.pi / len(self.table_directions))
        self._params[K.P_TRIM_WIDTH] = 2 * math.pi / len(bundle.directions)
        # Steps between the solved in-between tables do not restart the blend-in;
        # a change across most of the bundle's smallest gap does (FORMAT.md's
        # rule, every sector change, where the bundle's tables are used alone).
        own = np.sort(np.asarray(bundle.directions, np.float64))
        own_gap = np.diff(np.append(own, own[0] + 2 * math.pi)).min()
        refined = len(self.table_directions) > len(own)
        self._params[K.P_RESTART_ANGLE] = 0.75 * own_gap if refined else 0.0
        self.wall_slide = wall_slide
        self.heading_keep = 0.8
        self.heading_trim = 0.02
        self.temperature = temperature
        self.novelty = DEFAULT_NOVELTY if novelty is None else novelty
        self._log: list | None = None
        self.goal_epsilon = 0.05
        self.wall_gain = 3.0
        self.wall_look = bundle.blend_frames + 15
        self.obstacle_gain = 3.0
        self.set_bounds(self._default_bounds() if bounds is None else bounds, wall_margin)
        self.obstacle_margin = self.wall_margin
        self._obstacles = np.zeros((0, 3), np.float32)
        self.idle_radius = 0.5 * self.body_size
        # Below one body length, so that a sprite circling the pointer stays
        # within the body length the pointer promises (quality report: 19 -> 20
        # of 20 targets on the default fish).
        self.resume_radius = 0.75 * self.body_size
        self._flock = FlockSettings.for_size(self.body_size)
        self._keys_goal = None
        self._pointer = None
        self._grid_cells = -1
        self._modes_dirty = True
        #: Force the parallel (True) or serial (False) kernels; None picks by size.
        #: Both give identical results.
        self.parallel: bool | None = None

    # ---------------------------------------------------------------- storage

    def _allocate(self, capacity: int) -> None:
        old = self._arrays
        self._arrays = {}
        for name in _STATE_FIELDS:
            dtype, width = _DTYPES[name]
            shape = (capacity, width) if width else (capacity,)
            arr = np.zeros(shape, dtype)
            if name in old:
                arr[:self._n] = old[name][:self._n]
            self._arrays[name] = arr
        for name, (dtype, width) in _MEMORY_DTYPES.items():
            shape = (capacity, width) if width else (capacity,)
            arr = np.full(shape, -1 if name == "recent" else 0, dtype)
            if name in old:
                arr[:self._n] = old[name][:self._n]
            self._arrays[name] = arr
        self._capacity = capacity
        self._state = K.State(**{name: self._arrays[name] for name in _STATE_FIELDS})
        self._memory = K.Memory(**{name: self._arrays[name] for name in K.Memory._fields})
        # The flocking grid (vsprite.sim._grid; cell offsets and strips are
        # sized in _prepare).
        self._grid = K.Grid(
            cell_start=np.zeros(2, np.int32), cell_of=np.zeros(capacity, np.int32),
            items=np.zeros(capacity, np.int32),
            snapshot=np.zeros((K.SNAPSHOT_ROWS, capacity + K.STRIP_COPY), np.float32),
            snapshot_flags=np.zeros(capacity, np.uint8), todo=np.zeros(capacity, np.int32),
            strip_start=np.zeros((1, 2), np.int32),
            strips=np.zeros((K.SNAPSHOT_ROWS, 1), np.float32),
            sprite_flags=np.zeros(capacity, np.uint8))
        self._grid_cells = -1

    # --------------------------------------------------------------- species

    def _check_bundle(self, bundle) -> None:
        if not isinstance(bundle, Bundle):
            raise VspriteError(f"World needs an vsprite.Bundle, got {type(bundle).__name__}")
        if bundle.path is None:
            # The loader validated files; an in-memory bundle is checked here,
            # before any kernel indexes with its arrays.
            validate("<bundle in memory>", bundle.meta, bundle.arrays(), BUNDLE_SCHEMA)
        if len(bundle.directions) == 0:
            raise VspriteError(f"{bundle.path or 'bundle'}: the bundle has no direction tables")

    def _attach(self, bundle) -> int:
        """Make ``bundle`` one of the world's species (if it is not yet); return
        its :attr:`bundle_index`."""
        for index, known in enumerate(self._bundles):
            if known is bundle:
                return index
        self._check_bundle(bundle)
        if len(self._bundles) >= MAX_BUNDLES:
            raise VspriteError(f"a world holds at most {MAX_BUNDLES} bundles")
        # The identity mode steers on a graph derived from the bundle's
        # (vsprite.sim._identity); "free" is the bundle itself.
        identity = identity_graph(bundle, self._identity_mode)
        steered = identity.bundle
        if self._max_direction_gap is None:
            tables = steered.directions, steered.direction_cost, steered.value_direction
        else:
            tables = refined_tables(steered, self._max_direction_gap)
        directions = np.asarray(tables[0], np.float64).copy()
        if self._bundles:
            self._check_compatible(bundle, directions)
        else:
            #: The table directions the kernels interpolate between (radians):
            #: the bundle's, plus solved ones in gaps wider than
            #: ``max_direction_gap``.
            self.table_directions = directions
            self._identity = identity
        self._bundles.append(bundle)
        self._identities.append(identity)
        self._bundle_tables.append(_kernel_tables(steered, *tables))
        self._join_tables()
        return len(self._bundles) - 1

    def _check_compatible(self, bundle, directions) -> None:
        """One line naming what keeps ``bundle`` out of this world, and the fix."""
        first = self.bundle
        a, b = _bundle_name(first), _bundle_name(bundle)
        if a == b:
            a, b = "the first bundle", "the added one"
        checks = (("motion plane", str(first.meta.get("plane", "image")),
                   str(bundle.meta.get("plane", "image")),
                   "species of one world move in one plane; build both from footage of "
                   "the same kind (--plane)"),
                  ("frame rate", float(first.fps), float(bundle.fps),
                   "one world steps at one rate; rebuild one with vsprite build --fps"),
                  ("blend-in frames", int(first.blend_frames), int(bundle.blend_frames),
                   "rebuild one with the other's blend frames"))
        for what, mine, theirs, fix in checks:
            if mine != theirs:
                raise VspriteError(f"{a} and {b} cannot share a world: {what} {mine} vs "
                                   f"{theirs} ({fix})")
        if (directions.shape != self.table_directions.shape
                or not np.allclose(directions, self.table_directions, atol=1e-6)):
            raise VspriteError(
                f"{a} and {b} cannot share a world: their direction tables differ "
                f"({len(self.table_directions)} vs {len(directions)} directions); build "
                "both with the same directions")

    def _join_tables(self) -> None:
        """The kernels' tables: one bundle's own, or all bundles' tiles in one id
        space (bundle ``b``'s tile ``i`` is ``_tile_base[b] + i``), each
        bundle's costs scaled by ``sigma`` of the first over its own."""
        parts = self._bundle_tables
        sizes = np.array([len(t.velocity) for t in parts], np.int64)
        self._tile_base = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        sigma0 = float(self.bundle.sigma)
        self._cost_scale = np.array([sigma0 / float(b.sigma) if float(b.sigma) > 0 else 1.0
                                     for b in self._bundles], np.float64)
        self._mirrored = np.concatenate([np.asarray(b.mirrored) for b in self._bundles])
        if len(parts) == 1:
            self._tables = parts[0]
            return
        edge_base = np.concatenate([[0], np.cumsum([len(t.edge_target) for t in parts])[:-1]])
        offsets = np.concatenate([t.edge_offsets[:-1] + e for t, e in zip(parts, edge_base)]
                                 + [[edge_base[-1] + len(parts[-1].edge_target)]])
        offsets = np.ascontiguousarray(offsets, np.int64)
        target = np.ascontiguousarray(np.concatenate(
            [t.edge_target.astype(np.int64) + base for t, base in zip(parts, self._tile_base)]),
            np.int32)
        cost = np.ascontiguousarray(np.concatenate(
            [t.edge_cost * np.float32(c) for t, c in zip(parts, self._cost_scale)]), np.float32)
        future = np.ascontiguousarray(np.concatenate(
            [t.future * np.float32(c) for t, c in zip(parts, self._cost_scale)], axis=1),
            np.float32)
        free_future = np.ascontiguousarray(np.concatenate(
            [t.free_future * np.float32(c) for t, c in zip(parts, self._cost_scale)]),
            np.float32)
        first = parts[0]
        self._tables = K.Tables(
            np.ascontiguousarray(np.concatenate([t.velocity for t in parts]), np.float32),
            offsets, target, cost, first.directions, first.dir_bin, first.dir_inv_gap,
            future, free_future,
            *choice_tables(offsets, target, cost, future, free_future),
            body_half=np.concatenate([t.body_half for t in parts]))

    @property
    def bundles(self) -> tuple[Bundle, ...]:
        """The world's species, in :attr:`bundle_index` order (the first is
        :attr:`bundle`); :meth:`add` with a new ``bundle`` appends to them.
        ``Renderer(ctx, world.bundles)`` draws them all."""
        return tuple(self._bundles)

    @property
    def bundle_index(self) -> np.ndarray:
        """(n,) uint8 species of each sprite: its bundle in :attr:`bundles`
        (read-only view; fixed when the sprite is added)."""
        return self._view("bundle_index")

    def _to_local(self, tiles: np.ndarray) -> np.ndarray:
        """Tiles in the tables' id space to each sprite's own bundle's."""
        if len(self._bundles) == 1:
            return tiles
        return _readonly(
            (tiles - self._tile_base[self._arrays["bundle_index"][:self._n]]).astype(np.int32))

    def _bundle_arg(self, bundle) -> int:
        """``add``'s ``bundle``: an index into :attr:`bundles` or a Bundle (a new one
        joins the world)."""
        if bundle is None:
            return 0
        if isinstance(bundle, Bundle):
            return self._attach(bundle)
        if isinstance(bundle, (int, np.integer)) and not isinstance(bundle, bool):
            if not 0 <= int(bundle) < len(self._bundles):
                raise VspriteError(f"bundle {int(bundle)} is outside this world's "
                                   f"0..{len(self._bundles) - 1}")
            return int(bundle)
        raise VspriteError(f"bundle must be an vsprite.Bundle or an index into "
                           f"world.bundles, got {type(bundle).__name__}")

    def __len__(self) -> int:
        return self._n

    @property
    def n(self) -> int:
        """Number of sprites."""
        return self._n

    @property
    def capacity(self) -> int:
        """Number of sprites the arrays can hold before they grow."""
        return self._capacity

    def _view(self, name):
        return _readonly(self._arrays[name][:self._n])

    @property
    def position(self) -> np.ndarray:
        """(n, 3) float32 world positions after the last step (read-only view)."""
        return self._view("position")

    @property
    def previous_position(self) -> np.ndarray:
        """(n, 3) float32 positions before the last step (read-only view)."""
        return self._view("previous_position")

    @property
    def sprite(self) -> np.ndarray:
        """(n,) int32 current sprite (tile) index of each sprite, in its own
        bundle (:attr:`bundle_index`; read-only)."""
        return self._to_local(self._view("sprite"))

    @property
    def goal(self) -> np.ndarray:
        """(n, 2) float32 goal direction used by the last step, a unit vector in the
        motion plane, or (0, 0) for free play (read-only view)."""
        return self._view("goal")

    @property
    def controller(self) -> np.ndarray:
        """(n,) uint8 :class:`Controller` of each sprite (read-only view)."""
        return self._view("controller")

    @property
    def role(self) -> np.ndarray:
        """(n,) uint8 flocking :class:`Role` of each sprite (read-only view)."""
        return self._view("role")

    @property
    def blend(self) -> np.ndarray:
        """(n,) int32 blend-in counter: the table level the next step uses."""
        return self._view("blend")

    @property
    def sector(self) -> np.ndarray:
        """(n,) int32 compass sector of the current goal (-1: free play)."""
        return self._view("sector")

    @property
    def heading(self) -> np.ndarray:
        """(n, 2) float32 smoothed velocity in the motion plane, units per step."""
        return self._view("heading")

    @property
    def scale(self) -> np.ndarray:
        """(n,) float32 size of each sprite relative to the footage (billboard size
        and speed both scale with it)."""
        return self._view("scale")

    @property
    def flock_goal(self) -> np.ndarray:
        """(n, 2) float32 last flocking steering vector of each sprite (the
        weighted sum of separation, alignment, cohesion, flee and chase, before
        the walls and clipping); zero for sprites that never flocked."""
        return self._view("flock_goal")

    @property
    def clamps(self) -> np.ndarray:
        """(n,) int64 steps at which the safety net had to push a sprite back into
        the bounds (the wall steering should keep this near zero)."""
        return self._view("clamps")

    @property
    def rng_state(self) -> np.ndarray:
        """(n,) uint64 per-sprite xorshift64* state (read-only view)."""
        return self._view("rng")

    @property
    def mirrored(self) -> np.ndarray:
        """(n,) uint8 whether each sprite's current tile is a mirrored copy."""
        return self._mirrored[self._arrays["sprite"][:self._n]]

    @property
    def stats(self) -> dict:
        """Counters for tests and readouts: steps, sprites, clamps."""
        return {"steps": self.steps, "sprites": self._n,
                "clamps": int(self._arrays["clamps"][:self._n].sum())}

    # ------------------------------------------------------------- settings

    @property
    def identity(self) -> str:
        """Who a played creature is (``"free"``, ``"similar"``, ``"character"``;
        vsprite.sim._identity). Fixed at construction: it picks the tables."""
        return self._identity.mode

    @property
    def temperature(self) -> float:
        """Choice temperature: 0 is greedy; above 0 draws ``exp(-(F-min F)/(sigma*T))``."""
        return self._temperature

    @temperature.setter
    def temperature(self, value: float) -> None:
        value = float(value)
        if not (math.isfinite(value) and value >= 0):
            raise VspriteError(f"temperature must be finite and >= 0, got {value!r}")
        self._temperature = value
        self._params[K.P_SIGMA_T] = self.bundle.sigma * value

    @property
    def novelty(self) -> float:
        """Cost, in units of ``bundle.sigma``, added to a transition back to a tile
        shown within the last ``RECENT_STEPS`` steps (0: off)."""
        return self._novelty

    @novelty.setter
    def novelty(self, value: float) -> None:
        self._novelty = _nonnegative("novelty", value)
        self._params[K.P_NOVELTY] = self.bundle.sigma * self._novelty

    @property
    def last_transitions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The last step's transitions: ``(from, to, cost)``, each (n,), the tile
        each sprite left, the tile it shows now and the edge's ``edge_cost``
        (read-only; tiles of each sprite's own bundle, costs in its own units;
        a sprite that has not stepped shows ``from == to`` and cost 0)."""
        if len(self._bundles) == 1:
            return self._view("came_from"), self._view("sprite"), self._view("cost")
        unscale = (1.0 / self._cost_scale)[self._arrays["bundle_index"][:self._n]]
        cost = _readonly((self._arrays["cost"][:self._n] * unscale).astype(np.float32))
        return (self._to_local(self._view("came_from")), self._to_local(self._view("sprite")),
                cost)

    def record_transitions(self, on: bool = True) -> None:
        """Start (clearing any earlier record) or stop keeping every step's
        :attr:`last_transitions`; while on, :meth:`step` steps one at a time."""
        self._log = [] if on else None

    def transition_log(self) -> dict[str, np.ndarray]:
        """The record since :meth:`record_transitions`: ``from``, ``to`` (int32)
        and ``cost`` (float32), each (steps, n) for the sprites of the last step
        (-1 and NaN for sprites added later)."""
        log = self._log or []
        out = {"from": np.full((len(log), self._n), -1, np.int32),
               "to": np.full((len(log), self._n), -1, np.int32),
               "cost": np.full((len(log), self._n), np.nan, np.float32)}
        for t, (came, went, cost) in enumerate(log):
            m = min(len(came), self._n)
            out["from"][t, :m], out["to"][t, :m], out["cost"][t, :m] = (
                came[:m], went[:m], cost[:m])
        return out

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The tank as two float64 world points ``(lo, hi)``, as they were set.

        Every :attr:`position` (float32) lies inside them exactly: positions are
        kept inside the nearest float32 values on the inner side of each bound,
        so ``lo <= world.position <= hi`` holds however the user compares.
        """
        return self._lo.copy(), self._hi.copy()

    def _default_bounds(self):
        bg = self.bundle.background
        if bg is not None:
            width, height = float(bg.shape[1]), float(bg.shape[0])
        else:
            # 16:9, at least 9 billboards high and room for four turns round.
            height = max(9 * self.body_size, 4 * self._turn_distance())
            width = 16 / 9 * height
        depth = height / 2
        if self.plane == "image":
            if bg is not None:
                # The plate is the tank's front face (z = 0, one world unit per plate
                # pixel, as in the footage); the tank reaches back from it, so a
                # camera lined up with the plate (vsprite.camera_for) sees all of it.
                return (-width / 2, -height / 2, -depth), (width / 2, height / 2, 0.0)
            return (-width / 2, -height / 2, -depth / 2), (width / 2, height / 2, depth / 2)
        camera = self.bundle.meta.get("camera")
        if camera is not None and self.bundle.meta.get("frame_size"):
            return self._footage_floor(camera)
        # A floor: x across, z into the picture, a little headroom in y.
        return (-width / 2, 0.0, -height / 2), (width / 2, depth / 2, height / 2)

    def _footage_floor(self, camera):
        """The floor the footage's camera saw, where its creatures walked.

        Forward distance ``F`` (world ``z = -F``) runs from the picture's bottom
        edge to the farthest sprite the footage shows (``F = focal * depth``);
        across, the width of the picture at the median depth (``depth = 1``).
        Heights up to the camera's.
        """
        width, frame_h = (float(v) for v in self.bundle.meta["frame_size"])
        focal, height = float(camera["focal_px"]), float(camera["height"])
        bottom_gap = max(frame_h - 0.5 - float(camera["horizon_row"]), 1.0)
        near = focal * height / bottom_gap
        depth = self.bundle.depth[np.isfinite(self.bundle.depth)]
        far = focal * float(depth.max()) * 1.05 if depth.size else 2 * near
        far = max(far, near * 1.5)
        return (-width / 2, 0.0, -far), (width / 2, height, -near)

    def set_bounds(self, bounds, wall_margin: float | None = None) -> None:
        """Set the tank ``(lo, hi)`` and the wall margin (default: see class).

        Sprites left outside a smaller tank are moved onto its nearest wall at
        once, on all three axes (and counted in :attr:`clamps`).
        """
        try:
            lo, hi = (np.asarray(b, np.float64).reshape(3) for b in bounds)
        except (ValueError, TypeError):
            raise VspriteError("bounds must be two points (x, y, z): (lo, hi)") from None
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()) or (hi < lo).any():
            raise VspriteError(f"bounds {lo.tolist()} .. {hi.tolist()} are not a finite box")
        self._lo, self._hi = lo, hi
        self._lo32, self._hi32 = _inner_float32(lo, hi)
        plane_lo, plane_hi = self._plane_box()
        if ((plane_hi - plane_lo) <= 0).any():
            raise VspriteError("bounds are flat in the motion plane")
        if hasattr(self, "_arrays") and self._n:
            pos = self._arrays["position"][:self._n]
            inside = np.clip(pos, self._lo32, self._hi32)
            moved = (inside != pos).any(axis=1)
            self._arrays["clamps"][:self._n] += moved
            pos[:] = inside
        p = self._params
        p[K.P_LO_U], p[K.P_LO_V] = plane_lo
        p[K.P_HI_U], p[K.P_HI_V] = plane_hi
        if wall_margin is None:
            wall_margin = min(self._turn_distance(), 0.25 * float((plane_hi - plane_lo).min()))
        self.wall_margin = float(wall_margin)

    def _turn_distance(self) -> float:
        """How far a fast sprite swims while it turns round: the blend-in frames
        and about 25 more."""
        return self.typical_speed * (self.bundle.blend_frames + 25)

    def _plane_box(self):
        """The kernels' wall box in plane coordinates: the float32-inner bounds
        (as float64 values that float32 holds exactly), so a sprite clamped onto
        a wall is stored on the wall, not one rounding step beyond it."""
        lo, hi = self._lo32.astype(np.float64), self._hi32.astype(np.float64)
        if self.plane == "image":
            return lo[:2], hi[:2]
        return np.array([lo[0], -hi[2]]), np.array([hi[0], -lo[2]])

    def to_plane(self, points) -> np.ndarray:
        """World points (..., 3) to motion-plane coordinates (..., 2)."""
        points = np.asarray(points, np.float64)
        if self.plane == "image":
            return points[..., :2].copy()
        return np.stack([points[..., 0], -points[..., 2]], -1)

    def from_plane(self, points, like=None) -> np.ndarray:
        """Motion-plane points (..., 2) to world points (..., 3); the coordinate off
        the plane comes from the world point ``like`` (default: the tank's
        middle, or its floor for the ground plane)."""
        uv = np.asarray(points, np.float64)
        if like is None:
            like = 0.5 * (self._lo + self._hi)
            if self.plane == "ground":
                like[1] = self._lo[1]
        like = np.asarray(like, np.float64)
        out = np.empty(uv.shape[:-1] + (3,))
        if self.plane == "image":
            out[..., 0], out[..., 1], out[..., 2] = uv[..., 0], uv[..., 1], like[2]
        else:
            out[..., 0], out[..., 1], out[..., 2] = uv[..., 0], like[1], -uv[..., 1]
        return out

    def playable_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The plane box ``(lo, hi)`` a sprite's centre can reach while its whole
        body stays inside the tank: the tank less half a body at each wall."""
        lo, hi = self._plane_box()
        half = np.minimum(0.5 * self.body_size, 0.5 * (hi - lo))
        return lo + half, hi - half

    wall_margin = _Setting(K.P_WALL_MARGIN, """
    Distance from a wall at which the steering away from it begins.""")

    @property
    def wall_slide(self) -> bool:
        """Keyboard, mouse and scripted goals slide along walls (default): a wall
        ahead takes away only the goal's part into it, at the edge of
        :meth:`playable_box`, so the creature turns along the wall and slides
        instead of turning back. False: the walls push every goal away (as
        they do for flocking and free play)."""
        return bool(self._params[K.P_SLIDE])

    @wall_slide.setter
    def wall_slide(self, value: bool) -> None:
        self._params[K.P_SLIDE] = 1.0 if value else 0.0

    wall_gain = _Setting(K.P_WALL_GAIN, """
    Weight of the wall term at the wall (1 balances a unit goal there).""")

    wall_look = _Setting(K.P_WALL_LOOK, """
    Walls are felt where a sprite will be this many steps ahead at its
    present heading (default: the blend-in frames plus 15): time to turn.""")

    obstacle_margin = _Setting(K.P_OBST_MARGIN, """
    Distance from an obstacle's rim at which sprites start to avoid it.""")

    obstacle_gain = _Setting(K.P_OBST_GAIN, """
    Weight of the obstacle term at an obstacle's rim.""")

    goal_epsilon = _Setting(K.P_GOAL_EPS, """
    Combined goals shorter than this mean free play.""")

    heading_keep = _Setting(K.P_HEADING_KEEP, """
    Heading smoothing, 0..1 (default 0.8): each step the smoothed
    :attr:`heading` keeps this share of itself and takes the rest from the
    chosen sprite's velocity. The walls look ahead along it, and the trim
    compares the goal with it.""", _fraction)

    heading_trim = _Setting(K.P_TRIM_GAIN, """
    Gain of the heading trim (0 turns it off): how fast the lookup angle
    between two direction tables is corrected so that the mean heading matches
    a goal between the compass directions.""")

    idle_radius = _Setting(K.P_IDLE_R, """
    Mouse control: within this distance of the pointer a sprite idles on
    the free-play table (default: half a billboard).""")

    resume_radius = _Setting(K.P_RESUME_R, """
    Mouse control: an idling sprite steers for the pointer again once it is
    farther than this (default: three quarters of a billboard).""")

    @property
    def flocking(self) -> FlockSettings:
        """The flocking settings (a copy; change them with :meth:`set_flocking`)."""
        return replace(self._flock)

    def set_flocking(self, settings: FlockSettings | None = None, **changes) -> FlockSettings:
        """Change flocking parameters: a whole :class:`FlockSettings` and/or fields
        by name, e.g. ``world.set_flocking(alignment=0.0)``. Returns the new settings."""
        new = replace(settings if settings is not None else self._flock)
        for name, value in changes.items():
            if not hasattr(new, name):
                raise VspriteError(f"unknown flocking setting {name!r}")
            if name == "species":
                setattr(new, name, str(value))
                continue
            setattr(new, name, int(value) if name == "every" and float(value).is_integer()
                    else float(value))
        new.check()
        if new.every != self._flock.every:
            # Spread the sprites evenly over the steps of the new period.
            self._arrays["flock_phase"][:self._n] = np.arange(self._n) % new.every
        self._flock = new
        return replace(new)

    def set_obstacles(self, centers=None, radii=None) -> None:
        """Round obstacles that sprites steer around.

        Parameters
        ----------
        centers : array_like of shape (m, 3)
            World points; only their motion-plane coordinates matter (an obstacle
            is a disc in the plane, extended along the plane's normal).
        radii : array_like of shape (m,)
            Radii in world units. ``None`` or empty removes all obstacles.
        """
        if centers is None or len(centers) == 0:
            self._obstacles = np.zeros((0, 3), np.float32)
            return
        try:
            centers = np.asarray(centers, np.float64).reshape(-1, 3)
            radii = np.broadcast_to(np.asarray(radii, np.float64), (len(centers),))
        except (ValueError, TypeError):
            raise VspriteError("obstacles need centres of shape (m, 3) and m radii") from None
        if not (np.isfinite(centers).all() and np.isfinite(radii).all()) or (radii < 0).any():
            raise VspriteError("obstacles need finite centres and radii >= 0")
        plane = self.to_plane(centers)
        self._obstacles = np.ascontiguousarray(
            np.column_stack([plane, radii]), np.float32)

    @property
    def obstacles(self) -> np.ndarray:
        """(m, 3) obstacles as motion-plane centre (u, v) and radius."""
        return _readonly(self._obstacles)

    # --------------------------------------------------------------- sprites

    def _ids(self, ids) -> np.ndarray:
        """Validated sprite ids (None: all sprites)."""
        if ids is None:
            return np.arange(self._n)
        if isinstance(ids, slice):
            return np.arange(self._n)[ids]
        arr = np.asarray(ids)
        if arr.dtype == bool:
            if arr.shape != (self._n,):
                raise VspriteError(f"a boolean mask of sprites needs {self._n} entries")
            return np.flatnonzero(arr)
        if arr.dtype.kind not in "iu":
            raise VspriteError(f"sprite ids must be integers, got {arr.dtype}")
        arr = arr.reshape(-1).astype(np.int64)
        if arr.size and (arr.min() < 0 or arr.max() >= self._n):
            bad = arr[(arr < 0) | (arr >= self._n)][0]
            raise VspriteError(f"sprite id {bad} is outside 0..{self._n - 1}")
        return arr

    def _tile_indices(self, sprite, count, species) -> np.ndarray:
        """Tile indices of each sprite's own bundle (``species``: (count,) bundle
        indices), range-checked, in the tables' id space."""
        sizes = np.array([b.n_sprites for b in self._bundles], np.int64)
        species = np.broadcast_to(np.asarray(species, np.int64), (count,))
        n_tiles = sizes[species]
        arr = np.asarray(sprite)
        if arr.dtype.kind not in "iu":
            raise VspriteError(f"sprite (tile) indices must be integers, got {arr.dtype}")
        try:
            arr = np.broadcast_to(arr, (count,)).astype(np.int64)
        except ValueError:
            raise VspriteError(f"sprite indices must be one index or {count}") from None
        outside = (arr < 0) | (arr >= n_tiles)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise VspriteError(f"sprite index {arr[k]} is outside the bundle's "
                               f"0..{n_tiles[k] - 1}")
        return (arr + self._tile_base[species]).astype(np.int32)

    def _positions(self, position, count) -> np.ndarray:
        try:
            pos = np.broadcast_to(np.asarray(position, np.float64), (count, 3))
        except ValueError:
            raise VspriteError(f"positions must have shape (3,) or ({count}, 3)") from None
        if not np.isfinite(pos).all():
            raise VspriteError("positions must be finite")
        if ((pos < self._lo - 1e-6) | (pos > self._hi + 1e-6)).any():
            raise VspriteError(f"positions must lie inside the bounds {self._lo.tolist()} .. "
                               f"{self._hi.tolist()}")
        return np.clip(pos.astype(np.float32), self._lo32, self._hi32)

    def _spawn_positions(self, count) -> np.ndarray:
        lo, hi = self._lo.copy(), self._hi.copy()
        inset = np.minimum(self.wall_margin, 0.45 * (hi - lo))
        axes = [0, 1] if self.plane == "image" else [0, 2]
        lo[axes] += inset[axes]
        hi[axes] -= inset[axes]
        pos = self._spawn_rng.uniform(lo, hi, size=(count, 3))
        if self.plane == "ground":
            pos[:, 1] = self._lo[1]
        return np.clip(pos.astype(np.float32), self._lo32, self._hi32)

    def add(self, count: int = 1, position=None, controller="free", sprite=None,
            role="prey", scale=1.0, bundle=None) -> np.ndarray:
        """Add ``count`` sprites; return their ids.

        Parameters
        ----------
        count : int
            How many sprites to add.
        position : array_like of shape (3,) or (count, 3), optional
            World positions inside the bounds. Default: uniform in the tank, off
            the walls (on the floor for a ground-plane bundle), from the world's seed.
        controller : Controller, str or int
            Initial controller of all of them (see :class:`Controller`).
        sprite : int or array_like of int, optional
            Starting sprite (tile) index of their bundle; default: drawn from the
            world's seed.
        role : Role or str
            Flocking role, ``"prey"`` (default) or ``"predator"``.
        scale : float or array_like
            Size relative to the footage; the billboard and the speed scale with it.
        bundle : int or Bundle, optional
            Their species: an index into :attr:`bundles` (default 0, the first),
            or a Bundle, which joins the world's species if it is new (it must
            agree with the first on plane, frame rate, blend-in frames and
            table directions).

        Returns
        -------
        ndarray of int64
            The new sprites' ids (consecutive).
        """
        count = int(count)
        if count < 0:
            raise VspriteError("cannot add a negative number of sprites")
        mode = Controller.parse(controller)
        role = Role.parse(role)
        species = self._bundle_arg(bundle)
        own = self._bundles[species]
        pos = self._spawn_positions(count) if position is None else self._positions(position, count)
        if sprite is None:
            start = (self._spawn_rng.integers(0, own.n_sprites, count)
                     + self._tile_base[species]).astype(np.int32)
        else:
            start = self._tile_indices(sprite, count, species)
        try:
            scale = np.broadcast_to(np.asarray(scale, np.float64), (count,))
        except ValueError:
            raise VspriteError(f"scale must be one value or {count}") from None
        if not np.isfinite(scale).all() or (scale <= 0).any():
            raise VspriteError("scale must be finite and > 0")
        if self._n + count > self._capacity:
            self._allocate(max(self._n + count, 2 * self._capacity))
        ids = np.arange(self._n, self._n + count)
        a = self._arrays
        a["position"][ids] = pos
        a["previous_position"][ids] = pos
        a["sprite"][ids] = start
        a["goal"][ids] = 0
        a["controller"][ids] = int(mode)
        a["role"][ids] = int(role)
        a["blend"][ids] = 0
        a["sector"][ids] = -1
        a["rng"][ids] = K.seed_states(self.seed, ids)
        a["heading"][ids] = self._tables.velocity[start] * scale[:, None]
        a["scale"][ids] = scale
        a["scripted_goal"][ids] = 0
        a["clamps"][ids] = 0
        a["trim"][ids] = 0
        a["flock_goal"][ids] = 0
        a["flock_phase"][ids] = ids % self._flock.every
        a["bundle_index"][ids] = species
        a["came_from"][ids] = start
        a["cost"][ids] = 0
        a["recent"][ids] = -1
        a["streak"][ids] = 0
        a["seen_bits"][ids] = 0
        self._n += count
        self._modes_dirty = True
        return ids

    def set_controller(self, ids, mode) -> None:
        """Switch sprites ``ids`` (None: all) to controller ``mode`` (any time)."""
        ids = self._ids(ids)
        mode = Controller.parse(mode)
        if mode == Controller.FLOCK:
            # No stale flocking goal from an earlier spell: free play until the
            # sprite's first flocking update (within FlockSettings.every steps).
            changed = ids[self._arrays["controller"][ids] != int(mode)]
            self._arrays["flock_goal"][changed] = 0
        self._arrays["controller"][ids] = int(mode)
        self._modes_dirty = True

    def set_role(self, ids, role) -> None:
        """Set the flocking :class:`Role` of sprites ``ids`` (None: all)."""
        ids = self._ids(ids)
        self._arrays["role"][ids] = int(Role.parse(role))
        self._modes_dirty = True

    def set_scale(self, ids, scale) -> None:
        """Set the size (and so the speed) of sprites ``ids`` relative to the footage."""
        ids = self._ids(ids)
        try:
            scale = np.broadcast_to(np.asarray(scale, np.float64), ids.shape)
        except ValueError:
            raise VspriteError(f"scale must be one value or {len(ids)}") from None
        if not np.isfinite(scale).all() or (scale <= 0).any():
            raise VspriteError("scale must be finite and > 0")
        self._arrays["scale"][ids] = scale

    def set_sprite(self, ids, sprite) -> None:
        """Jump sprites ``ids`` to sprite (tile) index ``sprite`` (range-checked)."""
        ids = self._ids(ids)
        self._arrays["sprite"][ids] = self._tile_indices(
            sprite, len(ids), self._arrays["bundle_index"][ids])

    def set_position(self, ids, position) -> None:
        """Move sprites ``ids`` to world ``position`` at once (no interpolation)."""
        ids = self._ids(ids)
        pos = self._positions(position, len(ids))
        self._arrays["position"][ids] = pos
        self._arrays["previous_position"][ids] = pos

    def set_goal(self, ids, goal) -> None:
        """Goal of scripted sprites ``ids`` (None: all), used by every later step.

        Parameters
        ----------
        goal : float, array_like of shape (k,), (k, 2) or (1, 2), or None
            A 0- or 1-D array holds angles in radians (0 = +x, counter-clockwise in
            the motion plane); a 2-D array holds direction vectors (u, v). A NaN
            angle, a zero vector or ``None`` means free play. One angle or one
            vector (shape (1, 2)) is broadcast to all ``ids``.
        """
        ids = self._ids(ids)
        if goal is None:
            vec = np.zeros((len(ids), 2))
        else:
            g = np.asarray(goal, np.float64)
            try:
                if g.ndim == 2:
                    vec = np.broadcast_to(g, (len(ids), 2)).copy()
                else:
                    angles = np.broadcast_to(g.reshape(-1) if g.ndim else g, (len(ids),))
                    vec = np.stack([np.cos(angles), np.sin(angles)], 1)
                    vec[~np.isfinite(angles)] = 0
            except ValueError:
                raise VspriteError(f"goal must be an angle, {len(ids)} angles, or vectors "
                                   f"of shape (1, 2) or ({len(ids)}, 2); got shape "
                                   f"{g.shape}") from None
            if not np.isfinite(vec).all():
                raise VspriteError("goal vectors must be finite (use a zero vector for none)")
            norm = np.linalg.norm(vec, axis=1, keepdims=True)
            vec = np.where(norm > 1e-12, vec / np.maximum(norm, 1e-12), 0.0)
        self._arrays["scripted_goal"][ids] = vec

    def set_keys(self, pressed) -> np.ndarray | None:
        """Keys held now (names or glfw codes, see :func:`keys_to_goal`); returns the
        keyboard goal, which every keyboard-controlled sprite follows."""
        goal = keys_to_goal(pressed)
        self.set_keyboard_goal(goal)
        return goal

    def set_keyboard_goal(self, goal) -> None:
        """The keyboard sprites' goal as a plane vector, or ``None`` for free play."""
        if goal is None:
            self._params[K.P_KEY_U] = self._params[K.P_KEY_V] = 0.0
            self._keys_goal = None
            return
        g = np.asarray(goal, np.float64)
        if g.shape != (2,) or not np.isfinite(g).all():
            raise VspriteError("keyboard goal must be a finite plane vector (u, v)")
        norm = float(np.hypot(*g))
        g = g / norm if norm > 1e-12 else np.zeros(2)
        self._params[K.P_KEY_U], self._params[K.P_KEY_V] = g
        self._keys_goal = g if norm > 1e-12 else None

    @property
    def keyboard_goal(self):
        """The keyboard goal vector, or None (free play)."""
        return None if self._keys_goal is None else self._keys_goal.copy()

    def set_pointer(self, point) -> None:
        """Target of mouse-controlled sprites: a world point on the motion plane
        (projecting the mouse onto the plane is the camera's job), or ``None``
        (no pointer: mouse sprites play freely)."""
        if point is None:
            self._pointer = None
            self._params[K.P_PTR_SET] = 0.0
            return
        point = np.asarray(point, np.float64)
        if point.shape != (3,) or not np.isfinite(point).all():
            raise VspriteError("pointer must be a finite world point (x, y, z)")
        self._pointer = point
        self._params[K.P_PTR_U], self._params[K.P_PTR_V] = self.to_plane(point)
        self._params[K.P_PTR_SET] = 1.0

    @property
    def pointer(self):
        """The mouse target (world point) or None."""
        return None if self._pointer is None else self._pointer.copy()

    def goal_angle(self) -> np.ndarray:
        """(n,) goal angle of the last step in radians, NaN for free play."""
        g = self.goal
        angle = np.arctan2(g[:, 1], g[:, 0])
        angle[(g == 0).all(axis=1)] = np.nan
        return angle

    # ------------------------------------------------------------------ time

    def _prepare(self) -> None:
        """Per-call settings the kernels read: flocking, grid size, who flocks."""
        n = self._n
        p = self._params
        if self._modes_dirty:
            modes = self._arrays["controller"][:n]
            self._any_flock = bool((modes == K.MODE_FLOCK).any())
            self._any_predator = bool((self._arrays["role"][:n] == K.ROLE_PREDATOR).any())
            self._modes_dirty = False
        f = self._flock
        p[K.P_NB_R] = f.neighbour_radius
        p[K.P_SEP_R] = f.separation_radius
        p[K.P_W_SEP] = f.separation
        p[K.P_W_ALI] = f.alignment
        p[K.P_W_COH] = f.cohesion
        p[K.P_FEAR_R] = f.fear_radius
        p[K.P_HUNT_R] = f.hunt_radius
        p[K.P_W_FLEE] = f.flee
        p[K.P_W_CHASE] = f.chase
        p[K.P_FLOCK_EVERY] = f.every
        p[K.P_USE_GRID] = 1.0 if self._any_flock else 0.0
        p[K.P_HAS_PRED] = 1.0 if self._any_predator else 0.0
        p[K.P_APART] = 1.0 if f.species == "apart" and len(self._bundles) > 1 else 0.0
        if not self._any_flock:
            return
        reach = max(f.neighbour_radius, f.separation_radius)
        if self._any_predator:
            reach = max(reach, f.fear_radius, f.hunt_radius)
        extent = np.array([p[K.P_HI_U] - p[K.P_LO_U], p[K.P_HI_V] - p[K.P_LO_V]])
        budget = max(_MIN_CELL_BUDGET, _MAX_CELLS_PER_SPRITE * n)
        cell = max(f.neighbour_radius, math.sqrt(extent.prod() / budget))
        cells = np.maximum(np.ceil(extent / cell), 1).astype(np.int64)
        p[K.P_GRID_U0] = p[K.P_LO_U]
        p[K.P_GRID_V0] = p[K.P_LO_V]
        p[K.P_GRID_INV] = 1.0 / cell
        p[K.P_GRID_GU], p[K.P_GRID_GV] = cells
        p[K.P_GRID_RING] = math.ceil(reach / cell - 1e-9)
        total = int(cells.prod())
        if total != self._grid_cells:
            self._grid = self._grid._replace(cell_start=np.zeros(total + 1, np.int32))
            self._grid_cells = total
        # Strips: per grid row, the first slot of each column and the end.
        if self._grid.strip_start.shape != (cells[1], cells[0] + 1):
            self._grid = self._grid._replace(
                strip_start=np.zeros((cells[1], cells[0] + 1), np.int32))
        # A strip holds 2 * ring + 1 grid rows; zeros (finite) in the slack that
        # the flocking blocks read past a strip's end.
        strip_slots = ((2 * int(p[K.P_GRID_RING]) + 1) * self._capacity
                       + K.STRIP_COPY * int(cells[1]) + K.FLOCK_LANES)
        if not self._any_predator and self._grid.strips.shape[1] < strip_slots:
            self._grid = self._grid._replace(
                strips=np.zeros((K.SNAPSHOT_ROWS, strip_slots), np.float32))

    def step(self, steps: int = 1) -> None:
        """Advance every sprite by ``steps`` simulation steps (frames of the footage).

        The controllers' inputs (keys, pointer, scripted goals) stay as they are
        for all of these steps.
        """
        steps = int(steps)
        if steps <= 0 or self._n == 0:
            self.steps += max(steps, 0)
            return
        if self._log is not None and steps > 1:
            for _ in range(steps):
                self.step(1)
            return
        self._prepare()
        parallel = self._n >= PARALLEL_MIN_SPRITES if self.parallel is None else self.parallel
        # (In a child forked after GNU OpenMP ran, a parallel loop would end the
        # process; the serial drivers give the same bits: vsprite.kernel_threads.)
        if parallel and parallel_safe():
            run_steps_parallel(self.steps, steps, self._n, self._params, self._state,
                                 self._tables, self._obstacles, self._grid,
                                 numba.get_num_threads(), self._memory)
        elif self._params[K.P_USE_GRID] > 0.0:
            run_flocking_steps_serial(self.steps, steps, self._n, self._params, self._state,
                                      self._tables, self._obstacles, self._grid, self._memory)
        else:
            run_steps_serial(self.steps, steps, self._n, self._params, self._state,
                             self._tables, self._obstacles, self._memory)
        self.steps += steps
        if self._log is not None:
            self._log.append(tuple(np.array(a) for a in self.last_transitions))

    def advance(self, dt: float) -> float:
        """Let ``dt`` seconds of display time pass; return the draw interpolation.

        Runs as many fixed steps of ``1 / bundle.fps`` seconds as have accumulated
        (at most ``max_catch_up`` per call, so a stall does not snowball: steps
        beyond it are dropped and counted in :attr:`dropped_steps`) and returns
        the fraction of a step left over, for :meth:`draw_positions`. A single
        hitch (the first frame's kernel compilation, a window being dragged) is
        dropped quietly; when the cap is hit on several calls in a row the
        simulation cannot keep real time, and a warning says so, once.
        """
        dt = float(dt)
        if not (math.isfinite(dt) and dt >= 0):
            raise VspriteError(f"dt must be finite and >= 0, got {dt!r}")
        self._accumulator += dt
        steps = int(self._accumulator / self.step_seconds)
        if steps > self.max_catch_up:
            dropped = steps - self.max_catch_up
            self._capped_calls += 1
            if self._capped_calls == _SUSTAINED_CAPS and not self._warned_slow:
                self._warned_slow = True
                warnings.warn(f"World.advance: {steps} steps were due, max_catch_up is "
                              f"{self.max_catch_up}; dropping {dropped} (the simulation "
                              f"runs slower than real time)", RuntimeWarning, stacklevel=2)
            self.dropped_steps += dropped
            self._accumulator -= dropped * self.step_seconds
            steps = self.max_catch_up
        else:
            self._capped_calls = 0
        self.step(steps)
        self._accumulator = max(self._accumulator - steps * self.step_seconds, 0.0)
        self._alpha = min(self._accumulator / self.step_seconds, 1.0)
        return self._alpha

    def draw_positions(self, alpha: float | None = None, out=None) -> np.ndarray:
        """(n, 3) float32 positions to draw: between the last two steps by ``alpha``
        (default: the fraction returned by the last :meth:`advance`)."""
        alpha = self._alpha if alpha is None else float(alpha)
        prev = self._arrays["previous_position"][:self._n]
        cur = self._arrays["position"][:self._n]
        if out is None:
            out = np.empty((self._n, 3), np.float32)
        np.subtract(cur, prev, out=out)
        out *= np.float32(alpha)
        out += prev
        return out

    def __repr__(self):
        species = f" of {len(self._bundles)} bundles" if len(self._bundles) > 1 else ""
        return (f"<World {self._n} sprites{species}, plane {self.plane}, bounds "
                f"{self._lo.tolist()}..{self._hi.tolist()}>")


def _kernel_tables(bundle: Bundle, directions, direction_cost, value_direction) -> K.Tables:
    """The bundle's tables in the layout the step kernel reads (``_contract.Tables``).

    ``future[n, j, d]`` is the part of ``F^n_d[i->j]`` that depends on the target
    ``j`` only (FORMAT.md): ``direction_cost[d, j] + alpha * value_direction[d, 0, j]``
    for ``n = 0`` and ``alpha * value_direction[d, n-1, j]`` for ``n >= 1``;
    ``free_future[j] = alpha * value_free[j]``. With the direction last, the two
    directions an interpolation needs sit side by side in memory. Last come the
    greedy choice's tables (``_choice.choice_tables``), then half a billboard.
    """
    alpha = np.float64(bundle.alpha)
    value = np.asarray(value_direction, np.float64)                 # (D, L, N)
    future = np.empty((value.shape[1],) + value.shape[2:] + value.shape[:1], np.float32)
    future[0] = (np.asarray(direction_cost, np.float64) + alpha * value[:, 0]).T
    for level in range(1, value.shape[1]):
        future[level] = (alpha * value[:, level - 1]).T
    # Direction lookup: dir_bin[i] is the last direction at or before the start
    # of angle bin i (the last direction for bins before the first one), and
    # dir_inv_gap[d] the inverse angle from direction d to the next one.
    directions = np.asarray(directions, np.float32)
    n_bins = 4096
    starts = np.arange(n_bins) * (2 * np.pi / n_bins)
    dir_bin = np.searchsorted(directions.astype(np.float64), starts, side="right") - 1
    dir_bin[dir_bin < 0] = len(directions) - 1
    gap = np.diff(np.append(directions.astype(np.float64), directions[0] + 2 * np.pi))
    edge_offsets = np.ascontiguousarray(bundle.edge_offsets, np.int64)
    edge_target = np.ascontiguousarray(bundle.edge_target, np.int32)
    edge_cost = np.ascontiguousarray(bundle.edge_cost, np.float32)
    future = np.ascontiguousarray(future)
    free_future = np.ascontiguousarray(alpha * bundle.value_free.astype(np.float64), np.float32)
    choice_w, choice_e, free_best = choice_tables(edge_offsets, edge_target, edge_cost, future,
                                                  free_future)
    return K.Tables(
        velocity=np.ascontiguousarray(bundle.velocity, np.float32),
        edge_offsets=edge_offsets, edge_target=edge_target, edge_cost=edge_cost,
        directions=directions, dir_bin=dir_bin.astype(np.int32),
        dir_inv_gap=(1.0 / gap).astype(np.float64), future=future, free_future=free_future,
        choice_w=choice_w, choice_e=choice_e, free_best=free_best,
        body_half=np.array([0.5 * bundle.tile_size / bundle.tile_scale], np.float64))


def _inner_float32(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The float32 box just inside the float64 box ``lo .. hi``: each bound
    rounded towards the inside, so float32 positions clipped to it compare
    inside ``lo .. hi`` exactly (float32 rounding alone can land a wall
    position one ulp outside)."""
    lo32, hi32 = lo.astype(np.float32), hi.astype(np.float32)
    lo32 = np.where(lo32 < lo, np.nextafter(lo32, np.float32(np.inf)), lo32)
    hi32 = np.where(hi32 > hi, np.nextafter(hi32, np.float32(-np.inf)), hi32)
    # A box thinner than one float32 step keeps a single value.
    return lo32, np.maximum(hi32, lo32)

