"""One simulation step of a block of sprites: goal, choice of the next tile, move.

``step_range`` runs for every sprite, in id order: its goal direction from its
controller, plus the steering that keeps it off the walls and obstacles; the
blend-in bookkeeping; the choice of its next sprite from the direction tables
(FORMAT.md, "How the runtime uses the tables"; the greedy choice comes decided
ahead from ``vsprite.sim._choice``); and the move. It reads other sprites only
through their flocking goals (``vsprite.sim._flocking``) and writes only each
sprite's own state, so any split into chunks gives the same result.

Speed (notes for whoever changes these kernels; measured on the project's 2-core
machine at 100,000 flocking sprites): the kernels are bound by instructions and
their latency, not by memory. What mattered: unsigned indices (``U``; numba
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

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._choice import (CHOICE_AT_ONE, CHOICE_AT_ZERO, CHOICE_COUNT, CHOICE_FIRST_SEGMENT,
                      CHOICE_SEGMENTS)
from ._contract import (MODE_FLOCK, MODE_KEYBOARD, MODE_MOUSE, MODE_SCRIPTED, P_BLEND, P_GOAL_EPS,
                        P_HEADING_KEEP, P_HI_U, P_HI_V, P_HYST, P_IDLE_R, P_KEY_U, P_KEY_V,
                        P_LO_U, P_LO_V, P_NOVELTY, P_OBST_GAIN, P_OBST_MARGIN, P_PLANE,
                        P_PTR_SET, P_PTR_U, P_PTR_V, P_RESTART_ANGLE, P_RESUME_R, P_SIGMA_T,
                        P_SLIDE, P_TRIM_GAIN, P_TRIM_WIDTH, P_USE_GRID, P_WALL_GAIN,
                        P_WALL_LOOK, P_WALL_MARGIN, PLAN_ROWS, PLANE_IMAGE, RECENT_STEPS,
                        RECENT_STRIDE, STEP_BLOCK)
from ._contract import TWO_PI as _TWO_PI
from ._contract import U as _U

# The step reads the choice table's segments as three selects.
assert CHOICE_SEGMENTS == 3


@njit(cache=True)
def wrap_angle(angle):
    """Angle in [-pi, pi)."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


@njit(cache=True, inline="always")
def _table_pair(angle, dir_bin, directions, dir_inv_gap):
    """The two table directions around ``angle`` (radians in [0, 2 pi)) and the
    weight of the second: ``(a, b, w)``, ``b`` the direction after ``a``
    (cyclically). A bin lookup, then a step past any direction inside the bin.

    Inlined into the step (numba's inliner, before typing): a call per sprite
    would pass the three arrays with a reference-count increment and decrement
    each, which costs more than the lookup.
    """
    n_dir = _U(directions.shape[0])
    last_bin = dir_bin.shape[0] - 1
    a = _U(dir_bin[_U(min(max(int(angle * (dir_bin.shape[0] / _TWO_PI)), 0), last_bin))])
    b = a
    for _ in range(n_dir):
        b = a + _U(1) if a + _U(1) < n_dir else _U(0)
        if b == _U(0) or directions[b] > angle:
            break
        a = b
    offset = angle - directions[a]
    offset = offset + _TWO_PI if offset < 0.0 else offset
    return a, b, min(offset * dir_inv_gap[a], 1.0)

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


