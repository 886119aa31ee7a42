"""The drivers: several simulation steps of a whole world, on one thread or all.

One step is three passes: the grid (only when some sprite flocks,
``vsprite.sim._grid``), the flocking goals (``vsprite.sim._flocking``), and the
step proper (``vsprite.sim._step``). The parallel driver (``prange``) and the
serial ones give bit-identical trajectories on any processor and any number of
threads, by design:

- every layout, the strips included, is the same for any number of chunks, and
  each sprite's sums run over its own neighbours in grid order, never across
  chunks (no reduction whose order follows the threads);
- no trajectory kernel is compiled with ``fastmath``: LLVM inlines a kernel into
  each driver and optimises each copy on its own, and with reassociation or
  fused multiply-adds allowed two copies of the same loop may round differently
  (the serial and parallel flocking goals of one world once differed by 1e-6 on
  an AMD EPYC). Without it every copy computes exactly IEEE's result.

Small worlds use a serial driver, since starting a parallel loop costs more than stepping a few thousand sprites; a
small world where no sprite flocks uses the one without the grid and flocking
passes, so that a first run (``vsprite play``, one creature after the mouse)
does not compile them: 3.8 of the 17 s that run spent compiling.
"""

from __future__ import annotations

import numpy as np
from numba import njit
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ._choice import max_out_degree
from ._contract import GRID_PARALLEL_MIN, P_GRID_GU, P_GRID_GV, P_USE_GRID, PLAN_ROWS, STEP_BLOCK
from ._flocking import flock_parallel, flock_range
from ._grid import build_grid_parallel, build_grid_serial
from ._step import step_parallel, step_range


@njit(cache=True)
def scratch_size(edge_offsets):
    """Length of a step's scratch row: the largest out-degree, then the plan."""
    return max_out_degree(edge_offsets) + PLAN_ROWS * STEP_BLOCK


@njit(cache=True)
def run_steps_serial(first_step, steps, n, params, state, tables, obstacles, memory):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, single-threaded, where no sprite flocks (``P_USE_GRID`` 0)."""
    scratch = np.empty(scratch_size(tables.edge_offsets), np.float64)
    for step in range(first_step, first_step + steps):
        step_range(0, n, step, params, state, tables, obstacles, scratch, memory)


@njit(cache=True)
def run_flocking_steps_serial(first_step, steps, n, params, state, tables, obstacles, grid,
                              memory):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, single-threaded: the grid and the flocking goals, then the step."""
    scratch = np.empty(scratch_size(tables.edge_offsets), np.float64)
    counts = np.empty((1, int(params[P_GRID_GU]) * int(params[P_GRID_GV])), np.int32)
    for step in range(first_step, first_step + steps):
        build_grid_serial(n, params, state, grid, counts)
        flock_range(0, n, step, params, grid, state.flock_goal)
        step_range(0, n, step, params, state, tables, obstacles, scratch, memory)


@njit(cache=True)
def run_steps_parallel(first_step, steps, n, params, state, tables, obstacles, grid,
                       grid_chunks, memory):
    """Simulation steps ``first_step ..`` (``steps`` of them) of sprites
    ``0..n-1``, on all threads (the grid in ``grid_chunks`` chunks)."""
    # More chunks than threads balance the load (flocking costs vary), few enough
    # that the per-chunk call overhead stays negligible.
    n_chunks = min(64, max(n // 512, 1))
    scratch = np.empty((n_chunks, scratch_size(tables.edge_offsets)), np.float64)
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
                build_grid_parallel(n, params, state, grid, counts)
            else:
                build_grid_serial(n, params, state, grid, counts)
            flock_parallel(step, n, n_chunks, params, grid, state.flock_goal)
        step_parallel(step, n, n_chunks, params, state, tables, obstacles, scratch, memory)
