"""Numba kernels that step every sprite of a world at once.

One simulation step is three passes over the sprites:

1. The grid (only when some sprite flocks): ``grid_count``, ``grid_offsets``,
   ``grid_scatter`` sort the sprites into a uniform grid over the motion plane by
   counting sort; ``grid_gather`` stores, slot by slot, a snapshot of every
   sprite's plane position, unit heading, role and flocking phase. Without
   predators, ``strip_bases`` and ``strip_build`` then copy the snapshot into
   strips: strip ``y`` holds grid rows ``y - ring .. y + ring`` interleaved
   column by column, so that all flocking candidates of a sprite in row ``y``
   lie in one contiguous run.
2. ``flock_range`` (only then): the Reynolds flocking goal of the flocking
   sprites whose turn it is (every sprite every ``P_FLOCK_EVERY`` steps,
   staggered), from the snapshot alone, in grid order; the common case (no
   predators) sums over the sprite's strip run in SIMD blocks.
3. ``step_range`` for every sprite, in id order: its goal direction from its
   controller, plus the steering that keeps it off the walls and obstacles; the
   blend-in bookkeeping; the choice of its next sprite from the direction tables
   (FORMAT.md, "How the runtime uses the tables"; the greedy choice comes
   decided ahead from ``choice_tables``, built with the world); and the move.

A sprite reads other sprites only through the grid's snapshot and writes only its
own state, so the result does not depend on the thread count or the loop order:
the parallel driver (``prange``) and the serial one give identical trajectories
(every layout, the strips included, is the same for any number of chunks).
Small worlds use the serial driver, since starting a parallel loop costs more
than stepping a few thousand sprites.

All settings travel in one float64 array, indexed by the ``P_*`` constants below,
so that the kernels keep a stable signature.

Speed (notes for whoever changes these kernels; measured on the project's 2-core
machine at 100,000 flocking sprites): the kernels are bound by instructions and
their latency, not by memory. What mattered: unsigned indices (``_U``; numba
wraps negative signed indices round at every access, a quarter of all
instructions), the step split into passes over blocks of sprites, no branch that
varies from sprite to sprite, loops of a fixed length where the compiler should
use SIMD (it will not vectorise loops of a few iterations), and no store
followed at once by a wider load of the same bytes (a stalled store forward).
What did not: finer grid cells (fewer candidates, more rows), a branch-free
prefilter of the candidates, vector blocks per grid row.
"""

from __future__ import annotations

import math
import os
from collections import namedtuple

import numpy as np
from numba import njit, prange

# Numba's OpenMP threading layer makes idle worker threads spin by default. A game
# loop leaves the simulation's parallel regions for its own work (drawing), and on
# a machine whose cores are busy the spinning workers then fight the main thread:
# measured on 2 cores with another process running, a 10,000-sprite step took 30 ms
# instead of 2; and 100,000 sprites stepped between 2 ms of other work per frame
# took 46 ms with OMP_WAIT_POLICY=active against 12 to 17 ms passive (the other
# core busy). Passive waiting costs a wake-up per parallel region (six per step)
# and is never pathological. (Read by libgomp when numba first starts it; an
# explicit setting wins.)
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

# Controller modes (see engine.sim.Controller).
MODE_FREE = 0
MODE_KEYBOARD = 1
MODE_MOUSE = 2
MODE_FLOCK = 3
MODE_SCRIPTED = 4

# Flocking roles (see engine.sim.Role).
ROLE_PREY = 0
ROLE_PREDATOR = 1

PLANE_IMAGE = 0
PLANE_GROUND = 1

# Indices into the parameter array.
P_ALPHA = 0            # discount of the tables
P_SIGMA_T = 1          # sigma * temperature; <= 0 means greedy choice
P_BLEND = 2            # blend_frames N
P_PLANE = 3            # PLANE_IMAGE or PLANE_GROUND
P_HYST = 4             # sector hysteresis, radians
P_LO_U = 5             # world bounds in plane coordinates
P_LO_V = 6
P_HI_U = 7
P_HI_V = 8
P_WALL_MARGIN = 9      # distance from a wall at which steering starts
P_WALL_GAIN = 10       # weight of the wall term at the wall
P_OBST_MARGIN = 11
P_OBST_GAIN = 12
P_GOAL_EPS = 13        # goals shorter than this mean free play
P_KEY_U = 14           # keyboard goal (0, 0 = free play)
P_KEY_V = 15
P_PTR_SET = 16         # 1 when a pointer target is set
P_PTR_U = 17
P_PTR_V = 18
P_IDLE_R = 19          # within this distance of the pointer: free play
P_RESUME_R = 20        # an idling sprite resumes beyond this distance
P_NB_R = 21            # flocking neighbour radius
P_SEP_R = 22           # separation radius
P_W_SEP = 23
P_W_ALI = 24
P_W_COH = 25
P_FEAR_R = 26          # prey flee predators within this radius
P_HUNT_R = 27          # predators chase the nearest prey within this radius
P_W_FLEE = 28
P_W_CHASE = 29
P_HEADING_KEEP = 30    # heading smoothing: h = keep * h + (1 - keep) * v
P_GRID_U0 = 31
P_GRID_V0 = 32
P_GRID_INV = 33        # 1 / cell size
P_GRID_GU = 34         # cells along u
P_GRID_GV = 35         # cells along v
P_GRID_RING = 36       # cells searched on each side
P_USE_GRID = 37        # 1 when the grid was built for this step
P_HAS_PRED = 38        # 1 when some sprite is a predator
P_TRIM_GAIN = 39       # heading trim: radians of trim per radian of error per step
P_FLOCK_EVERY = 40     # a sprite's flocking goal is recomputed every this many steps
P_WALL_LOOK = 41       # walls are felt where the sprite will be this many steps ahead
P_NOVELTY = 42         # cost added to an edge whose target the sprite showed recently
                       # (sigma * World.novelty; 0: off)
P_TRIM_WIDTH = 43      # radians: the heading trim's bound, and "heading at the goal"
                       # (one sector of the bundle's own directions)
P_BODY_HALF = 44       # half a billboard, world units at scale 1
P_SLIDE = 45           # 1: player and scripted goals slide along walls (see step_range)
P_RESTART_ANGLE = 46   # a sector change restarts the blend-in only beyond this angle
                       # between the two sectors' directions (radians; 0: always)
N_PARAMS = 47

_TWO_PI = 2.0 * math.pi

# Unsigned indices spare numba's wrap-around of negative ones (see step_range).
_U = np.uint64

STEP_BLOCK = 128       # sprites per block of the step's passes (see step_range)
PLAN_ROWS = 9          # per-sprite entries of the plan between those passes; a
                       # step's scratch row holds the largest out-degree, then
                       # PLAN_ROWS * STEP_BLOCK entries
FLOCK_LANES = 32       # candidates per SIMD block of the flocking sums
STRIP_COPY = 4         # slots per copy when building the strips
GRID_PARALLEL_MIN = 16384  # sprites from which the parallel driver builds the grid in parallel


#: Shown tiles each sprite remembers (see ``Memory``): one every
#: ``RECENT_STRIDE`` steps. A walk that repeats with a period of up to
#: ``RECENT_STEPS * RECENT_STRIDE`` steps comes back to a remembered tile within
#: one period, and pays the novelty penalty there: so no such cycle can play on
#: where the footage offers another way. (Remembering every tile of the last 32
#: steps instead only pushed the cycles' periods beyond 32: measured on the
#: default fish, 15% of steered sprites still cycled, with periods 36 to 119.)
#: ``Memory.seen_bits`` sums the remembered tiles up as one bit each of 64
#: (``tile % 64``), so that most steps test one word instead of the whole list.
RECENT_STEPS = 16
RECENT_STRIDE = 10

