"""Analysis of a clip into a video texture: distances, graph, future cost, loops, symmetry.

Stages, all shared with the sprite pipeline where the method is the same:

1. Frame distances ``D`` by blocked float32 matrix products
   (:func:`vsprite.precompute.costs.frame_features`, :func:`vsprite.precompute.costs.distance_matrix`).
2. The binomial dynamics window and the transition costs
   ``C[i->j] = sum_k w_k D[i+1+k, j+k]`` (:func:`vsprite.precompute.costs.transition_cost_matrix`),
   raised to ``p``.
3. Candidates: per frame the best ``top_k`` local minima (``+-local_window``)
   (:func:`vsprite.precompute.costs.topk_from_matrix`); ``sigma`` is a multiple of their
   mean non-zero cost.
4. Pruning against the original successor by the relative threshold
   (:func:`vsprite.precompute.graph.prune_candidates`).
5. Dead ends (the pruning may leave the clip's last frame without a transition):
   the largest strongly connected component
   (:func:`vsprite.precompute.graph.largest_scc`) is made closed: edges that leave it are
   dropped, and frames that could no longer reach it get, cheapest first, one
   more jump each until all do (:func:`vsprite.precompute.graph.close_to_component`).
   All frames stay in the texture (symmetric playback needs the original order);
   playback starts inside the component and never leaves it.
   Without the restriction, a frame left with no transition keeps its cheapest
   candidate (:func:`vsprite.precompute.graph.fill_dead_ends`).
6. Future cost by value iteration, ``F = C^p + alpha min_k F[j->k]``
   (:func:`vsprite.precompute.graph.value_iteration`).
7. Per mode: the video loop (:mod:`._loops`) from the candidates' backward
   jumps; the symmetry analysis (:mod:`._symmetry`). Symmetric mode alone skips
   stages 1-6 (only mirrored pairs of frames are compared), which is what makes
   it much cheaper, and stores the original order as its graph.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vsprite.errors import VspriteError
from vsprite.precompute.costs import (Candidates, binomial_weights, distance_matrix, frame_features,
                              pair_distances, successor_distances, topk_from_matrix,
                              transition_cost_matrix)
from vsprite.precompute.graph import (EdgeList, close_to_component, edges_from_arrays, fill_dead_ends,
                              largest_scc, prune_candidates, value_iteration)

from ._loops import VideoLoop, find_loop, primitive_loops
from ._options import MODES, TextureOptions
from ._symmetry import Symmetry, analyse_symmetry


@dataclass
class TextureAnalysis:
    """Everything computed about a clip.

    Attributes
    ----------
    frames : ndarray, uint8, shape (N, H, W, 3)
    fps : float
    mode : str
    options : TextureOptions
    graph : EdgeList
        The playable transition graph (edge costs ``C^p``).
    value : ndarray, float64, shape (N,)
        Future cost ``V[j] = min_k F[j->k]`` (zeros without future cost).
    sigma : float
        Temperature in cost units.
    cost_unit : float
        Mean non-zero candidate cost (the unit of ``options.sigma``).
    start : int
        First frame of playback (inside the closed component).
    successor_distance : ndarray, float64, shape (N-1,)
        ``D[i, i+1]``.
    distance, cost : ndarray or None
        ``D`` and ``C^p`` (N x N float32), when the all-pairs stages ran.
    candidates : Candidates or None
    closed : ndarray of bool or None
        The closed component random play stays in.
    loop : VideoLoop or None
    symmetry : Symmetry or None
    timings : dict
        Seconds per stage (not stored in files: they would change the bytes).
    """

    frames: np.ndarray
    fps: float
    mode: str
    options: TextureOptions
    graph: EdgeList
    value: np.ndarray
    sigma: float
    cost_unit: float
    start: int
    successor_distance: np.ndarray
    distance: np.ndarray | None = None
    cost: np.ndarray | None = None
    candidates: Candidates | None = None
    closed: np.ndarray | None = None
    loop: VideoLoop | None = None
    symmetry: Symmetry | None = None
    timings: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.frames.shape[0])

    def transition_cost(self, i, j):
        """``C[i->j]^p`` (needs the all-pairs stages)."""
        if self.cost is None:
            raise ValueError("transition costs were not computed (symmetric mode)")
        return self.cost[i, j]

    def statistics(self) -> dict:
        g = self.graph
        src = g.source()
        jumps = int(np.count_nonzero(g.target != src + 1))
        out = {
            "frames": self.n_frames,
            "edges": g.n_edges,
            "jumps": jumps,
            "mean_successors": float(g.n_edges / max(self.n_frames, 1)),
            "sigma": float(self.sigma),
            "cost_unit": float(self.cost_unit),
            "median_successor_distance": float(np.median(self.successor_distance)),
            "max_successor_distance": float(np.max(self.successor_distance)),
            "start": int(self.start),
        }
        if self.closed is not None:
            out["closed_fraction"] = float(self.closed.mean())
        if self.loop is not None:
            out["loop_length"] = self.loop.length
            out["loop_jumps"] = int(self.loop.jumps.shape[0])
            out["loop_cost"] = self.loop.cost
        if self.symmetry is not None:
            out["symmetry_points"] = int(self.symmetry.points.shape[0])
        return out


#: Largest all-pairs matrices (``D`` and ``C``, float32) the analysis will hold.
MAX_MATRIX_BYTES = 8 << 30


def check_clip(frames: np.ndarray, options: TextureOptions, name: str = "clip",
               mode: str = "random") -> None:
    """Raise :class:`VspriteError` if ``frames`` cannot be analysed with ``options``."""
    frames = np.asarray(frames)
    if frames.dtype != np.uint8 or frames.ndim != 4 or frames.shape[-1] != 3:
        raise VspriteError(f"{name}: frames must be (N, H, W, 3) uint8 RGB")
    n = frames.shape[0]
    need = options.min_frames(mode)
    if n < need:
        raise VspriteError(f"{name}: only {n} frames; a video texture needs at "
                           f"least {need} with these settings (use a longer clip or a wider "
                           f"--start/--end range)")
    if mode != "symmetric" and 8 * n * n > MAX_MATRIX_BYTES:
        raise VspriteError(f"{name}: {n} frames would need {8 * n * n / 2**30:.0f} GiB for the "
                           f"all-pairs distances; analyse a shorter range (--start/--end) or "
                           f"use --mode symmetric")


def end_jump(frames: np.ndarray, window: int, local_window: int) -> tuple[int, float]:
    """The cheapest jump from the last frame, by the windowed cost, without all pairs.

    ``C[N-1 -> j] = sum_k w_k D[N+k, j+k]`` over the taps that exist (``k < 0``),
    for targets ``j`` more than ``local_window`` frames before the missing
    successor ``N``. Returns ``(j, C)``.
    """
    n = frames.shape[0]
    w = binomial_weights(window)
    targets = np.arange(window, max(window + 1, n - local_window))
    acc = np.zeros(targets.shape[0])
    wsum = 0.0
    for t in range(window):          # taps k = -window .. -1
        k = t - window
        acc += w[t] * pair_distances(frames, np.full(targets.shape[0], n + k), targets + k)
        wsum += w[t]
    best = int(np.argmin(acc))
    return int(targets[best]), float(acc[best] / wsum)


def chain_graph(frames: np.ndarray, options: TextureOptions,
                successor: np.ndarray) -> tuple[EdgeList, float]:
    """The original order as a graph (symmetric mode): ``i -> i+1``, and from the last
    frame its cheapest jump back (:func:`end_jump`), so that random play of a
    symmetric texture is the clip looped. Returns the graph and the cost unit
    (the mean original step ``D[i, i+1]^p``) for sigma."""
    n = frames.shape[0]
    j, back = end_jump(frames, options.window, options.local_window)
    src = np.r_[np.arange(n - 1), n - 1]
    tgt = np.r_[np.arange(1, n), j]
    cst = np.r_[np.zeros(n - 1), back ** options.power]
    unit = float(np.mean(successor ** options.power)) or 1.0
    return edges_from_arrays(src, tgt, cst, n), unit


def analyse(frames: np.ndarray, fps: float, mode: str = "random",
            options: TextureOptions = TextureOptions(), name: str = "clip",
            progress: bool | None = None) -> TextureAnalysis:
    """Analyse a clip for the given playback mode.

    Parameters
    ----------
    frames : ndarray, uint8, shape (N, H, W, 3)
        The whole clip in memory.
    fps : float
        Its frame rate.
    mode : {"random", "loop", "symmetric", "hybrid"}
    options : TextureOptions
    name : str
        For error messages.
    progress : bool or None
        Progress bars (None: only on a terminal).

    Raises
    ------
    VspriteError
        A clip too short, invalid options, a graph without a cycle, no loop.
    """
    import time

    if mode not in MODES:
        raise VspriteError(f"unknown mode {mode!r}; use one of {', '.join(MODES)}")
    options.check()
    check_clip(frames, options, name, mode)
    frames = np.ascontiguousarray(frames)
    n = frames.shape[0]
    timings = {}
    clock = time.perf_counter()
    features = frame_features(frames)
    successor = successor_distances(features)
    next_in_run = np.ones(n, dtype=bool)
    next_in_run[-1] = False

    if mode == "symmetric":
        graph, unit = chain_graph(frames, options, successor)
        symmetry = analyse_symmetry(frames, options.symmetry_filter, options.symmetry_threshold,
                                    options.symmetry_window)
        timings["symmetry"] = time.perf_counter() - clock
        sigma = options.sigma * unit
        value = value_iteration(graph, options.alpha).value if options.future_cost \
            else np.zeros(n)
        return TextureAnalysis(frames, float(fps), mode, options, graph, value, sigma, unit, 0,
                               successor, symmetry=symmetry, timings=timings)

    distance = distance_matrix(features, progress=progress)
    timings["distances"] = time.perf_counter() - clock
    clock = time.perf_counter()
    cost = transition_cost_matrix(distance, options.window, next_in_run)
    if options.power != 1.0:
        np.power(cost, np.float32(options.power), out=cost)
    # The last frame is held to the local-window rule like every other (no
    # stutter back by a few frames), by the candidate selection itself.
    candidates = topk_from_matrix(cost, next_in_run, k=options.top_k,
                                  local_window=options.local_window)
    unit = candidates.mean_nonzero_cost() or float(np.mean(successor)) or 1.0
    sigma = options.sigma * unit
    edges = prune_candidates(candidates.target, candidates.cost, next_in_run, sigma,
                             options.keep_ratio)
    closed = None
    if options.restrict_scc:
        closed = largest_scc(edges)
        if closed.sum() < 2:
            raise VspriteError(f"{name}: the transition graph has no cycle, so playback would "
                               f"reach a dead end (try a smaller --keep-ratio, a larger "
                               f"--sigma or a longer clip)")
        edges = close_to_component(edges, closed, candidates.target, candidates.cost, cost,
                                   options.local_window, next_in_run, name, "frame")
    else:
        edges = fill_dead_ends(edges, candidates.target, candidates.cost, name, "frame")
    if options.future_cost:
        value = value_iteration(edges, options.alpha, tol=1e-9 * max(unit, 1e-12)).value
    else:
        value = np.zeros(n)
    start = int(np.argmax(closed)) if closed is not None else 0
    timings["graph"] = time.perf_counter() - clock
    analysis = TextureAnalysis(frames, float(fps), mode, options, edges, value, sigma, unit,
                               start, successor, distance=distance, cost=cost,
                               candidates=candidates, closed=closed, timings=timings)
    if mode == "loop":
        clock = time.perf_counter()
        loops = primitive_loops(candidates.target, candidates.cost, options.max_length,
                                options.loop_candidates)
        try:
            analysis.loop = find_loop(loops, options.max_length)
        except VspriteError as exc:
            raise VspriteError(f"{name}: {exc}") from None
        timings["loop"] = time.perf_counter() - clock
    if mode == "hybrid":
        clock = time.perf_counter()
        analysis.symmetry = analyse_symmetry(frames, options.symmetry_filter,
                                             options.symmetry_threshold,
                                             options.symmetry_window, distance=distance)
        timings["symmetry"] = time.perf_counter() - clock
    return analysis
