"""Numba kernels that step every sprite of a world at once.

One simulation step is three passes over the sprites:

1. ``grid_count``, ``grid_offsets``, ``grid_scatter`` (only when some sprite
   flocks): a uniform grid over the motion plane, built by counting sort. It
   stores, cell by cell, a snapshot of every sprite's plane position, unit
   heading, role and flocking phase, so that neighbour queries read memory in
   order.
2. ``flock_range`` (only then): the Reynolds flocking goal of the flocking
   sprites whose turn it is (every sprite every ``P_FLOCK_EVERY`` steps,
   staggered), from the snapshot alone, in grid order.
3. ``step_range`` for every sprite, in id order: its goal direction from its
   controller, plus the steering that keeps it off the walls and obstacles; the
   blend-in bookkeeping; the choice of its next sprite from the direction tables
   (FORMAT.md, "How the runtime uses the tables"); and the move.

A sprite reads other sprites only through the grid's snapshot and writes only its
own state, so the result does not depend on the thread count or the loop order:
the parallel driver (``prange``) and the serial one give identical trajectories.
Small worlds use the serial driver, since starting a parallel loop costs more
than stepping a few thousand sprites.

All settings travel in one float64 array, indexed by the ``P_*`` constants below,
so that the kernels keep a stable signature.
"""

from __future__ import annotations

import math
import os

import numpy as np
from numba import njit, prange

# Numba's OpenMP threading layer makes idle worker threads spin by default. A game
# loop leaves the simulation's parallel regions for its own work (drawing), and on
# a machine whose cores are busy the spinning workers then fight the main thread:
# measured on 2 cores with another process running, a 10,000-sprite step took 30 ms
# instead of 2. Passive waiting costs a wake-up per region and is never
# pathological. (Read by libgomp when numba first starts it; an explicit setting
# wins.)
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
N_PARAMS = 42

_TWO_PI = 2.0 * math.pi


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
def grid_count(start, stop, pos, params, cell_of, counts):
    """Cells of sprites ``start..stop-1`` into ``cell_of``; their histogram into
    ``counts`` (one row of per-chunk counts)."""
    image = params[P_PLANE] == PLANE_IMAGE
    u0 = params[P_GRID_U0]
    v0 = params[P_GRID_V0]
    inv = params[P_GRID_INV]
    gu = int(params[P_GRID_GU])
    gv = int(params[P_GRID_GV])
    counts[:] = 0
    for k in range(start, stop):
        v = pos[k, 1] if image else -pos[k, 2]
        c = _cell(v, v0, inv, gv) * gu + _cell(pos[k, 0], u0, inv, gu)
        cell_of[k] = c
        counts[c] += 1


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
def grid_scatter(start, stop, pos, heading, role, mode, flock_phase, params, cell_of,
                 cursor, items, grid_data, grid_flags):
    """Place sprites ``start..stop-1`` at their slots (``cursor``: this chunk's next
    slot per cell): ids into ``items``, the snapshot (plane u, v and unit heading
    u, v) into ``grid_data``, role, flocking and phase into ``grid_flags``."""
    image = params[P_PLANE] == PLANE_IMAGE
    for k in range(start, stop):
        c = cell_of[k]
        s = cursor[c]
        cursor[c] = s + 1
        items[s] = k
        hu = heading[k, 0]
        hv = heading[k, 1]
        norm = math.sqrt(hu * hu + hv * hv)
        if norm > 1e-9:
            hu /= norm
            hv /= norm
        else:
            hu = 0.0
            hv = 0.0
        grid_data[s, 0] = pos[k, 0]
        grid_data[s, 1] = pos[k, 1] if image else -pos[k, 2]
        grid_data[s, 2] = hu
        grid_data[s, 3] = hv
        flags = FLAG_PREDATOR if role[k] == ROLE_PREDATOR else 0
        if mode[k] == MODE_FLOCK:
            flags |= FLAG_FLOCKS
        grid_flags[s] = flags | (flock_phase[k] << FLAG_PHASE_SHIFT)


