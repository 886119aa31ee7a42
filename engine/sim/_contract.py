"""The contract between the World and its numba kernels: names, not positions.

The World hands the kernels four named structures of arrays (numba compiles a
namedtuple's fields to plain locals, at no run-time cost) and one float64 array
of settings indexed by the ``P_*`` constants, so that the kernels keep a stable
signature:

- :class:`State`: every sprite's state, one row per sprite (the World's
  per-sprite arrays, under the same names);
- :class:`Tables`: the bundles' graph and direction tables in the layout the
  step reads (one id space over all bundles: ``World._kernel_tables``);
- :class:`Grid`: the flocking grid and its strips, rebuilt every step
  (``vsprite.sim._grid``);
- :class:`Memory`: the record of the choice and the novelty memory.

The passes over them live in ``_grid`` (the grid and strips), ``_flocking``
(Reynolds goals), ``_choice`` (the greedy choice decided ahead), ``_step`` (goal,
choice and move) and ``_drivers`` (one or more steps, serial or parallel).
"""

from __future__ import annotations

import math
import os
from collections import namedtuple

import numpy as np

# Where numba runs on GNU OpenMP (no TBB: see vsprite.kernel_threads, or the user's
# NUMBA_THREADING_LAYER=omp): its layer makes idle worker threads spin by default. A game
# loop leaves the simulation's parallel regions for its own work (drawing), and on
# a machine whose cores are busy the spinning workers then fight the main thread:
# measured on 2 cores with another process running, a 10,000-sprite step took 30 ms
# instead of 2; and 100,000 sprites stepped between 2 ms of other work per frame
# took 46 ms with OMP_WAIT_POLICY=active against 12 to 17 ms passive (the other
# core busy). Passive waiting costs a wake-up per parallel region (six per step)
# and is never pathological. (Read by libgomp when numba first starts it; an
# explicit setting wins.)
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

# Controller modes (see vsprite.sim.Controller).
MODE_FREE = 0
MODE_KEYBOARD = 1
MODE_MOUSE = 2
MODE_FLOCK = 3
MODE_SCRIPTED = 4

# Flocking roles (see vsprite.sim.Role).
ROLE_PREY = 0
ROLE_PREDATOR = 1

PLANE_IMAGE = 0
PLANE_GROUND = 1

# Indices into the parameter array.
P_SIGMA_T = 0          # sigma * temperature; <= 0 means greedy choice
P_BLEND = 1            # blend_frames N
P_PLANE = 2            # PLANE_IMAGE or PLANE_GROUND
P_HYST = 3             # sector hysteresis, radians
P_LO_U = 4             # world bounds in plane coordinates
P_LO_V = 5
P_HI_U = 6
P_HI_V = 7
P_WALL_MARGIN = 8      # distance from a wall at which steering starts
P_WALL_GAIN = 9        # weight of the wall term at the wall
P_OBST_MARGIN = 10
P_OBST_GAIN = 11
P_GOAL_EPS = 12        # goals shorter than this mean free play
P_KEY_U = 13           # keyboard goal (0, 0 = free play)
P_KEY_V = 14
P_PTR_SET = 15         # 1 when a pointer target is set
P_PTR_U = 16
P_PTR_V = 17
P_IDLE_R = 18          # within this distance of the pointer: free play
P_RESUME_R = 19        # an idling sprite resumes beyond this distance
P_NB_R = 20            # flocking neighbour radius
P_SEP_R = 21           # separation radius
P_W_SEP = 22
P_W_ALI = 23
P_W_COH = 24
P_FEAR_R = 25          # prey flee predators within this radius
P_HUNT_R = 26          # predators chase the nearest prey within this radius
P_W_FLEE = 27
P_W_CHASE = 28
P_HEADING_KEEP = 29    # heading smoothing: h = keep * h + (1 - keep) * v
P_GRID_U0 = 30
P_GRID_V0 = 31
P_GRID_INV = 32        # 1 / cell size
P_GRID_GU = 33         # cells along u
P_GRID_GV = 34         # cells along v
P_GRID_RING = 35       # cells searched on each side
P_USE_GRID = 36        # 1 when the grid was built for this step
P_HAS_PRED = 37        # 1 when some sprite is a predator
P_TRIM_GAIN = 38       # heading trim: radians of trim per radian of error per step
P_FLOCK_EVERY = 39     # a sprite's flocking goal is recomputed every this many steps
P_WALL_LOOK = 40       # walls are felt where the sprite will be this many steps ahead
P_NOVELTY = 41         # cost added to an edge whose target the sprite showed recently
                       # (sigma * World.novelty; 0: off)
