"""Planning a scene: initial search, hill climbing in turns, and the resulting plan."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ._beam import beam_search
from ._dijkstra import path_tables
from ._evaluate import Evaluator
from ._hill import HillClimber, HillStats
from ._problem import Problem, build_problem
from ._random_play import continuation, random_play
from ._terms import FORBIDDEN, CollisionTerm

#: Hop cost of the cheapest-path tables, in cost units: among the free original
#: successors the nearer come first, so a row holds both the run ahead and jumps.
TABLE_HOP_COST = 0.1
PLAN_FORMAT = "vsprite-plan"
PLAN_VERSION = 1


@dataclass
class Plan:
    """The chosen sequences and positions of every sprite.

    Attributes
    ----------
    problem : Problem
    nodes : ndarray (S, n)
        Animation-graph nodes per sprite and step.
    positions : ndarray (S, n, 2)
        Motion-plane positions (world units).
    stats : dict
        Timings and counters of the searches.
    """

    problem: Problem
    nodes: np.ndarray
    positions: np.ndarray
    stats: dict = field(default_factory=dict)
    hill: HillStats | None = None

    @property
    def sprites(self) -> np.ndarray:
        """Bundle sprite (tile) of each sprite and step, (S, n)."""
        return self.problem.graph.sprite[self.nodes]

    @property
    def backward(self) -> np.ndarray:
        """Whether each step plays its sprite backward, (S, n)."""
        return self.problem.graph.backward[self.nodes]

    def world_positions(self) -> np.ndarray:
        """World positions (S, n, 3)."""
        return np.stack([self.problem.world_positions(self.positions[i], i)
                         for i in range(self.nodes.shape[0])])

    def breakdown(self) -> dict:
        """Cost by sprite and term: ``{"total", "sprites": [{"id", "smoothness",
        "terms": {label: cost}, "total"}], "terms": {label: cost}, "collisions"}``.
        Pair terms are split between their sprites (a follow term is the
        follower's)."""
        p = self.problem
        ev = Evaluator(p)
        planned = np.ones(self.nodes.shape[0], dtype=bool)
        sprites, by_term = [], {}
        total = 0.0
        for i in range(self.nodes.shape[0]):
            cost, parts = ev.cost(i, self.nodes[i][None], self.positions, planned,
                                  share=True, breakdown=True)
            terms = {}
            for key, value in parts.items():
                if key == "smoothness":
                    continue
                terms[key.label] = terms.get(key.label, 0.0) + float(value[0])
                by_term[key.label] = by_term.get(key.label, 0.0) + float(value[0])
            sprites.append({"id": p.ids[i], "smoothness": float(parts["smoothness"][0]),
                            "terms": terms, "total": float(cost[0]),
                            "jumps": int(self.jumps(i)),
                            "backward_frames": int(self.backward[i].sum())})
            total += float(cost[0])
        collisions = {t.label: t.collisions(self.positions) for t in p.terms
                      if isinstance(t, CollisionTerm)}
        return {"total": total, "sprites": sprites, "terms": by_term,
                "collisions": collisions}

    def total_cost(self) -> float:
        return self.breakdown()["total"]

    def jumps(self, i: int) -> int:
        """Transitions of sprite ``i`` that are not the footage's own next frame."""
        s = self.sprites[i]
        b = self.backward[i]
        run = self.problem.bundle.run
        step = np.where(b[1:], -1, 1)
        natural = (s[1:] == s[:-1] + step) & (run[np.clip(s[1:], 0, None)] == run[s[:-1]]) \
            & (b[1:] == b[:-1])
        return int((~natural).sum())

    def to_json(self) -> dict:
        """The plan as a JSON-ready dict (``--plan``)."""
        p = self.problem
        b = self.breakdown()
        world = self.world_positions()
        frame = np.asarray(p.bundle.frame)
        out = {
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "bundle": str(p.bundle.path) if p.bundle.path else None,
            "scene": p.scene.file,
            "fps": p.fps,
            "steps": int(p.n),
            "plane": p.plane,
            "body_length": round(float(p.body), 6),
            "cost_unit": float(p.unit),
            "seed": int(p.scene.search.seed),
            "cost": {"total": b["total"], "terms": b["terms"], "collisions": b["collisions"]},
            "sprites": [],
        }
        for i in range(self.nodes.shape[0]):
            s = self.sprites[i]
            out["sprites"].append({
                "id": p.ids[i],
                "sprite": s.tolist(),
                "source_frame": frame[s].tolist(),
                "backward": self.backward[i].astype(int).tolist(),
                "position": np.round(world[i], 4).tolist(),
                "cost": b["sprites"][i],
            })
        return out


def total_cost(problem, evaluator, sequences) -> float:
    """Exact total cost of all sprites' sequences ``(S, n)`` (each term once)."""
    s_count = sequences.shape[0]
    positions = np.stack([evaluator.positions(i, sequences[i])[0] for i in range(s_count)])
    planned = np.ones(s_count, dtype=bool)
    return float(sum(evaluator.cost(i, sequences[i][None], positions, planned, share=True)[0]
                     for i in range(s_count)))


def plan_scene(scene, bundle, progress: bool | None = None, problem: Problem | None = None,
               trace: bool = False, **overrides) -> Plan:
    """Find sprite sequences for a scene.

    The initial plan comes from beam search (or random play, ``method =
    "random"``), one sprite at a time in planning order, each against the sprites
    planned before it. Hill climbing then improves all sprites in turns until
    every sprite is at a local optimum, the iterations are used or the time
    budget is spent.

    Parameters
    ----------
    scene : Scene
    bundle : Bundle
    progress : bool or None
        Progress bars (None: on a terminal only).
    problem : Problem, optional
        A problem already built from ``scene`` and ``bundle``.
    trace : bool
        Record the exact total cost after every accepted replacement in
        ``plan.hill.trace`` (slow; for tests).
    **overrides
        Replace :class:`SearchSettings` fields (``beam_width=10``, ``iterations=0``).

    Notes
    -----
    The same scene, bundle and seed give the same plan, unless the time budget
    cuts hill climbing short (how far it gets then depends on the machine).
    """
    from vsprite.io import progress as tqdm

    settings = replace(scene.search, **overrides) if overrides else scene.search
    t0 = time.perf_counter()
    deadline = t0 + settings.time_budget
    p = problem if problem is not None else build_problem(scene, bundle)
    ev = Evaluator(p)
    rng = np.random.default_rng(settings.seed)
    s_count = p.n_sprites
    nodes = np.zeros((s_count, p.n), dtype=np.int64)
    positions = np.zeros((s_count, p.n, 2))
    planned = np.zeros(s_count, dtype=bool)
    stats = {"method": settings.method, "steps": p.n, "sprites": s_count,
             "nodes": p.graph.n_nodes, "edges": p.graph.n_edges}

    disable = None if progress is None else not progress
    t1 = time.perf_counter()
    with tqdm(total=p.n * s_count, desc=f"{settings.method} search", unit="step",
              disable=disable, leave=False) as bar:
        for i in p.order:
            if settings.method == "beam":
                seq = beam_search(p, i, positions, planned, settings.beam_width,
                                  progress=bar.update)
            else:
                seq, _ = random_play(p, ev, i, positions, planned, settings.samples, rng)
                bar.update(p.n)
            nodes[i] = seq
            positions[i] = ev.positions(i, seq)[0]
            planned[i] = True
    stats["initial_seconds"] = time.perf_counter() - t1
    plan = Plan(p, nodes, positions, stats)
    stats["initial_cost"] = plan.total_cost()

    if settings.iterations > 0:
        t2 = time.perf_counter()
        extra = None
        if p.graph.has_backward:
            # Rank backward paths behind forward ones in the tables, as the terms will.
            extra = np.where(p.graph.backward[p.graph.target], p.unit, 0.0) + np.where(
                p.graph.reversal, 2 * p.unit, 0.0)
        tables = path_tables(p.graph, settings.table_size, TABLE_HOP_COST * p.unit, extra)
        stats["table_seconds"] = time.perf_counter() - t2
        climber = HillClimber(p, ev, tables, continuation(p), rng)
        with tqdm(total=settings.iterations * s_count, desc="hill climbing", unit="try",
                  disable=disable, leave=False) as bar:
            hill = climber.run(nodes, settings.iterations, settings.turn, settings.patience,
                               deadline=deadline, progress=bar.update,
                               total_cost=(lambda seqs: total_cost(p, ev, seqs)) if trace
                               else None)
        for i in range(s_count):
            positions[i] = ev.positions(i, nodes[i])[0]
        plan.hill = hill
        stats.update(hill_seconds=hill.seconds, attempts=hill.attempts,
                     accepted=hill.accepted, turns=hill.turns, stopped=hill.stopped)
    stats["cost"] = plan.total_cost()
    stats["seconds"] = time.perf_counter() - t0
    if stats["cost"] >= FORBIDDEN:
        stats["forbidden"] = True
    return plan
