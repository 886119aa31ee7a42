"""Reynolds flocking goals from the grid snapshot (``vsprite.sim._grid``).

``flock_range`` computes the goals of the flocking sprites whose turn it is
(every sprite every ``P_FLOCK_EVERY`` steps, staggered), from the snapshot alone,
in grid order; the common case (no predators) sums over the sprite's strip run in
SIMD blocks. A sprite reads other sprites only through the snapshot and writes
only its own goal, so the result does not depend on the thread count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._contract import (FLOCK_LANES, P_APART, P_FEAR_R, P_FLOCK_EVERY, P_GRID_GU, P_GRID_GV,
                        P_GRID_INV, P_GRID_RING, P_GRID_U0, P_GRID_V0, P_HAS_PRED, P_HUNT_R,
                        P_NB_R, P_SEP_R, P_W_ALI, P_W_CHASE, P_W_COH, P_W_FLEE, P_W_SEP,
                        ROLE_PREDATOR, ROLE_PREY)
from ._contract import TWO_PI as _TWO_PI
from ._contract import U as _U
from ._grid import FLAG_FLOCKS, FLAG_PHASE_SHIFT, FLAG_PREDATOR, cell_index

# Rows of the per-lane sums of the strip pass (see flock_range).
_COUNT, _ALI_U, _ALI_V, _COH_U, _COH_V, _SEP_U, _SEP_V, _COINCIDENT = range(8)
_N_SUMS = 8


@njit(cache=True, error_model="numpy")
def flock_range(start, stop, step, params, grid, flock_goal):
    """Reynolds flocking goals of the flocking sprites in grid slots ``start..stop-1``.

    Reads only the grid snapshot and writes ``flock_goal[k]`` (the sum of the
    weighted terms, in the motion plane) of each sprite ``k`` whose turn it is at
    simulation step ``step``: sprite k's goal is recomputed when
    ``step % every == flock_phase[k]`` (the phase travels in ``grid_flags``), so
    the work is spread evenly over the steps. In grid order, a sprite's
    neighbours are near in memory. ``grid.todo[start:stop]`` is scratch. Without
    predators the candidates come from the strips (``strip_bases``), which
    must have been built for this step; with predators, from the grid's rows.
    With ``P_APART`` a sprite aligns and coheres with its own species (bundle)
    only, and keeps its distance from all.

    The loops are written out flat on purpose: numba passes arrays to a called
    function with an atomic reference-count increment and decrement each, which,
    once per sprite, would cost more than the work. No ``fastmath``: with
    reassociation or fused multiply-adds allowed, LLVM may compile this loop
    differently where it is inlined into the serial driver and into the parallel
    one, and their trajectories then differ in the last bits on some processors
    (see ``vsprite.sim._drivers``). ``error_model="numpy"`` drops numba's
    zero-division checks (the divisions here cannot divide by zero, or divide
    by an infinity on purpose).
    """
    cell_start = grid.cell_start
    items = grid.items
    grid_data = grid.snapshot
    grid_flags = grid.snapshot_flags
    todo = grid.todo
    strip_start = grid.strip_start
    strip_data = grid.strips
    apart = params[P_APART] > 0.0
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
    g_sp = grid_data[4]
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
    st_sp = strip_data[4]
    far = np.float32(1e30)
    # One running sum per SIMD lane and quantity: the compiler keeps each lane's
    # sum in a vector register without being allowed to reorder a sum (no
    # fastmath), so every copy of this loop adds in the same order.
    lane_sums = np.empty((_N_SUMS, FLOCK_LANES), np.float32)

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
        my_sp = g_sp[s_] if apart else f32_zero
        pv32 = g_pv[s_]
        pu = float(pu32)
        pv = float(pv32)
        # Reynolds flocking from the grid snapshot, plus flee or chase.
        cv = cell_index(pv, g_v0, g_inv, g_nv)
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
            x_lo = cell_index(pu - reach, g_u0, g_inv, g_nu)
            x_hi = cell_index(pu + reach, g_u0, g_inv, g_nu)
            s0 = _U(strip_start[cv, x_lo])
            s1 = _U(strip_start[cv, x_hi + 1])
            for q in range(_N_SUMS):
                for l in range(FLOCK_LANES):
                    lane_sums[q, l] = f32_zero
            # (Two copies of one loop: the species test costs the mixing
            # case a load and a compare per candidate.)
            if apart:
                for b0 in range(s0, s1, lanes):
                    for l in range(FLOCK_LANES):
                        s = b0 + _U(l)
                        ndu = pu32 - st_u[s]
                        ndv = pv32 - st_v[s]
                        nd2 = ndu * ndu + ndv * ndv
                        nd2 = nd2 if s < s1 else far
                        # Only the sprite's own species counts as a flockmate.
                        inside = f32_one if nd2 < nb2_32 and st_sp[s] == my_sp else f32_zero
                        # Separation (sep2 - d^2) / (d^2 + eps): strongest close
                        # by, zero at the separation radius, no square root.
                        push = max(sep2_32 - nd2, f32_zero) / (nd2 + sep_eps_32)
                        lane_sums[_COUNT, l] += inside
                        lane_sums[_ALI_U, l] += inside * st_hu[s]
                        lane_sums[_ALI_V, l] += inside * st_hv[s]
                        lane_sums[_COH_U, l] -= inside * ndu
                        lane_sums[_COH_V, l] -= inside * ndv
                        lane_sums[_SEP_U, l] += ndu * push
                        lane_sums[_SEP_V, l] += ndv * push
                        lane_sums[_COINCIDENT, l] += f32_one if nd2 < f32_tiny else f32_zero
            else:
                for b0 in range(s0, s1, lanes):
                    for l in range(FLOCK_LANES):
                        s = b0 + _U(l)
                        ndu = pu32 - st_u[s]
                        ndv = pv32 - st_v[s]
                        nd2 = ndu * ndu + ndv * ndv
                        nd2 = nd2 if s < s1 else far
                        inside = f32_one if nd2 < nb2_32 else f32_zero
                        push = max(sep2_32 - nd2, f32_zero) / (nd2 + sep_eps_32)
                        lane_sums[_COUNT, l] += inside
                        lane_sums[_ALI_U, l] += inside * st_hu[s]
                        lane_sums[_ALI_V, l] += inside * st_hv[s]
                        lane_sums[_COH_U, l] -= inside * ndu
                        lane_sums[_COH_V, l] -= inside * ndv
                        lane_sums[_SEP_U, l] += ndu * push
                        lane_sums[_SEP_V, l] += ndv * push
                        lane_sums[_COINCIDENT, l] += f32_one if nd2 < f32_tiny else f32_zero
            # The lanes folded in halves, always in this order: element-wise
            # adds, which vectorise without reassociation.
            width = FLOCK_LANES // 2
            while width > 0:
                for q in range(_N_SUMS):
                    for l in range(width):
                        lane_sums[q, l] += lane_sums[q, l + width]
                width //= 2
            count = lane_sums[_COUNT, 0]
            ali_u = lane_sums[_ALI_U, 0]
            ali_v = lane_sums[_ALI_V, 0]
            coh_u = lane_sums[_COH_U, 0]
            coh_v = lane_sums[_COH_V, 0]
            sep_u = lane_sums[_SEP_U, 0]
            sep_v = lane_sums[_SEP_V, 0]
            coincident = lane_sums[_COINCIDENT, 0]
        else:
            # Cells of one grid row are contiguous in grid order, so each row
            # in reach is one run of candidates.
            n_runs = 0
            for yc in range(max(cv - ring, 0), min(cv + ring + 1, g_nv)):
                y0 = g_v0 + yc * g_cell
                dy = max(y0 - pv, pv - y0 - g_cell, 0.0)
                half = math.sqrt(max(reach2 - dy * dy, 0.0))
                x_lo = cell_index(pu - half, g_u0, g_inv, g_nu)
                x_hi = cell_index(pu + half, g_u0, g_inv, g_nu)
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
                    if apart and g_sp[s] != my_sp:
                        # Another species: kept at a distance, not followed.
                        if nd2 < sep2_32:
                            push = (sep2_32 - nd2) / (nd2 + sep_eps_32)
                            sep_u += ndu * push
                            sep_v += ndv * push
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
                c = cv * g_nu + cell_index(pu, g_u0, g_inv, g_nu)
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


@njit(cache=True, parallel=True)
def flock_parallel(step, n, n_chunks, params, grid, flock_goal):
    """``flock_range`` of all ``n`` grid slots in ``n_chunks`` chunks on all threads."""
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        flock_range(start, min(start + chunk, n), step, params, grid, flock_goal)