P_TRIM_WIDTH = 42      # radians: the heading trim's bound, and "heading at the goal"
                       # (one sector of the bundle's own directions)
P_SLIDE = 43           # 1: player and scripted goals slide along walls (see step_range)
P_RESTART_ANGLE = 44   # a sector change restarts the blend-in only beyond this angle
                       # between the two sectors' directions (radians; 0: always)
P_APART = 45           # 1: species (bundles) align and cohere with their own kind only
N_PARAMS = 46

TWO_PI = 2.0 * math.pi

# Unsigned indices spare numba's wrap-around of negative ones (see _step).
U = np.uint64

STEP_BLOCK = 128       # sprites per block of the step's passes (see step_range)
PLAN_ROWS = 9          # per-sprite entries of the plan between those passes; a
                       # step's scratch row holds the largest out-degree, then
                       # PLAN_ROWS * STEP_BLOCK entries
FLOCK_LANES = 32       # candidates per SIMD block of the flocking sums
STRIP_COPY = 4         # slots per copy when building the strips
GRID_PARALLEL_MIN = 16384  # sprites from which the parallel driver builds the grid in parallel
SNAPSHOT_ROWS = 5      # rows of the grid snapshot and strips: u, v, heading u, v, species


#: Shown tiles each sprite remembers (see ``Memory``): one about every
#: ``RECENT_STRIDE`` steps. A walk that repeats with a period of up to
#: ``RECENT_STEPS * RECENT_STRIDE`` steps comes back to a remembered tile within
#: one period, and pays the novelty penalty there: so no such cycle can play on
#: where the footage offers another way. (Remembering every tile of the last 32
#: steps instead only pushed the cycles' periods beyond 32: measured on the
#: default fish, 15% of steered sprites still cycled, with periods 36 to 119.)
#: The stride is irrational (six times the golden ratio): with a whole stride
#: of 10, a cycle of period 4, 8, 10 or 20 was sampled at the same one or two of
#: its tiles every time, so the penalty fell on one edge of it and the cycle
#: played on (13% of sprites on vtest.avi's mirrored bundle in ``character``
#: mode). Now the sampled phase drifts, and a short cycle is remembered at
#: many of its tiles.
#: ``Memory.seen_bits`` sums the remembered tiles up as one bit each of 64
#: (``tile % 64``), so that most steps test one word instead of the whole list.
RECENT_STEPS = 16
RECENT_STRIDE = 3.0 * (1.0 + 5.0 ** 0.5)   # 6 phi = 9.708...

#: Every sprite's state (the World's per-sprite arrays of the same names):
#: ``position``, ``previous_position`` (n, 3) float32; ``sprite`` (n,) int32, the
#: tile shown, in the tables' id space (all bundles' tiles one after another);
#: ``goal`` (n, 2) float32, the last step's unit goal; ``controller`` and
#: ``role`` (n,) uint8; ``blend`` (n,) int32, the table level the next step
#: uses; ``sector`` (n,) int32, the table direction nearest the goal (-1: free
#: play); ``rng`` (n,) uint64; ``heading`` (n, 2) float32, the smoothed
#: velocity; ``scale`` (n,) float32; ``scripted_goal`` (n, 2) float32;
#: ``clamps`` (n,) int64; ``trim`` (n,) float32, the heading trim;
#: ``flock_goal`` (n, 2) float32; ``flock_phase`` (n,) uint8; ``bundle_index``
#: (n,) uint8, the bundle (species) of each sprite.
State = namedtuple("State", ["position", "previous_position", "sprite", "goal", "controller",
                             "role", "blend", "sector", "rng", "heading", "scale",
                             "scripted_goal", "clamps", "trim", "flock_goal", "flock_phase",
                             "bundle_index"])