@njit(cache=True, fastmath={"reassoc", "contract", "arcp", "nsz"})
def flock_range(start, stop, step, params, cell_start, items, grid_data, grid_flags,
                flock_goal):
    """Reynolds flocking goals of the flocking sprites in grid slots ``start..stop-1``.

    Reads only the grid snapshot and writes ``flock_goal[k]`` (the sum of the
    weighted terms, in the motion plane) of each sprite ``k`` whose turn it is at
    simulation step ``step``: sprite k's goal is recomputed when
    ``step % every == flock_phase[k]`` (the phase travels in ``grid_flags``), so
    the work is spread evenly over the steps. In grid order, a sprite's
    neighbours are near in memory.

    The loops are written out flat on purpose: numba passes arrays to a called
    function with an atomic reference-count increment and decrement each, which,
    once per sprite, would cost more than the work. Floating-point sums may be
    reordered (``fastmath`` without the no-NaN and no-infinity assumptions); the
    result stays deterministic.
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

    every = max(int(params[P_FLOCK_EVERY]), 1)
    phase = step % every
    for s_ in range(start, stop):
        flags = grid_flags[s_]
        if (flags & FLAG_FLOCKS) == 0:
            continue
        if (flags >> FLAG_PHASE_SHIFT) != phase:
            continue
        k = items[s_]
        rk = ROLE_PREDATOR if (flags & FLAG_PREDATOR) != 0 else ROLE_PREY
        pu32 = grid_data[s_, 0]
        pv32 = grid_data[s_, 1]
        pu = float(pu32)
        pv = float(pv32)
        # Reynolds flocking from the grid snapshot, plus flee or chase. Cells of
        # one grid row are contiguous in grid order, so each row in reach is
        # one run of candidates.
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
        for yc in range(max(cv - ring, 0), min(cv + ring + 1, g_nv)):
            y0 = g_v0 + yc * g_cell
            dy = y0 - pv if pv < y0 else (pv - y0 - g_cell if pv > y0 + g_cell else 0.0)
            if dy * dy >= reach2:
                continue
            half = math.sqrt(reach2 - dy * dy)
            x_lo = _cell(pu - half, g_u0, g_inv, g_nu)
            x_hi = _cell(pu + half, g_u0, g_inv, g_nu)
            s0 = cell_start[yc * g_nu + x_lo]
            s1 = cell_start[yc * g_nu + x_hi + 1]
            if not has_pred:
                # The common case, without branches on the distances (a
                # mispredicted branch per candidate costs more than all the
                # arithmetic), in float32. The sprite itself is in range
                # (d = 0): it adds to the count and alignment only, and is
                # taken out below.
                for s in range(s0, s1):
                    ndu = pu32 - grid_data[s, 0]
                    ndv = pv32 - grid_data[s, 1]
                    nd2 = ndu * ndu + ndv * ndv
                    inside = f32_one if nd2 < nb2_32 else f32_zero
                    count += inside
                    ali_u += inside * grid_data[s, 2]
                    ali_v += inside * grid_data[s, 3]
                    coh_u -= inside * ndu
                    coh_v -= inside * ndv
                    # Separation (sep2 - d^2) / (d^2 + eps): strongest close
                    # by, zero at the separation radius, no square root.
                    push = max(sep2_32 - nd2, f32_zero) / (nd2 + sep_eps_32)
                    sep_u += ndu * push
                    sep_v += ndv * push
                    coincident += f32_one if nd2 < f32_tiny else f32_zero
                continue
            for s in range(s0, s1):
                ndu = pu32 - grid_data[s, 0]
                ndv = pv32 - grid_data[s, 1]
                nd2 = ndu * ndu + ndv * ndv
                if nd2 >= reach2:
                    continue
                j = items[s]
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
                ali_u += grid_data[s, 2]
                ali_v += grid_data[s, 3]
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
            ali_u -= grid_data[s_, 2]
            ali_v -= grid_data[s_, 3]
            if coincident > 1.5:
                # Other sprites exactly here (spawned together, so in this very
                # cell): push apart along a direction fixed by each pair, the
                # two of a pair opposite ways.
                c = cv * g_nu + _cell(pu, g_u0, g_inv, g_nu)
                for s in range(cell_start[c], cell_start[c + 1]):
                    j = items[s]
                    if j != k and grid_data[s, 0] == pu32 and grid_data[s, 1] == pv32:
                        lo = min(j, k)
                        hi = max(j, k)
                        angle = ((lo * 2654435761 + hi * 40503) % 4096) * (_TWO_PI / 4096)
                        sign = 1.0 if k == lo else -1.0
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


# ----------------------------------------------------------------- the step

@njit(cache=True)
def _atan2(y, x):
    """``atan2(y, x)`` to about 2e-4 radians, several times faster than libm's.

    The heading trim corrects any small error in the table lookup anyway.
    """
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    if big == 0.0:
        return 0.0
    a = min(ax, ay) / big
    s = a * a
    r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a
    if ay > ax:
        r = 0.5 * math.pi - r
    if x < 0.0:
        r = math.pi - r
    if y < 0.0:
        r = -r
    return r


@njit(cache=True)
def _xorshift(x):
    """One xorshift64* step: (new state, uniform number in [0, 1))."""
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    r = float((x * np.uint64(0x2545F4914F6CDD1D)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return x, r


@njit(cache=True, fastmath={"contract", "arcp", "afn"})
def step_range(start, stop, params, pos, prev, sprite, goal, mode, blend, sector, rng,
               heading, scale, script_goal, clamps, trim, velocity, edge_offsets,
               edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
               free_future, obstacles, flock_goal, scratch):
    """One step of sprites ``start..stop-1``.

    Per sprite: the goal from its controller (flocking goals come ready from
    ``flock_goal``) plus wall and obstacle steering; the blend-in bookkeeping; the
    choice of the next sprite; the move. The body is one flat loop on purpose:
    numba passes arrays to a called function with an atomic reference-count
    increment and decrement each, which, once per sprite, would cost more than
    the step itself. ``scratch`` holds at least the largest out-degree.
    ``fastmath`` allows fused multiply-adds, reciprocals and faster library
    functions, not the no-NaN and no-infinity assumptions.
    """
    image = params[P_PLANE] == PLANE_IMAGE
    n_dir = directions.shape[0]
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
    inner_lo_u = lo_u + margin  # clear of every wall's margin, now and ahead
    inner_hi_u = hi_u - margin
    inner_lo_v = lo_v + margin
    inner_hi_v = hi_v - margin
    keep = params[P_HEADING_KEEP]
    trim_gain = params[P_TRIM_GAIN]
    width = _TWO_PI / n_dir
    sin_width = math.sin(min(width, 0.5 * math.pi))
    hysteresis = params[P_HYST]
    n_blend = int(params[P_BLEND])
    n_bins = dir_bin.shape[0]
    bin_scale = n_bins / _TWO_PI
    use_grid = params[P_USE_GRID] > 0.0

    for k in range(start, stop):
        pu = pos[k, 0]
        pv = pos[k, 1] if image else -pos[k, 2]

        # ---- goal from the controller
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
                # Hysteresis: an idling sprite (sector < 0) waits until the pointer
                # is clearly away, so that it does not flicker between the two.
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
        # Controllers ask with strength up to 1; longer requests are clipped.
        # (Square roots and divisions only where needed: they are most of the
        # cost of this part.)
        n2 = gu * gu + gv * gv
        if n2 > 1.0 + 1e-6:
            inv = 1.0 / math.sqrt(n2)
            gu *= inv
            gv *= inv
            n2 = 1.0
        steered = False

        # ---- walls: a term that grows quadratically inside the margin turns the
        # goal towards the inside, long before the sprite reaches the wall. It is
        # also measured where the sprite will be in wall_look steps at its
        # present heading, so that a sprite swimming at a wall turns early (it
        # needs the blend-in frames and a turn).
        fu = pu + wall_look * heading[k, 0]
        fv = pv + wall_look * heading[k, 1]
        if margin > 0.0 and not (inner_lo_u < min(pu, fu) and max(pu, fu) < inner_hi_u
                                 and inner_lo_v < min(pv, fv) and max(pv, fv) < inner_hi_v):
            # Depth into the margin, now or ahead, whichever is deeper.
            wu = 0.0
            wv = 0.0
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
            if wu != 0.0 or wv != 0.0:
                steered = True
                if wu * wu + wv * wv >= 1.0:
                    # Heading out of the tank within wall_look steps: the wall
                    # decides alone, so that no controller goal can cancel it
                    # and leave the sprite drifting on into the glass.
                    gu = wu
                    gv = wv
                else:
                    gu += wall_gain * wu
                    gv += wall_gain * wv

        # ---- obstacles (discs in the plane): push outwards and sideways, on the
        # side the sprite already heads to, so it swims round instead of stopping.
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
            side = 1.0 if (-rv * heading[k, 0] + ru * heading[k, 1]) >= 0.0 else -1.0
            weight = params[P_OBST_GAIN] * t * t
            gu += weight * (ru - side * rv)
            gv += weight * (rv + side * ru)
            steered = True

        if steered:
            n2 = gu * gu + gv * gv
        if n2 >= goal_eps2 and n2 > 0.0:
            if abs(n2 - 1.0) > 1e-6:
                inv = 1.0 / math.sqrt(n2)
                gu *= inv
                gv *= inv
        else:
            gu = 0.0
            gv = 0.0
        goal[k, 0] = gu
        goal[k, 1] = gv

        # ---- blend-in bookkeeping and table interpolation
        level = -1
        a = 0
        b = 0
        w = 0.0
        if gu != 0.0 or gv != 0.0:
            phi = _atan2(gv, gu)
            if phi < 0.0:
                phi += _TWO_PI
            # The directions around phi: bin lookup, then step past any direction
            # inside the bin (written out again below for the trimmed angle).
            a = dir_bin[min(int(phi * bin_scale), n_bins - 1)]
            for _ in range(n_dir):
                b = a + 1 if a + 1 < n_dir else 0
                if b == 0 or directions[b] > phi:
                    break
                a = b
            offset = phi - directions[a]
            if offset < 0.0:
                offset += _TWO_PI
            w = min(offset * dir_inv_gap[a], 1.0)
            nearest = a if w < 0.5 else b

            old = sector[k]
            if old != nearest:
                # Hysteresis: a goal wobbling on a sector border must not restart
                # the blend-in at every step (which would keep the direction term
                # off).
                if (old < 0 or abs(_wrap(phi - directions[old]))
                        > abs(_wrap(phi - directions[nearest])) + hysteresis):
                    sector[k] = nearest
                    blend[k] = n_blend
                    trim[k] = 0.0
            level = blend[k]

            # Heading trim: interpolating two tables blends their costs, and the
            # walk the blend prefers need not head at the goal (it leans to one
            # table's direction, or to wherever the footage's loops go). Once the
            # direction term is on and the sprite heads roughly at the goal,
            # integrate the error between the goal and the smoothed heading, and
            # look the tables up at goal + trim, so that the mean heading
            # converges to the goal itself.
            # Is the sprite heading roughly at the goal (within a sector)? The
            # sine of the error stands in for the angle.
            hu = heading[k, 0]
            hv = heading[k, 1]
            h2 = hu * hu + hv * hv
            aligned = False
            err = 0.0
            if h2 > 0.0:
                err = (hu * gv - hv * gu) / math.sqrt(h2)
                aligned = hu * gu + hv * gv > 0.0 and abs(err) < sin_width
            if level == 0 and trim_gain > 0.0 and h2 > 0.0:
                t = trim[k]
                if aligned:
                    t += trim_gain * err
                else:
                    t *= 0.9  # still turning: do not wind up
                t = min(max(t, -width), width)
                trim[k] = t
                if t != 0.0:
                    psi = phi + t
                    if psi < 0.0:
                        psi += _TWO_PI
                    elif psi >= _TWO_PI:
                        psi -= _TWO_PI
                    a = dir_bin[min(int(psi * bin_scale), n_bins - 1)]
                    for _ in range(n_dir):
                        b = a + 1 if a + 1 < n_dir else 0
                        if b == 0 or directions[b] > psi:
                            break
                        a = b
                    offset = psi - directions[a]
                    if offset < 0.0:
                        offset += _TWO_PI
                    w = min(offset * dir_inv_gap[a], 1.0)
            if not aligned:
                # Turning towards the goal: follow the nearer table alone. A blend
                # of two tables' costs can prefer a compromise that neither table
                # would take, and such a compromise can be a loop heading the
                # wrong way; a single table's walk has no such trap.
                w = 0.0 if w < 0.5 else 1.0
        else:
            sector[k] = -1
            blend[k] = 0
            trim[k] = 0.0

        # ---- future cost of each out-edge (FORMAT.md), then the choice.
        # future[n, j, d] holds the per-target part of F^n_d (direction term and
        # discounted value), so an edge needs two neighbouring loads.
        i = sprite[k]
        e0 = edge_offsets[i]
        n_out = edge_offsets[i + 1] - e0
        if level < 0:
            for q in range(n_out):
                scratch[q] = edge_cost[e0 + q] + free_future[edge_target[e0 + q]]
        else:
            wa = 1.0 - w
            for q in range(n_out):
                j = edge_target[e0 + q]
                scratch[q] = edge_cost[e0 + q] + wa * future[level, j, a] + w * future[level, j, b]
        best = 0
        best_f = scratch[0]
        for q in range(1, n_out):
            if scratch[q] < best_f:
                best_f = scratch[q]
                best = q
        if sigma_t > 0.0 and n_out > 1:
            total = 0.0
            for q in range(n_out):
                p = math.exp(-(scratch[q] - best_f) / sigma_t)
                scratch[q] = p
                total += p
            x, r = _xorshift(rng[k])
            rng[k] = x
            target = r * total
            acc = 0.0
            for q in range(n_out):
                acc += scratch[q]
                if acc > target:
                    best = q
                    break
        j = edge_target[e0 + best]
        sprite[k] = j
        if level > 0:
            blend[k] = level - 1

        # ---- move by the chosen sprite's velocity (scaled with the sprite's size)
        sc = scale[k]
        vu = velocity[j, 0] * sc
        vv = velocity[j, 1] * sc
        heading[k, 0] = keep * heading[k, 0] + (1.0 - keep) * vu
        heading[k, 1] = keep * heading[k, 1] + (1.0 - keep) * vv
        prev[k, 0] = pos[k, 0]
        prev[k, 1] = pos[k, 1]
        prev[k, 2] = pos[k, 2]
        u = pu + vu
        v = pv + vv
        # Last-resort safety net; the wall steering should make this rare.
        clamped = False
        if not u >= lo_u:
            u = lo_u
            clamped = True
        elif u > hi_u:
            u = hi_u
            clamped = True
        if not v >= lo_v:
            v = lo_v
            clamped = True
        elif v > hi_v:
            v = hi_v
            clamped = True
        if clamped:
            clamps[k] += 1
        pos[k, 0] = u
        if image:
            pos[k, 1] = v
        else:
            pos[k, 2] = -v


# ------------------------------------------------------------------------ drivers

@njit(cache=True)
def _max_degree(edge_offsets):
    return max(np.max(np.diff(edge_offsets)), 1)


@njit(cache=True)
def run_steps_serial(first_step, steps, n, params, state, tables, obstacles, grid):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, single-threaded."""
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = state
    (velocity, edge_offsets, edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
     free_future) = tables
    cell_start, cell_of, items, grid_data, grid_flags = grid
    scratch = np.empty(_max_degree(edge_offsets), np.float64)
    use_grid = params[P_USE_GRID] > 0.0
    counts = np.empty((1, int(params[P_GRID_GU]) * int(params[P_GRID_GV])), np.int32)
    for step in range(first_step, first_step + steps):
        if use_grid:
            grid_count(0, n, pos, params, cell_of, counts[0])
            grid_offsets(counts, cell_start)
            grid_scatter(0, n, pos, heading, role, mode, flock_phase, params, cell_of,
                         counts[0], items, grid_data, grid_flags)
            flock_range(0, n, step, params, cell_start, items, grid_data, grid_flags,
                        flock_goal)
        step_range(0, n, params, pos, prev, sprite, goal, mode, blend, sector, rng, heading,
                   scale, script_goal, clamps, trim, velocity, edge_offsets,
                   edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
                   free_future, obstacles, flock_goal, scratch)


