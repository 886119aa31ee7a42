"""Scripted (offline) animation of video sprites: scene files, constraints, searches.

An animator describes what should happen in a TOML scene (``demos/scenes/README.md``
documents the format); the searches of SPEC section 9 find the sprite sequences
that do it as smoothly as the footage allows, and ``vsprite animate`` renders them
with the engine's renderer.

Scenes
    :func:`load_scene`, :func:`parse_scene` -> :class:`Scene`;
    :func:`build_problem` binds a scene to a bundle -> :class:`Problem`.
Graph
    :func:`build_graph` -> :class:`AnimGraph` (backward playback as extra nodes);
    :func:`body_length`, :func:`cost_unit`.
Searches
    :func:`random_walks` / :func:`random_play` (Monte Carlo over ``exp(-F/sigma)``),
    :func:`beam_search`, :func:`shortest_path` and :func:`distances` (Dijkstra),
    :func:`path_tables` -> :class:`PathTables` (N cheapest paths forward from and
    backward into every node), :class:`HillClimber` (subsequence replacement,
    several sprites in turns), and :func:`plan_scene` which runs them -> :class:`Plan`.
Output
    :func:`render_plan` draws a plan with :class:`vsprite.render.Renderer`.

Example
-------
>>> from vsprite import load_bundle
>>> from vsprite.precompute.animate import load_scene, plan_scene, render_plan
>>> scene = load_scene("demos/scenes/follow_curve.toml")          # doctest: +SKIP
>>> plan = plan_scene(scene, load_bundle())                         # doctest: +SKIP
>>> render_plan(plan, "fish.mp4")                                   # doctest: +SKIP
"""

from ._beam import beam_search
from ._curves import CURVES, Curve, make_curve
from ._dijkstra import PathTables, distances, path_tables, shortest_path
from ._evaluate import Evaluator
from ._graph import AnimGraph, body_length, build_graph, cost_unit
from ._hill import HillClimber, HillStats
from ._plan import Plan, plan_scene
from ._problem import Problem, build_problem
from ._random_play import continuation, random_play, random_walks
from ._render import render_plan, scene_camera
from ._scene import (CONSTRAINT_TYPES, CameraSpec, ConstraintSpec, OutputSpec, Scene,
                     SearchSettings, SpriteSpec, load_scene, parse_scene)
from ._terms import heading_error

__all__ = [
    "load_scene", "parse_scene", "Scene", "SpriteSpec", "ConstraintSpec", "SearchSettings",
    "CameraSpec", "OutputSpec", "CONSTRAINT_TYPES", "build_problem", "Problem",
    "AnimGraph", "build_graph", "body_length", "cost_unit", "CURVES", "Curve", "make_curve",
    "beam_search", "random_walks", "random_play", "continuation", "shortest_path",
    "distances", "path_tables", "PathTables", "HillClimber", "HillStats", "Evaluator",
    "plan_scene", "Plan", "render_plan", "scene_camera", "heading_error",
]