#: The tables the step reads (``World._kernel_tables``), tiles of all bundles in
#: one id space: ``velocity`` (N, 2) float32; ``edge_offsets`` (N + 1,) int64,
#: ``edge_target`` (E,) int32, ``edge_cost`` (E,) float32; ``directions`` (D,)
#: float32 table directions, radians ascending; ``dir_bin`` (4096,) int32, the
#: last direction at or before each angle bin, ``dir_inv_gap`` (D,) float64, the
#: inverse angle to the next direction; ``future`` (L, N, D) float32, the
#: per-target part of ``F^n_d`` (FORMAT.md); ``free_future`` (N,) float32;
#: ``choice_w``, ``choice_e``, ``free_best``: the greedy choice decided ahead
#: (``_choice.choice_tables``); ``body_half`` (B,) float64, half a billboard
#: of each bundle at scale 1, world units.
Tables = namedtuple("Tables", ["velocity", "edge_offsets", "edge_target", "edge_cost",
                               "directions", "dir_bin", "dir_inv_gap", "future", "free_future",
                               "choice_w", "choice_e", "free_best", "body_half"])

#: The flocking grid (``vsprite.sim._grid``): ``cell_start`` (cells + 1,) int32,
#: the first slot of each cell; per sprite ``cell_of`` (n,) int32 and
#: ``sprite_flags`` (n,) uint8 (``FLAG_*``); in grid order (slots) ``items``
#: (n,) int32, the sprite ids, ``snapshot`` (SNAPSHOT_ROWS, n + STRIP_COPY)
#: float32, ``snapshot_flags`` (n,) uint8 and ``todo`` (n,) int32, the
#: flocking pass's scratch; the strips: ``strip_start`` (rows, columns + 1)
#: int32 and ``strips`` (SNAPSHOT_ROWS, slots) float32.
Grid = namedtuple("Grid", ["cell_start", "cell_of", "items", "snapshot", "snapshot_flags",
                           "todo", "strip_start", "strips", "sprite_flags"])

#: Per-sprite record of the choice, written by ``step_range``:
#: ``came_from[k]`` and ``cost[k]``, the last transition's source tile and its
#: ``edge_cost``; ``recent[k, s]``, the tile chosen at the last step ``t`` that
#: began a stride (``floor(t / RECENT_STRIDE) > floor((t - 1) / RECENT_STRIDE)``)
#: with ``floor(t / RECENT_STRIDE) % RECENT_STEPS == s`` (-1: none yet), which
#: the novelty penalty reads.
#: ``streak[k]`` counts the revisits of remembered tiles since the walk last
#: turned away from one: the penalty is ``P_NOVELTY * (1 + streak)``, so a cycle
#: whose every way out is dear still breaks, at its cheapest way out, after about
#: as many rounds as that way out costs penalties. One that costs tens of sigma
#: holds for longer than a report window: on vtest.avi's first 300 frames, 2% of
#: the walks at 45 degrees loop 6 frames of one walker, whose only way on turns
#: him back (34 sigma of future cost). Doubling the penalty each round broke that
#: loop but cost heading on most bundles (worst held goal 4.8 -> 6.8 degrees on the
#: whole clip), so the growth stays linear.
Memory = namedtuple("Memory", ["came_from", "cost", "recent", "streak", "seen_bits"])


def seed_states(seed: int, ids: np.ndarray) -> np.ndarray:
    """Independent, never-zero xorshift states for sprites ``ids`` (splitmix64)."""
    with np.errstate(over="ignore"):
        x = (np.uint64(seed & 0xFFFFFFFFFFFFFFFF) * np.uint64(0x9E3779B97F4A7C15)
             + ids.astype(np.uint64) * np.uint64(0xBF58476D1CE4E5B9) + np.uint64(1))
        for _ in range(2):
            x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            x = x ^ (x >> np.uint64(31))
    x[x == 0] = np.uint64(0x2545F4914F6CDD1D)
    return x
