"""Hill climbing by subsequence replacement (SCA 2002), several sprites in turns."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import _kernels as K

MODE_INSIDE, MODE_PREFIX, MODE_SUFFIX = 0, 1, 2


@dataclass
class HillStats:
    """What hill climbing did."""

    attempts: int = 0
    accepted: int = 0
    turns: int = 0
    seconds: float = 0.0
    stopped: str = ""
    #: Total cost after every accepted replacement (starting with the initial cost).
    trace: list = field(default_factory=list)
    attempts_by_sprite: list = field(default_factory=list)
    accepted_by_sprite: list = field(default_factory=list)


class HillClimber:
    """Improves the sequences of all sprites by replacing subsequences.

    Each attempt picks ``k < l`` at random and replaces the inside of
    ``s_k .. s_l`` with the best path through a middle node ``t`` in
    ``F(s_k) ∩ B(s_l)`` (the tables' cheapest paths from ``s_k`` to ``t`` and from
    ``t`` into ``s_l``), or replaces a prefix through ``B(s_l)`` (when the start
    pose is free) or a suffix through ``F(s_k)``. A replacement may be longer or
    shorter than what it replaces: the sequence is then cut at the end, or
    continued by free play. The replacement is kept only if the sprite's total
    cost (smoothness plus every term that involves it, against the other sprites'
    current plans) falls.

    Sprites take turns of ``turn`` attempts each. A sprite whose last
    ``patience`` attempts all failed is at a local optimum and sits out until
    another sprite changes. Stops when every sprite is at a local optimum, has
    used its ``iterations`` attempts, or at the deadline.
    """

    def __init__(self, problem, evaluator, tables, next_node, rng):
        self.problem = problem
        self.evaluator = evaluator
        self.tables = tables
        self.tables_tuple = (tables.fwd_nodes.astype(np.int64), tables.fwd_parent.astype(np.int64),
                             tables.fwd_hops.astype(np.int64), tables.bwd_nodes.astype(np.int64),
                             tables.bwd_parent.astype(np.int64),
                             tables.bwd_hops.astype(np.int64))
        self.next_node = np.asarray(next_node, dtype=np.int64)
        self.rng = rng
        self.marks = np.full(problem.graph.n_nodes, -1, dtype=np.int64)
        # Spans up to about twice the tables' reach: longer ones rarely have a
        # middle node in both tables.
        self.max_span = max(4, 2 * tables.max_hops())

    def _pick(self, n, free_start):
        """(mode, k, l) of one attempt."""
        rng = self.rng
        span_max = min(self.max_span, n - 1)
        r = rng.random()
        if r < 0.1 and free_start:
            return MODE_PREFIX, 0, int(rng.integers(1, span_max + 1))
        if r < 0.2 or span_max < 2:
            k = int(rng.integers(max(0, n - 1 - span_max), n - 1))
            return MODE_SUFFIX, k, n - 1
        span = int(rng.integers(2, span_max + 1))
        k = int(rng.integers(0, n - span))
        return MODE_INSIDE, k, k + span

    def attempt(self, i, seq, current, others, planned):
        """One replacement attempt for sprite ``i``: ``(new_seq or None, new_cost)``."""
        n = seq.shape[0]
        mode, k, l = self._pick(n, self.problem.start_nodes[i] < 0)
        cands = K.replacement_candidates(seq, k, l, mode, self.tables_tuple, self.next_node,
                                         self.marks, self.tables.size)
        if cands.shape[0] == 0:
            return None, current
        costs = self.evaluator.cost(i, cands, others, planned)
        best = int(np.argmin(costs))
        # Accept only a clear decrease (not float noise).
        if costs[best] < current - 1e-9 * max(1.0, abs(current)):
            return cands[best].copy(), float(costs[best])
        return None, current

    def run(self, sequences, iterations: int, turn: int = 100, patience: int = 400,
            deadline: float | None = None, progress=None, total_cost=None) -> HillStats:
        """Improve ``sequences`` (S, n) in place.

        Parameters
        ----------
        sequences : ndarray (S, n)
        iterations : int
            Attempts per sprite at most.
        turn : int
            Attempts per turn.
        patience : int
            Failed attempts in a row after which a sprite counts as at a local optimum.
        deadline : float, optional
            ``time.perf_counter()`` value at which to stop.
        progress : callable, optional
            Called with the number of attempts made.
        total_cost : callable, optional
            ``total_cost(sequences) -> float``; if given, the exact total is recorded
            in ``trace`` after every accepted replacement (slower; for tests).
        """
        p = self.problem
        s_count = sequences.shape[0]
        stats = HillStats(attempts_by_sprite=[0] * s_count, accepted_by_sprite=[0] * s_count)
        t_start = time.perf_counter()
        planned = np.ones(s_count, dtype=bool)
        others = np.stack([self.evaluator.positions(i, sequences[i])[0]
                           for i in range(s_count)])
        fails = [0] * s_count
        running_total = total_cost(sequences) if total_cost else None
        if running_total is not None:
            stats.trace.append(running_total)
        order = list(p.order)
        stats.stopped = "iterations"
        while True:
            active = [i for i in order if stats.attempts_by_sprite[i] < iterations
                      and fails[i] < patience]
            if not active:
                if all(stats.attempts_by_sprite[i] >= iterations for i in order):
                    stats.stopped = "iterations"
                else:
                    stats.stopped = "local optimum"
                break
            out_of_time = False
            for i in active:
                stats.turns += 1
                current = float(self.evaluator.cost(i, sequences[i][None], others, planned)[0])
                improved = False
                for _ in range(min(turn, iterations - stats.attempts_by_sprite[i])):
                    if deadline is not None and time.perf_counter() >= deadline:
                        out_of_time = True
                        break
                    new, cost = self.attempt(i, sequences[i], current, others, planned)
                    stats.attempts += 1
                    stats.attempts_by_sprite[i] += 1
                    if progress is not None:
                        progress(1)
                    if new is None:
                        fails[i] += 1
                        if fails[i] >= patience:
                            break
                        continue
                    sequences[i] = new
                    others[i] = self.evaluator.positions(i, new)[0]
                    current = cost
                    fails[i] = 0
                    improved = True
                    stats.accepted += 1
                    stats.accepted_by_sprite[i] += 1
                    if total_cost is not None:
                        stats.trace.append(total_cost(sequences))
                if improved and s_count > 1:
                    # The others' costs changed with this sprite: give them another go.
                    for j in range(s_count):
                        if j != i:
                            fails[j] = 0
                if out_of_time:
                    break
            if out_of_time:
                stats.stopped = "time budget"
                break
        stats.seconds = time.perf_counter() - t_start
        return stats
