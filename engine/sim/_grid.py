"""The flocking grid: sprites sorted into cells over the motion plane, and strips.

``grid_count``, ``grid_offsets`` and ``grid_scatter`` sort the sprites into a
uniform grid by counting sort; ``grid_gather`` stores, slot by slot, a snapshot of
every sprite's plane position, unit heading, species, role and flocking phase.
Without predators, ``strip_bases`` and ``strip_build`` then copy the snapshot into
strips: strip ``y`` holds grid rows ``y - ring .. y + ring`` interleaved column by
column, so that all flocking candidates of a sprite in row ``y`` lie in one
contiguous run (``vsprite.sim._flocking``). Every layout is the same for any number
of chunks, so the serial and parallel builds give the same grid.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._contract import (MODE_FLOCK, P_APART, P_GRID_GU, P_GRID_GV, P_GRID_INV, P_GRID_RING,
                        P_GRID_U0, P_GRID_V0, P_HAS_PRED, P_PLANE, PLANE_IMAGE, ROLE_PREDATOR,
                        STRIP_COPY)
from ._contract import U as _U

FLAG_PREDATOR = 1      # grid_flags bit: the sprite is a predator
FLAG_FLOCKS = 2        # grid_flags bit: the sprite's controller is flocking
FLAG_PHASE_SHIFT = 2   # grid_flags bits 2..7: the sprite's flocking phase


@njit(cache=True)
def cell_index(x, origin, inv, count):
    """Grid cell index of coordinate ``x``, clamped to ``0..count-1`` (NaN goes to 0)."""
    c = (x - origin) * inv
    if c > 0.0:
        if c < count:
            return int(c)
        return count - 1
    return 0


@njit(cache=True)
def grid_count(start, stop, params, state, grid, counts):
    """Cells of sprites ``start..stop-1`` into ``grid.cell_of`` and their flags
    (role, flocking, phase: see ``FLAG_*``) into ``grid.sprite_flags``; their
    histogram into ``counts`` (one row of per-chunk counts)."""
    pos = state.position
    image = params[P_PLANE] == PLANE_IMAGE
    u0 = params[P_GRID_U0]
    v0 = params[P_GRID_V0]
    inv = params[P_GRID_INV]
    gu = int(params[P_GRID_GU])
    gv = int(params[P_GRID_GV])
    counts[:] = 0
    for k in range(_U(start), _U(stop)):
        v = pos[k, 1] if image else -pos[k, 2]
        c = _U(cell_index(v, v0, inv, gv) * gu + cell_index(pos[k, 0], u0, inv, gu))
        grid.cell_of[k] = c
        counts[c] += 1
        flags = FLAG_PREDATOR if state.role[k] == ROLE_PREDATOR else 0
        flags |= FLAG_FLOCKS if state.controller[k] == MODE_FLOCK else 0
        grid.sprite_flags[k] = flags | (state.flock_phase[k] << FLAG_PHASE_SHIFT)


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
def grid_scatter(start, stop, grid, cursor):
    """Place sprites ``start..stop-1`` at their slots (``cursor``: this chunk's next
    slot per cell): their ids into ``grid.items``."""
    cell_of = grid.cell_of
    items = grid.items
    for k in range(_U(start), _U(stop)):
        c = _U(cell_of[k])
        s = _U(cursor[c])
        cursor[c] = s + _U(1)
        items[s] = k


@njit(cache=True)
def grid_gather(start, stop, params, state, grid):
    """The snapshot of the sprites in grid slots ``start..stop-1``: plane u, v,
    unit heading u, v and species (the rows of ``grid.snapshot``, each
    contiguous in grid order), and their flags in ``grid.snapshot_flags``.

    Done slot by slot after the ids are placed, rather than while placing them:
    reads from scattered sprites overlap one another, where scattered writes
    into several rows would each fetch a cache line first. The species row is
    written (and read) only when species flock apart (``P_APART``)."""
    pos = state.position
    heading = state.heading
    snapshot = grid.snapshot
    image = params[P_PLANE] == PLANE_IMAGE
    apart = params[P_APART] > 0.0
    for s in range(_U(start), _U(stop)):
        k = _U(grid.items[s])
        hu = heading[k, 0]
        hv = heading[k, 1]
        norm = math.sqrt(hu * hu + hv * hv)
        inv = 1.0 / norm if norm > 1e-9 else 0.0
        snapshot[0, s] = pos[k, 0]
        snapshot[1, s] = pos[k, 1] if image else -pos[k, 2]
        snapshot[2, s] = hu * inv
        snapshot[3, s] = hv * inv
        if apart:  # (the species row is read only then)
            snapshot[4, s] = np.float32(state.bundle_index[k])
        grid.snapshot_flags[s] = grid.sprite_flags[k]


@njit(cache=True)
def strip_bases(params, grid):
    """First slot of each strip (``grid.strip_start[y, 0]``); returns their total
    length.

    Strip ``y`` holds, column by column, the cells of grid rows ``y - ring`` to
    ``y + ring``: so every sprite of row ``y`` finds all its flocking candidates,
    between two columns, in one run of strip ``y`` (see ``flock_range``). Each
    strip is followed by ``STRIP_COPY`` spare slots (see ``strip_build``).
    """
    cell_start = grid.cell_start
    strip_start = grid.strip_start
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
def strip_build(y_start, y_stop, params, grid):
    """Strips ``y_start..y_stop-1`` (see ``strip_bases``, which must run first):
    the snapshot rows copied column by column, and ``strip_start[y, x]`` the
    first slot of column ``x`` (``x = columns`` ends the strip).

    A cell is copied ``STRIP_COPY`` slots at a time, past its end if shorter
    (the next cell's copy overwrites the excess; the last one spills into the
    strip's spare slots): a loop of a fixed length, where one that ran for
    each cell's own few sprites would mispredict its exit at every cell.
    ``grid.snapshot`` has ``STRIP_COPY`` columns of slack to read past its end.
    """
    cell_start = grid.cell_start
    snapshot = grid.snapshot
    strip_start = grid.strip_start
    strips = grid.strips
    g_nu = int(params[P_GRID_GU])
    g_nv = int(params[P_GRID_GV])
    ring = int(params[P_GRID_RING])
    apart = params[P_APART] > 0.0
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
                        strips[0, o] = snapshot[0, i]
                        strips[1, o] = snapshot[1, i]
                        strips[2, o] = snapshot[2, i]
                        strips[3, o] = snapshot[3, i]
                        if apart:  # (the species row is read only then)
                            strips[4, o] = snapshot[4, i]
                    done += chunk
                    if done >= length:
                        break
                out += length
        strip_start[y, g_nu] = out


@njit(cache=True)
def build_grid_serial(n, params, state, grid, counts):
    """The grid (and its strips) of sprites ``0..n-1`` on one thread (``counts``:
    one row)."""
    grid_count(0, n, params, state, grid, counts[0])
    grid_offsets(counts, grid.cell_start)
    grid_scatter(0, n, grid, counts[0])
    grid_gather(0, n, params, state, grid)
    if params[P_HAS_PRED] == 0.0:
        strip_bases(params, grid)
        strip_build(0, grid.strip_start.shape[0], params, grid)


@njit(cache=True, parallel=True)
def build_grid_parallel(n, params, state, grid, counts):
    """The same grid on all threads, in ``counts.shape[0]`` chunks."""
    n_chunks = counts.shape[0]
    chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_count(start, min(start + chunk, n), params, state, grid, counts[c])
    grid_offsets(counts, grid.cell_start)
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_scatter(start, min(start + chunk, n), grid, counts[c])
    for c in prange(n_chunks):
        start = np.int64(c) * chunk
        grid_gather(start, min(start + chunk, n), params, state, grid)
    if params[P_HAS_PRED] == 0.0:
        strip_bases(params, grid)
        rows = grid.strip_start.shape[0]
        per = (rows + n_chunks - 1) // n_chunks
        for c in prange(n_chunks):
            y0 = np.int64(c) * per
            strip_build(min(y0, rows), min(y0 + per, rows), params, grid)