@njit(cache=True, parallel=True)
def _grid_parallel(n, params, pos, heading, role, mode, flock_phase, grid, counts):
    cell_start, cell_of, items, grid_data, grid_flags = grid
    n_chunks = counts.shape[0]
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_count(start, min(start + chunk, n), pos, params, cell_of, counts[c])
    grid_offsets(counts, cell_start)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_scatter(start, min(start + chunk, n), pos, heading, role, mode, flock_phase,
                     params, cell_of, counts[c], items, grid_data, grid_flags)


@njit(cache=True, parallel=True)
def _flock_parallel(step, n, n_chunks, params, grid, flock_goal):
    cell_start, cell_of, items, grid_data, grid_flags = grid
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        flock_range(start, min(start + chunk, n), step, params, cell_start, items,
                    grid_data, grid_flags, flock_goal)


@njit(cache=True, parallel=True)
def _step_parallel(n, n_chunks, params, state, tables, obstacles, scratch):
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = state
    (velocity, edge_offsets, edge_target, edge_cost, directions, dir_bin, dir_inv_gap, future,
     free_future) = tables
    chunk = (n + n_chunks - 1) // n_chunks
    # Contiguous chunks, each with its own scratch row. (Explicit int64: a prange
    # index is unsigned, and numba would unify it with int32 as a float.)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        step_range(start, min(start + chunk, n), params, pos, prev, sprite, goal, mode,
                   blend, sector, rng, heading, scale, script_goal, clamps, trim,
                   velocity, edge_offsets, edge_target, edge_cost, directions, dir_bin,
                   dir_inv_gap, future, free_future, obstacles, flock_goal, scratch[c])


@njit(cache=True)
def run_steps_parallel(first_step, steps, n, params, state, tables, obstacles, grid,
                       grid_chunks):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, on all threads (the grid in ``grid_chunks`` chunks)."""
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = state
    # More chunks than threads balance the load (flocking costs vary), few enough
    # that the per-chunk call overhead stays negligible.
    n_chunks = min(64, max(n // 512, 1))
    scratch = np.empty((n_chunks, _max_degree(tables[1])), np.float64)
    use_grid = params[P_USE_GRID] > 0.0
    counts = np.empty((grid_chunks, int(params[P_GRID_GU]) * int(params[P_GRID_GV])),
                      np.int32)
    for step in range(first_step, first_step + steps):
        if use_grid:
            _grid_parallel(n, params, pos, heading, role, mode, flock_phase, grid, counts)
            _flock_parallel(step, n, n_chunks, params, grid, flock_goal)
        _step_parallel(n, n_chunks, params, state, tables, obstacles, scratch)
