"""Direction tables between the bundle's own: steering at any goal, not only eight.

A bundle holds value tables for a few compass directions (8 by default). A goal
half-way between two of them was steered by blending the two tables' costs, and
a blend of two policies is no policy that heads half-way: on the default fish
the walk swung between the two compass directions (median heading error 15 to
17 degrees at the 16 half-way goals, against 1.5 to 2 at the compass goals).
So the world solves, once per bundle, tables for directions that split every
gap wider than ``MAX_GAP_DEG``, with the bundle's direction term (times
``DIRECTION_GAIN``) and the same Bellman equation (FORMAT.md), and the kernels
interpolate between the nearest two of the finer set.

The solver is policy iteration, exact for this deterministic problem and a few
rounds of ``O(E)`` each: the kernels of :mod:`vsprite.sim.policy`, which ``vsprite
build`` solves the bundle's own tables with, started from the greedy policy of
the two neighbours' mean values.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from .policy import solve_table

#: Gaps between table directions wider than this are split into equal parts.
MAX_GAP_DEG = 22.5 + 1e-6
#: The solved tables' direction term, as a multiple of the bundle's ``delta``
#: (all of them, the bundle's own directions solved again, so that the tables
#: the kernels interpolate between weigh heading alike). Measured on the default
#: fish, gain 1 -> 2: half-way heading error 7.2 -> 5.8 deg, compass 1.9 -> 1.8,
#: jitter 0.94 -> 1.03x the footage's, jumps 16 -> 20% of transitions; gain 3
#: let a short loop through (10 steps, at a half-way goal).
DIRECTION_GAIN = 2.0

_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def refined_tables(bundle, max_gap_deg: float = MAX_GAP_DEG):
    """``(directions, direction_cost, value_direction)``: the bundle's directions
    plus solved ones in every gap wider than ``max_gap_deg``, every table with the
    direction term ``DIRECTION_GAIN * delta`` (float32). A bundle with no such
    gap keeps its own tables. Cached per bundle."""
    key = (round(float(max_gap_deg), 9), float(DIRECTION_GAIN))
    per_bundle = _cache.setdefault(bundle, {})
    if key not in per_bundle:
        per_bundle[key] = _solve(bundle, math.radians(max_gap_deg))
    return per_bundle[key]


def _solve(bundle, max_gap):
    directions = np.asarray(bundle.directions, np.float64)
    dcost = np.asarray(bundle.direction_cost, np.float64)
    values = np.asarray(bundle.value_direction, np.float64)
    n_dir = len(directions)
    gaps = np.diff(np.append(directions, directions[0] + 2 * np.pi))
    if n_dir < 2 or (gaps <= max_gap * (1 + 1e-4)).all():
        return bundle.directions, bundle.direction_cost, bundle.value_direction
    delta, share = _direction_term(bundle, directions, dcost)
    delta *= DIRECTION_GAIN
    heading = np.arctan2(bundle.velocity[:, 1], bundle.velocity[:, 0]).astype(np.float64)
    offsets = np.ascontiguousarray(bundle.edge_offsets, np.int64)
    target = np.ascontiguousarray(bundle.edge_target, np.int64)
    cost = np.ascontiguousarray(bundle.edge_cost, np.float64)
    alpha = float(bundle.alpha)
    out_dir, out_cost, out_values = [], [], []

    def solve(node_cost, v):
        """The table of one direction term, started from the greedy policy of ``v``."""
        return node_cost, solve_table(offsets, target, cost, node_cost, alpha, v,
                                      values.shape[1])

    for a in range(n_dir):
        b = (a + 1) % n_dir
        out_dir.append(directions[a])
        if DIRECTION_GAIN != 1.0:
            c, lv = solve(DIRECTION_GAIN * dcost[a], DIRECTION_GAIN * values[a, 0])
            out_cost.append(c)
            out_values.append(lv)
        else:
            out_cost.append(dcost[a])
            out_values.append(values[a])
        # (The tolerance absorbs float32 directions: 45 degrees stays 2 parts.)
        parts = int(math.ceil(gaps[a] / max_gap - 1e-4))
        for p in range(1, parts):
            w = p / parts
            theta = directions[a] + w * gaps[a]
            diff = np.abs((heading - theta + np.pi) % (2 * np.pi) - np.pi)
            node_cost = delta * (share * diff + (1.0 - share) * (np.pi / 2))
            v = DIRECTION_GAIN * ((1 - w) * values[a, 0] + w * values[b, 0])
            node_cost, levels = solve(node_cost, v)
            out_dir.append(theta % (2 * np.pi))
            out_cost.append(node_cost)
            out_values.append(levels)
    order = np.argsort(np.array(out_dir), kind="stable")
    as_f32 = np.float32
    return (np.array(out_dir, np.float64)[order].astype(as_f32),
            np.array(out_cost)[order].astype(as_f32),
            np.array(out_values)[order].astype(as_f32))


def _direction_term(bundle, directions, dcost):
    """The bundle's direction term, read back from its own table:
    ``dcost = delta * (s * d + (1 - s) * pi / 2)`` with ``d`` the angle from the
    direction and ``s`` the sprite's share of a full heading (FORMAT.md:
    ``delta``, ``still_speed``). Returns ``delta`` and ``s`` per sprite, fitted
    where the metadata lack them (bundles from other producers)."""
    heading = np.arctan2(bundle.velocity[:, 1], bundle.velocity[:, 0]).astype(np.float64)
    diff = np.abs((heading[None, :] - directions[:, None] + np.pi) % (2 * np.pi) - np.pi)
    delta = bundle.meta.get("delta")
    if delta is None:
        # The steepest slope of the term over the directions, per sprite: a
        # moving sprite's cost grows by delta per radian.
        spread = diff.max(0) - diff.min(0)
        slope = (dcost.max(0) - dcost.min(0)) / np.maximum(spread, 1e-9)
        delta = float(np.max(slope)) if slope.size else 1.0
    delta = max(float(delta), 1e-12)
    # s per sprite: least squares of dcost/delta - pi/2 = s (d - pi/2).
    x = diff - np.pi / 2
    y = dcost / delta - np.pi / 2
    share = np.clip((x * y).sum(0) / np.maximum((x * x).sum(0), 1e-12), 0.0, 1.0)
    return delta, share