#: Per-sprite record of the choice, written by ``step_range``:
#: ``came_from[k]`` and ``cost[k]``, the last transition's source tile and its
#: ``edge_cost``; ``recent[k, s]``, the tile chosen at the last step ``t`` with
#: ``t % RECENT_STRIDE == 0`` and ``(t // RECENT_STRIDE) % RECENT_STEPS == s``
#: (-1: none yet), which the novelty penalty reads.
#: ``streak[k]`` counts the revisits of remembered tiles since the walk last
#: turned away from one: the penalty is ``P_NOVELTY * (1 + streak)``, so a cycle
#: whose every way out is dear still breaks, at its cheapest way out, within a
#: few rounds.
Memory = namedtuple("Memory", ["came_from", "cost", "recent", "streak", "seen_bits"])


# --------------------------------------------------------------------------- RNG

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


# ------------------------------------------------------------------ small helpers

@njit(cache=True)
def _wrap(angle):
    """Angle in [-pi, pi)."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


@njit(cache=True)
def _cell(x, origin, inv, count):
    """Grid cell index of coordinate ``x``, clamped to ``0..count-1`` (NaN goes to 0)."""
    c = (x - origin) * inv
    if c > 0.0:
        if c < count:
            return int(c)
        return count - 1
    return 0


# ------------------------------------------------------------------------- grid

FLAG_PREDATOR = 1      # grid_flags bit: the sprite is a predator
FLAG_FLOCKS = 2        # grid_flags bit: the sprite's controller is flocking
FLAG_PHASE_SHIFT = 2   # grid_flags bits 2..7: the sprite's flocking phase


@njit(cache=True)
def grid_count(start, stop, pos, role, mode, flock_phase, params, cell_of, sprite_flags,
               counts):
    """Cells of sprites ``start..stop-1`` into ``cell_of`` and their flags (role,
    flocking, phase: see ``FLAG_*``) into ``sprite_flags``; their histogram into
    ``counts`` (one row of per-chunk counts)."""
    image = params[P_PLANE] == PLANE_IMAGE
    u0 = params[P_GRID_U0]
    v0 = params[P_GRID_V0]
    inv = params[P_GRID_INV]
    gu = int(params[P_GRID_GU])
    gv = int(params[P_GRID_GV])
    counts[:] = 0
    for k in range(_U(start), _U(stop)):
        v = pos[k, 1] if image else -pos[k, 2]
        c = _U(_cell(v, v0, inv, gv) * gu + _cell(pos[k, 0], u0, inv, gu))
        cell_of[k] = c
        counts[c] += 1
        flags = FLAG_PREDATOR if role[k] == ROLE_PREDATOR else 0
        flags |= FLAG_FLOCKS if mode[k] == MODE_FLOCK else 0
        sprite_flags[k] = flags | (flock_phase[k] << FLAG_PHASE_SHIFT)


@njit(cache=True)
def grid_offsets(counts, cell_start):
    """Turn per-chunk cell counts into each chunk's first slot per cell, so that
    within a cell the sprites follow chunk order, hence id order (the same
    layout whatever the number of chunks); fill ``cell_start``."""
    n_chunks, n_cells = counts.shape
    running = 0
    for c in range(n_cells):
        cell_start[c] = running
        for q in range(n_chunks):
            count = counts[q, c]
            counts[q, c] = running
            running += count
    cell_start[n_cells] = running


@njit(cache=True)
def grid_scatter(start, stop, cell_of, cursor, items):
    """Place sprites ``start..stop-1`` at their slots (``cursor``: this chunk's next
    slot per cell): their ids into ``items``."""
    for k in range(_U(start), _U(stop)):
        c = _U(cell_of[k])
        s = _U(cursor[c])
        cursor[c] = s + _U(1)
        items[s] = k


@njit(cache=True)
def grid_gather(start, stop, pos, heading, sprite_flags, params, items, grid_data,
                grid_flags):
    """The snapshot of the sprites in grid slots ``start..stop-1``: plane u, v and
    unit heading u, v (the rows of ``grid_data``, each contiguous in grid order),
    and their flags in ``grid_flags``.

    Done slot by slot after the ids are placed, rather than while placing them:
    reads from scattered sprites overlap one another, where scattered writes
    into four rows would each fetch a cache line first."""
    image = params[P_PLANE] == PLANE_IMAGE
    for s in range(_U(start), _U(stop)):
        k = _U(items[s])
        hu = heading[k, 0]
        hv = heading[k, 1]
        norm = math.sqrt(hu * hu + hv * hv)
        inv = 1.0 / norm if norm > 1e-9 else 0.0
        grid_data[0, s] = pos[k, 0]
        grid_data[1, s] = pos[k, 1] if image else -pos[k, 2]
        grid_data[2, s] = hu * inv
        grid_data[3, s] = hv * inv
        grid_flags[s] = sprite_flags[k]


@njit(cache=True)
def strip_bases(cell_start, params, strip_start):
    """First slot of each strip (``strip_start[y, 0]``); returns their total length.

    Strip ``y`` holds, column by column, the cells of grid rows ``y - ring`` to
    ``y + ring``: so every sprite of row ``y`` finds all its flocking candidates,
    between two columns, in one run of strip ``y`` (see ``flock_range``). Each
    strip is followed by ``STRIP_COPY`` spare slots (see ``strip_build``).
    """
    g_nu = int(params[P_GRID_GU])
    g_nv = int(params[P_GRID_GV])
    ring = int(params[P_GRID_RING])
    total = 0
    for y in range(g_nv):
        strip_start[y, 0] = total
        lo = max(y - ring, 0)
        hi = min(y + ring + 1, g_nv)
        total += cell_start[hi * g_nu] - cell_start[lo * g_nu] + STRIP_COPY
    return total


@njit(cache=True)
def strip_build(y_start, y_stop, cell_start, grid_data, params, strip_start, strip_data):
    """Strips ``y_start..y_stop-1`` (see ``strip_bases``, which must run first):
    the snapshot rows copied column by column, and ``strip_start[y, x]`` the
    first slot of column ``x`` (``x = columns`` ends the strip).

    A cell is copied ``STRIP_COPY`` slots at a time, past its end if shorter
    (the next cell's copy overwrites the excess; the last one spills into the
    strip's spare slots): a loop of a fixed length, where one that ran for
    each cell's own few sprites would mispredict its exit at every cell.
    ``grid_data`` has ``STRIP_COPY`` columns of slack to read past its end.
    """
    g_nu = int(params[P_GRID_GU])
    g_nv = int(params[P_GRID_GV])
    ring = int(params[P_GRID_RING])
    chunk = _U(STRIP_COPY)
    for y in range(y_start, y_stop):
        lo = max(y - ring, 0)
        hi = min(y + ring + 1, g_nv)
        out = _U(strip_start[y, 0])
        for x in range(g_nu):
            strip_start[y, x] = out
            for yy in range(lo, hi):
                c = _U(yy * g_nu + x)
                src = _U(cell_start[c])
                length = _U(cell_start[c + _U(1)]) - src
                done = _U(0)
                while True:
                    for l in range(STRIP_COPY):
                        o = out + done + _U(l)
                        i = src + done + _U(l)
                        strip_data[0, o] = grid_data[0, i]
                        strip_data[1, o] = grid_data[1, i]
                        strip_data[2, o] = grid_data[2, i]
                        strip_data[3, o] = grid_data[3, i]
                    done += chunk
                    if done >= length:
                        break
                out += length
        strip_start[y, g_nu] = out


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract", "arcp", "nsz"})
def flock_range(start, stop, step, params, cell_start, items, grid_data, grid_flags,
                todo, strip_start, strip_data, flock_goal):
    """Reynolds flocking goals of the flocking sprites in grid slots ``start..stop-1``.

    Reads only the grid snapshot and writes ``flock_goal[k]`` (the sum of the
    weighted terms, in the motion plane) of each sprite ``k`` whose turn it is at
    simulation step ``step``: sprite k's goal is recomputed when
    ``step % every == flock_phase[k]`` (the phase travels in ``grid_flags``), so
    the work is spread evenly over the steps. In grid order, a sprite's
    neighbours are near in memory. ``todo[start:stop]`` is scratch. Without
    predators the candidates come from the strips (``strip_bases``), which
    must have been built for this step; with predators, from the grid's rows.

    The loops are written out flat on purpose: numba passes arrays to a called
    function with an atomic reference-count increment and decrement each, which,
    once per sprite, would cost more than the work. Floating-point sums may be
    reordered (``fastmath`` without the no-NaN and no-infinity assumptions); the
    result stays deterministic. ``error_model="numpy"`` drops numba's
    zero-division checks (the divisions here cannot divide by zero, or divide
    by an infinity on purpose).
    """
    g_u0 = params[P_GRID_U0]
    g_v0 = params[P_GRID_V0]
    g_inv = params[P_GRID_INV]
    g_cell = 1.0 / g_inv
    g_nu = int(params[P_GRID_GU])
    g_nv = int(params[P_GRID_GV])
    ring = int(params[P_GRID_RING])
    nb_r = params[P_NB_R]
    sep_r = params[P_SEP_R]
    nb2 = nb_r * nb_r
    sep2 = sep_r * sep_r
    fear_r = params[P_FEAR_R]
    fear2 = fear_r * fear_r
    hunt2 = params[P_HUNT_R] * params[P_HUNT_R]
    has_pred = params[P_HAS_PRED] > 0.0
    reach2 = max(nb2, sep2)
    if has_pred:
        reach2 = max(reach2, fear2, hunt2)
    # Separation law: the offset times (sep2 - d^2) / (d^2 + sep_eps). Its size
    # d (s^2 - d^2) / (d^2 + 0.05 s^2) is largest near d = 0.2 s, about 2.1 s,
    # so sep_scale brings one neighbour's push to at most about 1.
    sep_eps = 0.05 * sep2
    sep_scale = 1.0 / (2.1 * sep_r) if sep_r > 0.0 else 0.0
    f32_zero = np.float32(0.0)
    f32_one = np.float32(1.0)
    f32_tiny = np.float32(1e-12)
    nb2_32 = np.float32(nb2)
    sep2_32 = np.float32(sep2)
    sep_eps_32 = np.float32(max(sep_eps, 1e-12))
    g_pu = grid_data[0]
    g_pv = grid_data[1]
    g_hu = grid_data[2]
    g_hv = grid_data[3]
    # Candidate runs of one sprite: first and last slot + 1, one grid row each.
    runs = np.empty((2 * ring + 1, 2), np.int64)
    # The strips (see strip_bases), read in blocks that may run past a strip's
    # end by up to FLOCK_LANES - 1 slots (strip_data has that slack).
    reach = math.sqrt(reach2)
    lanes = _U(FLOCK_LANES)
    st_u = strip_data[0]
    st_v = strip_data[1]
    st_hu = strip_data[2]
    st_hv = strip_data[3]
    far = np.float32(1e30)

    # The sprites whose turn it is, gathered first without a branch (in grid
    # order their phases alternate at random, and a mispredicted branch per
    # slot would cost as much as the gathering).
    every = max(int(params[P_FLOCK_EVERY]), 1)
    wanted = FLAG_FLOCKS | ((step % every) << FLAG_PHASE_SHIFT)
    n_todo = _U(start)
    for s_ in range(_U(start), _U(stop)):
        todo[n_todo] = s_
        n_todo += _U(1) if (grid_flags[s_] & ~FLAG_PREDATOR) == wanted else _U(0)

    for t_ in range(_U(start), n_todo):
        s_ = _U(todo[t_])
        flags = grid_flags[s_]
        k = _U(items[s_])
        rk = ROLE_PREDATOR if (flags & FLAG_PREDATOR) != 0 else ROLE_PREY
        pu32 = g_pu[s_]
        pv32 = g_pv[s_]
        pu = float(pu32)
        pv = float(pv32)
        # Reynolds flocking from the grid snapshot, plus flee or chase.
        cv = _cell(pv, g_v0, g_inv, g_nv)
        # float32 accumulators: exact enough for a steering direction.
        sep_u = f32_zero
        sep_v = f32_zero
        ali_u = f32_zero
        ali_v = f32_zero
        coh_u = f32_zero
        coh_v = f32_zero
        count = f32_zero
        coincident = f32_zero
        flee_u = 0.0
        flee_v = 0.0
        best2 = hunt2
        best_u = 0.0
        best_v = 0.0
        found = False
        if not has_pred:
            # The common case: no branch on the distances (a mispredicted branch
            # per candidate costs more than all the arithmetic), in float32, and
            # in SIMD. The sprite's strip holds all its candidates in one run
            # (the columns in reach of all its grid rows), so the sums run in
            # whole blocks of FLOCK_LANES candidates, the tail masked: the
            # compiler turns a loop of a known length into vector instructions,
            # where the rows' runs of a few candidates each were too short for
            # its vector loops. The sprite itself is in range (d = 0): it adds
            # to the count and alignment only, and is taken out below.
            x_lo = _cell(pu - reach, g_u0, g_inv, g_nu)
            x_hi = _cell(pu + reach, g_u0, g_inv, g_nu)
            s0 = _U(strip_start[cv, x_lo])
            s1 = _U(strip_start[cv, x_hi + 1])
            for b0 in range(s0, s1, lanes):
                for l in range(FLOCK_LANES):
                    s = b0 + _U(l)
                    ndu = pu32 - st_u[s]
                    ndv = pv32 - st_v[s]
                    nd2 = ndu * ndu + ndv * ndv
                    nd2 = nd2 if s < s1 else far
                    inside = f32_one if nd2 < nb2_32 else f32_zero
                    count += inside
                    ali_u += inside * st_hu[s]
                    ali_v += inside * st_hv[s]
                    coh_u -= inside * ndu
                    coh_v -= inside * ndv
                    # Separation (sep2 - d^2) / (d^2 + eps): strongest close
                    # by, zero at the separation radius, no square root.
                    push = max(sep2_32 - nd2, f32_zero) / (nd2 + sep_eps_32)
                    sep_u += ndu * push
                    sep_v += ndv * push
                    coincident += f32_one if nd2 < f32_tiny else f32_zero
        else:
            # Cells of one grid row are contiguous in grid order, so each row
            # in reach is one run of candidates.
            n_runs = 0
            for yc in range(max(cv - ring, 0), min(cv + ring + 1, g_nv)):
                y0 = g_v0 + yc * g_cell
                dy = max(y0 - pv, pv - y0 - g_cell, 0.0)
                half = math.sqrt(max(reach2 - dy * dy, 0.0))
                x_lo = _cell(pu - half, g_u0, g_inv, g_nu)
                x_hi = _cell(pu + half, g_u0, g_inv, g_nu)
                s0 = cell_start[_U(yc * g_nu + x_lo)]
                s1 = cell_start[_U(yc * g_nu + x_hi + 1)]
                runs[n_runs, 0] = s0
                runs[n_runs, 1] = s1 if dy * dy < reach2 else s0
                n_runs += 1
            for r in range(n_runs):
                for s in range(_U(runs[r, 0]), _U(runs[r, 1])):
                    ndu = pu32 - g_pu[s]
                    ndv = pv32 - g_pv[s]
                    nd2 = ndu * ndu + ndv * ndv
                    if nd2 >= reach2:
                        continue
                    j = _U(items[s])
                    if j == k:
                        continue
                    rj = ROLE_PREDATOR if (grid_flags[s] & FLAG_PREDATOR) != 0 else ROLE_PREY
                    if rk == ROLE_PREDATOR and rj == ROLE_PREY:
                        if nd2 < best2:
                            best2 = nd2
                            best_u = -ndu
                            best_v = -ndv
                            found = True
                        continue
                    if rk == ROLE_PREY and rj == ROLE_PREDATOR:
                        if nd2 < fear2:
                            d = math.sqrt(nd2)
                            if d > 1e-6:
                                fear_w = (1.0 - d / fear_r) / d
                                flee_u += ndu * fear_w
                                flee_v += ndv * fear_w
                        continue
                    if nd2 >= nb2:
                        continue
                    count += f32_one
                    ali_u += g_hu[s]
                    ali_v += g_hv[s]
                    coh_u -= ndu
                    coh_v -= ndv
                    if nd2 < sep2_32:
                        push = (sep2_32 - nd2) / (nd2 + sep_eps_32)
                        sep_u += ndu * push
                        sep_v += ndv * push
        sep_u *= np.float32(sep_scale)  # at most about 1 per neighbour
        sep_v *= np.float32(sep_scale)
        if not has_pred:
            # Take the sprite itself out (grid slot s_ is its own).
            count -= f32_one
            ali_u -= g_hu[s_]
            ali_v -= g_hv[s_]
            if coincident > 1.5:
                # Other sprites exactly here (spawned together, so in this very
                # cell): push apart along a direction fixed by each pair, the
                # two of a pair opposite ways.
                c = cv * g_nu + _cell(pu, g_u0, g_inv, g_nu)
                me = np.int64(k)
                for s in range(cell_start[c], cell_start[c + 1]):
                    j = np.int64(items[s])
                    if j != me and g_pu[s] == pu32 and g_pv[s] == pv32:
                        lo = min(j, me)
                        hi = max(j, me)
                        angle = ((lo * 2654435761 + hi * 40503) % 4096) * (_TWO_PI / 4096)
                        sign = 1.0 if me == lo else -1.0
                        sep_u += np.float32(sign * math.cos(angle))
                        sep_v += np.float32(sign * math.sin(angle))
        gu = params[P_W_SEP] * sep_u
        gv = params[P_W_SEP] * sep_v
        if count > 0.5:
            gu += params[P_W_ALI] * ali_u / count + params[P_W_COH] * coh_u / (count * nb_r)
            gv += params[P_W_ALI] * ali_v / count + params[P_W_COH] * coh_v / (count * nb_r)
        if has_pred:
            if rk == ROLE_PREY:
                gu += params[P_W_FLEE] * flee_u
                gv += params[P_W_FLEE] * flee_v
            elif found:
                d = math.sqrt(best2)
                if d > 1e-6:
                    gu += params[P_W_CHASE] * best_u / d
                    gv += params[P_W_CHASE] * best_v / d
        flock_goal[k, 0] = gu
        flock_goal[k, 1] = gv


# ------------------------------------------------------------- choice tables

CHOICE_SEGMENTS = 3    # segments of w per (level, sprite, direction) in the choice table


@njit(cache=True)
def choice_tables(edge_offsets, edge_target, edge_cost, future, free_future):
    """The greedy choice, decided ahead for every (level, sprite, direction).

    With ``b = a + 1`` (cyclically), the future cost of out-edge ``e`` of sprite
    ``i`` at level ``n`` and weight ``w`` is ``F_e(w) = c_e + (1 - w) A_e + w B_e``
    (``A``, ``B``: ``future[n, target, a]`` and ``[.., b]``), a line in ``w``, so the
    cheapest edge as ``w`` runs from 0 to 1 is the lower envelope of a few lines:
    a few segments. Returns

    - ``choice_w[n, i, a, :]``: the weights at which the envelope's segments end
      (2.0 past the last);
    - ``choice_e[n, i, a, :]``: as offsets from the sprite's first edge, the
      cheapest edge at ``w = 0`` exactly, at ``w = 1`` exactly, then of each
      segment, then the number of segments (0: more than ``CHOICE_SEGMENTS``, or
      more than 255 edges; the step then compares the edges itself);
    - ``free_best[i]``: the cheapest edge in free play (an edge index).

    Equal costs go to the first edge, as in the step's own loop; only a weight
    within rounding of a segment's end may pick the other of two edges that are
    then equally cheap.
    """
    n_levels, n_sprites, n_dir = future.shape
    choice_w = np.full((n_levels, n_sprites, n_dir, CHOICE_SEGMENTS - 1), 2.0, np.float32)
    choice_e = np.zeros((n_levels, n_sprites, n_dir, CHOICE_SEGMENTS + 3), np.uint8)
    free_best = np.empty(n_sprites, np.int64)
    alpha = np.empty(max(np.max(np.diff(edge_offsets)), 1), np.float64)
    beta = np.empty_like(alpha)
    at_one = np.empty_like(alpha)
    for i in range(n_sprites):
        e0 = edge_offsets[i]
        m = edge_offsets[i + 1] - e0
        best = e0
        best_f = np.inf
        for e in range(e0, e0 + m):
            f = edge_cost[e] + free_future[edge_target[e]]
            if f < best_f:
                best_f = f
                best = e
        free_best[i] = best
        if m > 255:
            continue  # (segment counts stay 0)
        for level in range(n_levels):
            for a in range(n_dir):
                b = a + 1 if a + 1 < n_dir else 0
                for q in range(m):
                    j = edge_target[e0 + q]
                    c = np.float64(edge_cost[e0 + q])
                    alpha[q] = c + np.float64(future[level, j, a])   # F at w = 0
                    at_one[q] = c + np.float64(future[level, j, b])  # F at w = 1
                    beta[q] = at_one[q] - alpha[q]
                # At w = 0 and w = 1 exactly: the first of the cheapest.
                q0 = 0
                q1 = 0
                for q in range(1, m):
                    if alpha[q] < alpha[q0]:
                        q0 = q
                    if at_one[q] < at_one[q1]:
                        q1 = q
                choice_e[level, i, a, 0] = q0
                choice_e[level, i, a, 1] = q1
                # Just past w = 0: the lowest line, then the one falling fastest,
                # then the first.
                cur = 0
                for q in range(1, m):
                    if (alpha[q] < alpha[cur]
                            or (alpha[q] == alpha[cur] and beta[q] < beta[cur])):
                        cur = q
                choice_e[level, i, a, 2] = cur
                n_seg = 1
                w_cur = 0.0
                while True:
                    # The next line to cross below the current one, before w = 1.
                    nxt = -1
                    w_next = 1.0
                    for q in range(m):
                        if beta[q] < beta[cur]:
                            wx = max((alpha[q] - alpha[cur]) / (beta[cur] - beta[q]), w_cur)
                            if wx < w_next or (nxt >= 0 and wx == w_next
                                               and beta[q] < beta[nxt]):
                                w_next = wx
                                nxt = q
                    if nxt < 0:
                        break
                    if n_seg == CHOICE_SEGMENTS:
                        n_seg = 0  # too many: the step compares the edges itself
                        break
                    choice_w[level, i, a, n_seg - 1] = w_next
                    choice_e[level, i, a, 2 + n_seg] = nxt
                    n_seg += 1
                    cur = nxt
                    w_cur = w_next
                choice_e[level, i, a, CHOICE_SEGMENTS + 2] = n_seg
    return choice_w, choice_e, free_best


# ----------------------------------------------------------------- the step

@njit(cache=True)
def _atan2(y, x):
    """``atan2(y, x)`` to about 2e-4 radians, several times faster than libm's.

    The heading trim corrects any small error in the table lookup anyway. Written
    with selects and no early return, so that it compiles without branches: the
    quadrant of a goal is anybody's guess, and a mispredicted branch costs more
    than the whole polynomial. ``atan2(0, 0)`` is 0.
    """
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    a = min(ax, ay) / (big if big > 0.0 else 1.0)
    s = a * a
    r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a
    r = 0.5 * math.pi - r if ay > ax else r
    r = math.pi - r if x < 0.0 else r
    return -r if y < 0.0 else r


@njit(cache=True)
def _xorshift(x):
    """One xorshift64* step: (new state, uniform number in [0, 1))."""
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    r = float((x * np.uint64(0x2545F4914F6CDD1D)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return x, r


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "afn"})
def step_range(start, stop, params, pos, prev, sprite, goal, mode, blend, sector, rng,
               heading, scale, script_goal, clamps, trim, velocity, edge_offsets,
               edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
               free_future, choice_w, choice_e, free_best, obstacles, flock_goal, scratch,
               memory, step):
    """One step (simulation step ``step``) of sprites ``start..stop-1``.

    Per sprite: the goal from its controller (flocking goals come ready from
    ``flock_goal``) plus wall and obstacle steering; the blend-in bookkeeping; the
    choice of the next sprite; the move. ``scratch`` holds at least the largest
    out-degree plus ``PLAN_ROWS * STEP_BLOCK`` entries.

    How it is fast (at 100,000 sprites it went from 80 to about 50 ns per sprite):

    - Flat loops: numba passes arrays to a called function with an atomic
      reference-count increment and decrement each, which, once per sprite,
      would cost more than the step itself.
    - Unsigned indices (``_U``): numba wraps a negative signed index round, a
      test and an addition on every array access, which made most of the
      instructions here. Sprite ids, tiles, edges and directions are never
      negative.
    - Passes over blocks of sprites (goal; angle; table lookup; choice and
      move), with a per-sprite plan in ``scratch`` between them: each pass is a
      short chain of dependent steps, so the processor overlaps several sprites,
      where the whole step for one sprite is one long chain (goal, angle,
      table, edges, choice, velocity, position) that it could not.
    - Selects instead of branches where the outcome varies from sprite to
      sprite (clip the goal, heading at the goal, the cheapest edge so far).
    - The greedy choice read from ``choice_tables`` (a few weights and edges per
      level, sprite and direction) instead of comparing every out-edge; the
      edges are compared only for a temperature above 0 and for the few
      tables whose envelope has more than ``CHOICE_SEGMENTS`` segments.
    - ``error_model="numpy"`` drops the zero-division checks (every division
      here is guarded or harmless); ``fastmath`` allows fused multiply-adds,
      reciprocals and faster library functions, not the no-NaN and
      no-infinity assumptions.
    """
    image = params[P_PLANE] == PLANE_IMAGE
    n_dir = _U(directions.shape[0])
    sigma_t = params[P_SIGMA_T]
    lo_u = params[P_LO_U]
    lo_v = params[P_LO_V]
    hi_u = params[P_HI_U]
    hi_v = params[P_HI_V]
    margin = params[P_WALL_MARGIN]
    wall_gain = params[P_WALL_GAIN]
    o_margin = params[P_OBST_MARGIN]
    n_obst = obstacles.shape[0] if o_margin > 0.0 else 0
    goal_eps2 = params[P_GOAL_EPS] * params[P_GOAL_EPS]
    inv_margin = 1.0 / margin if margin > 0.0 else 0.0
    wall_look = params[P_WALL_LOOK]
    slide = params[P_SLIDE] > 0.0 and margin > 0.0 and wall_gain > 0.0
    body_half = params[P_BODY_HALF]
    mid_u = 0.5 * (lo_u + hi_u)
    mid_v = 0.5 * (lo_v + hi_v)
    inner_lo_u = lo_u + margin  # clear of every wall's margin, now and ahead
    inner_hi_u = hi_u - margin
    inner_lo_v = lo_v + margin
    inner_hi_v = hi_v - margin
    keep = params[P_HEADING_KEEP]
    trim_gain = params[P_TRIM_GAIN]
    # One sector of the bundle's own directions, also where the world added
    # tables in between (a finer table set must not narrow what the trim can
    # correct: the footage may hold no sprite heading near a new direction).
    width = params[P_TRIM_WIDTH]
    restart_angle = params[P_RESTART_ANGLE]
    sin_width = math.sin(min(width, 0.5 * math.pi))
    hysteresis = params[P_HYST]
    n_blend = int(params[P_BLEND])
    last_bin = dir_bin.shape[0] - 1
    bin_scale = dir_bin.shape[0] / _TWO_PI
    use_grid = params[P_USE_GRID] > 0.0
    draw = sigma_t > 0.0
    novelty = params[P_NOVELTY]
    came_from = memory.came_from
    chosen_cost = memory.cost
    recent = memory.recent
    streak = memory.streak
    seen_bits = memory.seen_bits
    n_recent = recent.shape[1]
    slot = _U((step // RECENT_STRIDE) % n_recent)
    remember = step % RECENT_STRIDE == 0

    # The plan, one row of STEP_BLOCK entries per quantity.
    block = _U(STEP_BLOCK)
    plan = _U(scratch.shape[0] - PLAN_ROWS * STEP_BLOCK)
    plan_level = plan
    plan_a = plan + block
    plan_b = plan + _U(2) * block
    plan_w = plan + _U(3) * block
    plan_gu = plan + _U(4) * block
    plan_gv = plan + _U(5) * block
    plan_phi = plan + _U(6) * block
    plan_err = plan + _U(7) * block
    plan_flags = plan + _U(8) * block

    for b0 in range(_U(max(start, 0)), _U(max(stop, 0)), block):
        b1 = min(b0 + block, _U(stop))

        # ---- goal from the controller, plus walls and obstacles
        for k in range(b0, b1):
            q = k - b0
            pu = pos[k, 0]
            pv = pos[k, 1] if image else -pos[k, 2]
            hu = heading[k, 0]
            hv = heading[k, 1]
            m = mode[k]
            gu = 0.0
            gv = 0.0
            if m == MODE_KEYBOARD:
                gu = params[P_KEY_U]
                gv = params[P_KEY_V]
            elif m == MODE_MOUSE:
                if params[P_PTR_SET] > 0.0:
                    du = params[P_PTR_U] - pu
                    dv = params[P_PTR_V] - pv
                    d = math.sqrt(du * du + dv * dv)
                    # Hysteresis: an idling sprite (sector < 0) waits until the
                    # pointer is clearly away, so that it does not flicker
                    # between the two.
                    limit = params[P_RESUME_R] if sector[k] < 0 else params[P_IDLE_R]
                    if d > limit and d > 1e-9:
                        gu = du / d
                        gv = dv / d
            elif m == MODE_SCRIPTED:
                gu = script_goal[k, 0]
                gv = script_goal[k, 1]
            elif m == MODE_FLOCK and use_grid:
                gu = flock_goal[k, 0]
                gv = flock_goal[k, 1]
            # Controllers ask with strength up to 1; longer requests are clipped
            # (below: where no wall or obstacle adds to the goal, the
            # normalisation does the same).
            n2 = gu * gu + gv * gv
            steered = False

            # Walls: a term that grows quadratically inside the margin turns the
            # goal towards the inside, long before the sprite reaches the wall.
            # It is also measured where the sprite will be in wall_look steps at
            # its present heading, so that a sprite swimming at a wall turns
            # early (it needs the blend-in frames and a turn).
            fu = pu + wall_look * hu
            fv = pv + wall_look * hv
            wu = 0.0
            wv = 0.0
            if margin > 0.0 and not (inner_lo_u < min(pu, fu) and max(pu, fu) < inner_hi_u
                                     and inner_lo_v < min(pv, fv)
                                     and max(pv, fv) < inner_hi_v):
                # Depth into the margin, now or ahead, whichever is deeper.
                t = (lo_u + margin - min(pu, fu)) * inv_margin
                if t > 0.0:
                    wu += t * t
                t = (max(pu, fu) - (hi_u - margin)) * inv_margin
                if t > 0.0:
                    wu -= t * t
                t = (lo_v + margin - min(pv, fv)) * inv_margin
                if t > 0.0:
                    wv += t * t
                t = (max(pv, fv) - (hi_v - margin)) * inv_margin
                if t > 0.0:
                    wv -= t * t
            # Obstacles (discs in the plane): push outwards and sideways, on the
            # side the sprite already heads to, so it swims round instead of
            # stopping.
            ou = 0.0
            ov = 0.0
            for o in range(n_obst):
                du = pu - obstacles[o, 0]
                dv = pv - obstacles[o, 1]
                reach = obstacles[o, 2] + o_margin
                d2 = du * du + dv * dv
                if d2 >= reach * reach or d2 < 1e-18:
                    continue
                d = math.sqrt(d2)
                t = (reach - d) / o_margin
                ru = du / d
                rv = dv / d
                side = 1.0 if (-rv * hu + ru * hv) >= 0.0 else -1.0
                weight = params[P_OBST_GAIN] * t * t
                ou += weight * (ru - side * rv)
                ov += weight * (rv + side * ru)
                steered = True
            # Sliding: a goal from the player, the pointer or a script is what
            # someone asked for, so a wall does not turn it away; it takes
            # away only the goal's part into a wall that the sprite will reach
            # within wall_look steps, measured at the edge of the playable area
            # (the tank less half a body, so the whole body stays in view). The
            # rest is the feasible direction nearest the goal: the sprite turns
            # along the wall and slides. A goal straight into the wall slides
            # the way the sprite already leans; into a corner, it rests (free
            # play, which the walls' push keeps off the glass).
            if slide and n2 > 0.0 and m != MODE_FLOCK:
                half = body_half * scale[k]
                edge_lo_u = min(lo_u + half, mid_u)
                edge_hi_u = max(hi_u - half, mid_u)
                edge_lo_v = min(lo_v + half, mid_v)
                edge_hi_v = max(hi_v - half, mid_v)
                block_u = ((gu > 0.0 and max(pu, fu) >= edge_hi_u)
                           or (gu < 0.0 and min(pu, fu) <= edge_lo_u))
                block_v = ((gv > 0.0 and max(pv, fv) >= edge_hi_v)
                           or (gv < 0.0 and min(pv, fv) <= edge_lo_v))
                # Past the edge already (the footage's motion carried it on
                # while it turned): back in, gently, in proportion.
                if block_u:
                    gu = (min((edge_lo_u - pu) / max(half, 1e-9), 1.0) if pu < edge_lo_u else
                          (-min((pu - edge_hi_u) / max(half, 1e-9), 1.0) if pu > edge_hi_u
                           else 0.0))
                if block_v:
                    gv = (min((edge_lo_v - pv) / max(half, 1e-9), 1.0) if pv < edge_lo_v else
                          (-min((pv - edge_hi_v) / max(half, 1e-9), 1.0) if pv > edge_hi_v
                           else 0.0))
                if block_u and not block_v and abs(gv) < 1e-3 and abs(gu) < 0.5:
                    gv = 1.0 if hv >= 0.0 else -1.0
                    gv = -gv if (gv > 0.0 and pv >= edge_hi_v) or (gv < 0.0 and pv <= edge_lo_v) else gv
                if block_v and not block_u and abs(gu) < 1e-3 and abs(gv) < 0.5:
                    gu = 1.0 if hu >= 0.0 else -1.0
                    gu = -gu if (gu > 0.0 and pu >= edge_hi_u) or (gu < 0.0 and pu <= edge_lo_u) else gu
                n2 = gu * gu + gv * gv
                # The goal stays as asked (or slides): no push off the walls,
                # unless the sprite would still reach the glass itself within
                # wall_look steps (a high temperature follows goals loosely):
                # then the wall decides, as below.
                soft = wu * wu + wv * wv < 1.0
                wu = 0.0 if n2 > 0.0 and soft else wu
                wv = 0.0 if n2 > 0.0 and soft else wv
            walls = wu != 0.0 or wv != 0.0
            if walls or steered:
                steered = True
                if n2 > 1.0 + 1e-6:
                    inv = 1.0 / math.sqrt(n2)
                    gu *= inv
                    gv *= inv
                if walls:
                    if wu * wu + wv * wv >= 1.0:
                        # Heading out of the tank within wall_look steps: the
                        # wall decides alone, so that no controller goal can
                        # cancel it and leave the sprite drifting on into the
                        # glass.
                        gu = wu
                        gv = wv
                    else:
                        gu += wall_gain * wu
                        gv += wall_gain * wv
                gu += ou
                gv += ov
                n2 = gu * gu + gv * gv
            # A unit goal, or none (free play) when too short (a clipped goal
            # counts as 1 long).
            clipped = not steered and n2 > 1.0 + 1e-6
            some = (1.0 if clipped else n2) >= goal_eps2 and n2 > 0.0
            inv = 1.0 / math.sqrt(max(n2, 1e-300))
            factor = (inv if abs(n2 - 1.0) > 1e-6 else 1.0) if some else 0.0
            gu *= factor
            gv *= factor
            goal[k, 0] = gu
            goal[k, 1] = gv
            scratch[plan_gu + q] = gu
            scratch[plan_gv + q] = gv

        # ---- the goal's angle, and whether the sprite heads roughly at it
        # (within a sector; the sine of the error stands in for the angle)
        for k in range(b0, b1):
            q = k - b0
            gu = scratch[plan_gu + q]
            gv = scratch[plan_gv + q]
            hu = heading[k, 0]
            hv = heading[k, 1]
            phi = _atan2(gv, gu)
            scratch[plan_phi + q] = phi + _TWO_PI if phi < 0.0 else phi
            h2 = hu * hu + hv * hv
            moving = h2 > 0.0
            err = (hu * gv - hv * gu) / math.sqrt(max(h2, 1e-300))
            aligned = moving and hu * gu + hv * gv > 0.0 and abs(err) < sin_width
            scratch[plan_err + q] = err if moving else 0.0
            # 0: not moving; 1: moving; 2: moving and heading at the goal.
            scratch[plan_flags + q] = (2.0 if aligned else 1.0) if moving else 0.0

        # ---- blend-in bookkeeping and table interpolation
        for k in range(b0, b1):
            q = k - b0
            level = -1
            a = _U(0)
            b = _U(0)
            w = 0.0
            if scratch[plan_gu + q] != 0.0 or scratch[plan_gv + q] != 0.0:
                phi = scratch[plan_phi + q]
                # The directions around phi: bin lookup, then step past any
                # direction inside the bin (written out again below for the
                # trimmed angle).
                a = _U(dir_bin[_U(min(max(int(phi * bin_scale), 0), last_bin))])
                for _ in range(n_dir):
                    b = a + _U(1) if a + _U(1) < n_dir else _U(0)
                    if b == _U(0) or directions[b] > phi:
                        break
                    a = b
                offset = phi - directions[a]
                offset = offset + _TWO_PI if offset < 0.0 else offset
                w = min(offset * dir_inv_gap[a], 1.0)
                nearest = np.int64(a if w < 0.5 else b)

                old = np.int64(sector[k])
                if old != nearest:
                    # Hysteresis: a goal wobbling on a sector border must not
                    # restart the blend-in at every step (which would keep the
                    # direction term off).
                    if (old < 0 or abs(_wrap(phi - directions[old]))
                            > abs(_wrap(phi - directions[nearest])) + hysteresis):
                        # The blend-in restarts for a change of goal by about a
                        # sector of the bundle's own directions, not for a step
                        # between the finer tables the world solved in between:
                        # those would restart it twice as often, and a school
                        # whose goals drift lost its alignment (order 0.96 to
                        # 0.7 on the default fish).
                        if old < 0 or (abs(_wrap(directions[nearest] - directions[old]))
                                       > restart_angle):
                            blend[k] = n_blend
                        # The trim belongs to the old lookup: start afresh.
                        trim[k] = 0.0
                        sector[k] = nearest
                level = np.int64(blend[k])

                # Heading trim: interpolating two tables blends their costs, and
                # the walk the blend prefers need not head at the goal (it leans
                # to one table's direction, or to wherever the footage's loops
                # go). Once the direction term is on and the sprite heads roughly
                # at the goal, integrate the error between the goal and the
                # smoothed heading, and look the tables up at goal + trim, so
                # that the mean heading converges to the goal itself.
                flags = scratch[plan_flags + q]
                aligned = flags > 1.5
                # Not for flocking: its goal moves every few steps, and an
                # integrator of the error against a moving goal only winds up
                # (a school of 200 on the default fish aligned to 0.79 with it,
                # 0.98 without, with the tables solved between compass ones).
                if level == 0 and trim_gain > 0.0 and flags > 0.5 and mode[k] != MODE_FLOCK:
                    t = trim[k]
                    # Still turning (not aligned): decay, so as not to wind up.
                    t = t + trim_gain * scratch[plan_err + q] if aligned else t * 0.9
                    t = min(max(t, -width), width)
                    trim[k] = t
                    if t != 0.0:
                        psi = phi + t
                        psi = psi + _TWO_PI if psi < 0.0 else psi
                        psi = psi - _TWO_PI if psi >= _TWO_PI else psi
                        a = _U(dir_bin[_U(min(max(int(psi * bin_scale), 0), last_bin))])
                        for _ in range(n_dir):
                            b = a + _U(1) if a + _U(1) < n_dir else _U(0)
                            if b == _U(0) or directions[b] > psi:
                                break
                            a = b
                        offset = psi - directions[a]
                        offset = offset + _TWO_PI if offset < 0.0 else offset
                        w = min(offset * dir_inv_gap[a], 1.0)
                # Turning towards the goal: follow the nearer table alone. A
                # blend of two tables' costs can prefer a compromise that neither
                # table would take, and such a compromise can be a loop heading
                # the wrong way; a single table's walk has no such trap.
                snapped = 0.0 if w < 0.5 else 1.0
                w = w if aligned else snapped
            else:
                sector[k] = -1
                blend[k] = 0
                trim[k] = 0.0
            scratch[plan_level + q] = level
            scratch[plan_a + q] = a
            scratch[plan_b + q] = b
            scratch[plan_w + q] = w
            # The counter counts down as the step uses it (at 0 it stays; free
            # play keeps it at 0).
            blend[k] = max(level - 1, 0)

        # ---- future cost of each out-edge (FORMAT.md), the choice, the move
        for k in range(b0, b1):
            q = k - b0
            level = scratch[plan_level + q]
            # future[n, j, d] holds the per-target part of F^n_d (direction term
            # and discounted value), so an edge needs two neighbouring loads. The
            # least F is kept on the way (the first of equals wins).
            i = _U(sprite[k])
            e0 = _U(edge_offsets[i])
            e1 = _U(edge_offsets[i + _U(1)])
            best = e0
            best_f = np.inf
            a = _U(scratch[plan_a + q])
            w = scratch[plan_w + q]
            lv = _U(max(level, 0.0))
            # Greedy: the choice table has the answer (choice_tables), unless the
            # sprite's envelope has too many segments.
            n_seg = choice_e[lv, i, a, CHOICE_SEGMENTS + 2] if level >= 0.0 else 1
            if not draw and n_seg > 0:
                if level < 0.0:
                    best = _U(free_best[i])
                else:
                    seg = choice_e[lv, i, a, 4] if w >= choice_w[lv, i, a, 1] else (
                        choice_e[lv, i, a, 3] if w >= choice_w[lv, i, a, 0]
                        else choice_e[lv, i, a, 2])
                    seg = choice_e[lv, i, a, 0] if w == 0.0 else seg
                    seg = choice_e[lv, i, a, 1] if w == 1.0 else seg
                    best = e0 + _U(seg)
            elif level < 0.0:
                for e in range(e0, e1):
                    f = edge_cost[e] + free_future[_U(edge_target[e])]
                    scratch[e - e0] = f
                    better = f < best_f
                    best = e if better else best
                    best_f = f if better else best_f
            else:
                b = _U(scratch[plan_b + q])
                wa = 1.0 - w
                for e in range(e0, e1):
                    j = _U(edge_target[e])
                    f = edge_cost[e] + wa * future[lv, j, a] + w * future[lv, j, b]
                    scratch[e - e0] = f
                    better = f < best_f
                    best = e if better else best
                    best_f = f if better else best_f
            # Novelty: an edge back to a tile this sprite showed within the last
            # RECENT_STEPS steps costs `novelty` more, so that no short cycle
            # plays on for ever. Only when the cheapest edge is such a one (or
            # for a draw) are the edges compared again with the penalty: an
            # unpenalised cheapest edge stays the cheapest.
            seen = False
            jb = np.int32(edge_target[best])
            if (novelty > 0.0 and e1 > e0 + _U(1)
                    and (seen_bits[k] >> np.uint64(jb & 63)) & np.uint64(1)):
                count = 0
                for r in range(RECENT_STEPS):
                    count += 1 if recent[k, r] == jb else 0
                seen = count > 0
            if seen or (draw and novelty > 0.0 and e1 > e0 + _U(1)):
                b = _U(scratch[plan_b + q])
                wa = 1.0 - w
                best_f = np.inf
                penalty = novelty * (1.0 + streak[k])
                bits = seen_bits[k]
                best_hit = False
                for e in range(e0, e1):
                    j = _U(edge_target[e])
                    if level < 0.0:
                        f = edge_cost[e] + free_future[j]
                    else:
                        f = edge_cost[e] + wa * future[lv, j, a] + w * future[lv, j, b]
                    hit = False
                    if (bits >> np.uint64(j & _U(63))) & np.uint64(1):
                        for r in range(RECENT_STEPS):
                            hit = hit or recent[k, r] == np.int32(j)
                    f = f + penalty if hit else f
                    scratch[e - e0] = f
                    better = f < best_f
                    best = e if better else best
                    best_f = f if better else best_f
                    best_hit = hit if better else best_hit
                if seen:
                    # Back to a remembered tile after all: a dearer penalty next
                    # time; turned away: the streak is over.
                    streak[k] = streak[k] + 1.0 if best_hit else 0.0
            if draw and e1 > e0 + _U(1):
                n_out = e1 - e0
                total = 0.0
                for r in range(n_out):
                    p = math.exp(-(scratch[r] - best_f) / sigma_t)
                    scratch[r] = p
                    total += p
                x, u01 = _xorshift(rng[k])
                rng[k] = x
                target = u01 * total
                acc = 0.0
                for r in range(n_out):
                    acc += scratch[r]
                    if acc > target:
                        best = e0 + r
                        break
            j = _U(edge_target[best])
            came_from[k] = sprite[k]
            chosen_cost[k] = edge_cost[best]
            if remember:
                recent[k, slot] = np.int32(j)
                bits = np.uint64(0)
                for r in range(RECENT_STEPS):
                    t = recent[k, r]
                    bits |= np.uint64(1) << np.uint64(t & 63) if t >= 0 else np.uint64(0)
                seen_bits[k] = bits
            sprite[k] = j

            # Move by the chosen sprite's velocity (scaled with the sprite's size).
            pu = pos[k, 0]
            pv = pos[k, 1] if image else -pos[k, 2]
            sc = scale[k]
            vu = velocity[j, 0] * sc
            vv = velocity[j, 1] * sc
            heading[k, 0] = keep * heading[k, 0] + (1.0 - keep) * vu
            heading[k, 1] = keep * heading[k, 1] + (1.0 - keep) * vv
            prev[k, 0] = pos[k, 0]
            prev[k, 1] = pos[k, 1]
            prev[k, 2] = pos[k, 2]
            # Last-resort safety net; the wall steering should make this rare.
            # (Written so that a NaN lands on the low wall.)
            u = pu + vu
            v = pv + vv
            u_in = min(u, hi_u) if u >= lo_u else lo_u
            v_in = min(v, hi_v) if v >= lo_v else lo_v
            if u_in != u or v_in != v:
                clamps[k] += 1
            pos[k, 0] = u_in
            if image:
                pos[k, 1] = v_in
            else:
                pos[k, 2] = -v_in


# ------------------------------------------------------------------------ drivers

@njit(cache=True)
def _scratch_size(edge_offsets):
    """Length of a step's scratch row: the largest out-degree, then the plan."""
    return max(np.max(np.diff(edge_offsets)), 1) + PLAN_ROWS * STEP_BLOCK


@njit(cache=True)
def _grid_serial(n, params, pos, heading, role, mode, flock_phase, grid, counts):
    """The grid (and its strips) of sprites ``0..n-1`` on one thread (``counts``:
    one row)."""
    (cell_start, cell_of, items, grid_data, grid_flags, todo, strip_start, strip_data,
     sprite_flags) = grid
    grid_count(0, n, pos, role, mode, flock_phase, params, cell_of, sprite_flags, counts[0])
    grid_offsets(counts, cell_start)
    grid_scatter(0, n, cell_of, counts[0], items)
    grid_gather(0, n, pos, heading, sprite_flags, params, items, grid_data, grid_flags)
    if params[P_HAS_PRED] == 0.0:
        strip_bases(cell_start, params, strip_start)
        strip_build(0, strip_start.shape[0], cell_start, grid_data, params, strip_start,
                    strip_data)


@njit(cache=True)
def run_steps_serial(first_step, steps, n, params, state, tables, obstacles, grid, memory):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, single-threaded."""
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = state
    (velocity, edge_offsets, edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
     free_future, choice_w, choice_e, free_best) = tables
    (cell_start, cell_of, items, grid_data, grid_flags, todo, strip_start, strip_data,
     sprite_flags) = grid
    scratch = np.empty(_scratch_size(edge_offsets), np.float64)
    use_grid = params[P_USE_GRID] > 0.0
    counts = np.empty((1, int(params[P_GRID_GU]) * int(params[P_GRID_GV])), np.int32)
    for step in range(first_step, first_step + steps):
        if use_grid:
            _grid_serial(n, params, pos, heading, role, mode, flock_phase, grid, counts)
            flock_range(0, n, step, params, cell_start, items, grid_data, grid_flags,
                        todo, strip_start, strip_data, flock_goal)
        step_range(0, n, params, pos, prev, sprite, goal, mode, blend, sector, rng, heading,
                   scale, script_goal, clamps, trim, velocity, edge_offsets,
                   edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
                   free_future, choice_w, choice_e, free_best, obstacles, flock_goal,
                   scratch, memory, step)


@njit(cache=True, parallel=True)
def _grid_parallel(n, params, pos, heading, role, mode, flock_phase, grid, counts):
    (cell_start, cell_of, items, grid_data, grid_flags, todo, strip_start, strip_data,
     sprite_flags) = grid
    n_chunks = counts.shape[0]
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_count(start, min(start + chunk, n), pos, role, mode, flock_phase, params,
                   cell_of, sprite_flags, counts[c])
    grid_offsets(counts, cell_start)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_scatter(start, min(start + chunk, n), cell_of, counts[c], items)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_gather(start, min(start + chunk, n), pos, heading, sprite_flags, params, items,
                    grid_data, grid_flags)
    if params[P_HAS_PRED] == 0.0:
        strip_bases(cell_start, params, strip_start)
        rows = strip_start.shape[0]
        per = (rows + n_chunks - 1) // n_chunks
        for c in prange(n_chunks):
            y0 = np.int64(c) * per
            strip_build(min(y0, rows), min(y0 + per, rows), cell_start, grid_data, params,
                        strip_start, strip_data)


@njit(cache=True, parallel=True)
def _flock_parallel(step, n, n_chunks, params, grid, flock_goal):
    (cell_start, cell_of, items, grid_data, grid_flags, todo, strip_start, strip_data,
     sprite_flags) = grid
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        flock_range(start, min(start + chunk, n), step, params, cell_start, items,
                    grid_data, grid_flags, todo, strip_start, strip_data, flock_goal)


@njit(cache=True, parallel=True)
def _step_parallel(step, n, n_chunks, params, state, tables, obstacles, scratch, memory):
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = state
    (velocity, edge_offsets, edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
     free_future, choice_w, choice_e, free_best) = tables
    chunk = (n + n_chunks - 1) // n_chunks
    # Contiguous chunks, each with its own scratch row. (Explicit int64: a prange
    # index is unsigned, and numba would unify it with int32 as a float.)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        step_range(start, min(start + chunk, n), params, pos, prev, sprite, goal, mode,
                   blend, sector, rng, heading, scale, script_goal, clamps, trim,
                   velocity, edge_offsets, edge_target, edge_cost, directions, dir_bin,
                   dir_inv_gap, future, free_future, choice_w, choice_e, free_best,
                   obstacles, flock_goal, scratch[c], memory, step)


@njit(cache=True)
def run_steps_parallel(first_step, steps, n, params, state, tables, obstacles, grid,
                       grid_chunks, memory):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, on all threads (the grid in ``grid_chunks`` chunks)."""
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = state
    # More chunks than threads balance the load (flocking costs vary), few enough
    # that the per-chunk call overhead stays negligible.
    n_chunks = min(64, max(n // 512, 1))
    scratch = np.empty((n_chunks, _scratch_size(tables[1])), np.float64)
    use_grid = params[P_USE_GRID] > 0.0
    # Each parallel loop wakes the other threads, which costs tens of
    # microseconds (more when another process holds their cores): a smaller
    # world's grid is built on this thread, in four loops fewer.
    grid_threads = grid_chunks if n >= GRID_PARALLEL_MIN else 1
    counts = np.empty((grid_threads, int(params[P_GRID_GU]) * int(params[P_GRID_GV])),
                      np.int32)
    for step in range(first_step, first_step + steps):
        if use_grid:
            if grid_threads > 1:
                _grid_parallel(n, params, pos, heading, role, mode, flock_phase, grid,
                               counts)
            else:
                _grid_serial(n, params, pos, heading, role, mode, flock_phase, grid, counts)
            _flock_parallel(step, n, n_chunks, params, grid, flock_goal)
        _step_parallel(step, n, n_chunks, params, state, tables, obstacles, scratch, memory)