@njit(cache=True, error_model="numpy")
def step_range(start, stop, step, params, state, tables, obstacles, scratch, memory):
    """One step (simulation step ``step``) of sprites ``start..stop-1``.

    Per sprite: the goal from its controller (flocking goals come ready from
    ``state.flock_goal``) plus wall and obstacle steering; the blend-in
    bookkeeping; the choice of the next sprite; the move. ``state``, ``tables``
    and ``memory`` are ``vsprite.sim._contract``'s structures; ``obstacles`` is
    (m, 3) plane centres and radii; ``scratch`` holds at least the largest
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
      here is guarded or harmless). No ``fastmath``: fused multiply-adds,
      reciprocals and approximate library functions are LLVM's to apply or
      not wherever this is inlined, so the serial and the parallel driver could
      round differently (see ``vsprite.sim._drivers``).
    """
    pos = state.position
    prev = state.previous_position
    sprite = state.sprite
    goal = state.goal
    mode = state.controller
    blend = state.blend
    sector = state.sector
    rng = state.rng
    heading = state.heading
    scale = state.scale
    script_goal = state.scripted_goal
    clamps = state.clamps
    trim = state.trim
    flock_goal = state.flock_goal
    species = state.bundle_index
    velocity = tables.velocity
    edge_offsets = tables.edge_offsets
    edge_target = tables.edge_target
    edge_cost = tables.edge_cost
    directions = tables.directions
    dir_bin = tables.dir_bin
    dir_inv_gap = tables.dir_inv_gap
    future = tables.future
    free_future = tables.free_future
    choice_w = tables.choice_w
    choice_e = tables.choice_e
    free_best = tables.free_best
    body_half = tables.body_half
    image = params[P_PLANE] == PLANE_IMAGE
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
    use_grid = params[P_USE_GRID] > 0.0
    draw = sigma_t > 0.0
    novelty = params[P_NOVELTY]
    came_from = memory.came_from
    chosen_cost = memory.cost
    recent = memory.recent
    streak = memory.streak
    seen_bits = memory.seen_bits
    n_recent = recent.shape[1]
    stride_index = math.floor(step / RECENT_STRIDE)
    slot = _U(stride_index % n_recent)
    remember = step == 0 or stride_index > math.floor((step - 1) / RECENT_STRIDE)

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
                half = body_half[_U(species[k])] * scale[k]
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
                a, b, w = _table_pair(phi, dir_bin, directions, dir_inv_gap)
                nearest = np.int64(a if w < 0.5 else b)

                old = np.int64(sector[k])
                if old != nearest:
                    # Hysteresis: a goal wobbling on a sector border must not
                    # restart the blend-in at every step (which would keep the
                    # direction term off).
                    if (old < 0 or abs(wrap_angle(phi - directions[old]))
                            > abs(wrap_angle(phi - directions[nearest])) + hysteresis):
                        # The blend-in restarts for a change of goal by about a
                        # sector of the bundle's own directions, not for a step
                        # between the finer tables the world solved in between:
                        # those would restart it twice as often, and a school
                        # whose goals drift lost its alignment (order 0.96 to
                        # 0.7 on the default fish).
                        if old < 0 or (abs(wrap_angle(directions[nearest] - directions[old]))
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
                        a, b, w = _table_pair(psi, dir_bin, directions, dir_inv_gap)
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
            n_seg = choice_e[lv, i, a, CHOICE_COUNT] if level >= 0.0 else 1
            if not draw and n_seg > 0:
                if level < 0.0:
                    best = _U(free_best[i])
                else:
                    # The segment whose end weights w has passed (written out
                    # for CHOICE_SEGMENTS = 3, as selects).
                    seg = choice_e[lv, i, a, CHOICE_FIRST_SEGMENT + 2] if (
                        w >= choice_w[lv, i, a, 1]) else (
                        choice_e[lv, i, a, CHOICE_FIRST_SEGMENT + 1]
                        if w >= choice_w[lv, i, a, 0]
                        else choice_e[lv, i, a, CHOICE_FIRST_SEGMENT])
                    seg = choice_e[lv, i, a, CHOICE_AT_ZERO] if w == 0.0 else seg
                    seg = choice_e[lv, i, a, CHOICE_AT_ONE] if w == 1.0 else seg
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


@njit(cache=True, parallel=True)
def step_parallel(step, n, n_chunks, params, state, tables, obstacles, scratch, memory):
    """``step_range`` of sprites ``0..n-1`` in ``n_chunks`` contiguous chunks on
    all threads, each chunk with its own scratch row."""
    chunk = (n + n_chunks - 1) // n_chunks
    # (Explicit int64: a prange index is unsigned, and numba would unify it with
    # int32 as a float.)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        step_range(start, min(start + chunk, n), step, params, state, tables, obstacles,
                   scratch[c], memory)
