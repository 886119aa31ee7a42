"""Real-time simulation of video sprites: a world of sprites stepped by numba.

The :class:`World` holds every sprite's state in numpy arrays and advances all of
them at once: each sprite takes a goal direction from its :class:`Controller`
(keyboard, mouse, flocking, scripted, or none), chooses its next sprite from the
bundle's direction tables and moves by that sprite's velocity. Time runs on a
fixed step at the footage's frame rate (:meth:`World.advance`), and
:meth:`World.draw_positions` interpolates between steps for drawing.

Example
-------
>>> from vsprite import load_bundle
>>> from vsprite.sim import World
>>> world = World(load_bundle(), seed=1)
>>> fish = world.add(1, controller="mouse")
>>> school = world.add(200, controller="flock")
>>> world.set_pointer((100.0, 50.0, 0.0))
>>> alpha = world.advance(1 / 60)       # in the game loop, with the frame's dt
>>> xyz = world.draw_positions(alpha)   # (201, 3) positions; tiles: world.sprite
>>> came_from, shows, cost = world.last_transitions   # the last step's choices

Several species share one world (their bundles must agree on plane, frame rate,
blend-in frames and table directions): each sprite plays its own bundle's graph,
and :attr:`World.bundle_index` says whose it is, for the renderer.

>>> tank = World([fish_bundle, crab_bundle], seed=1)
>>> school = tank.add(50, controller="flock")            # fish (bundle 0)
>>> crabs = tank.add(3, controller="free", bundle=1)     # or bundle=crab_bundle
>>> tank.set_flocking(species="apart")                   # each species schools alone
>>> renderer = Renderer(ctx, tank.bundles)
>>> renderer.render(camera, tank.draw_positions(alpha), tank.sprite,
...                 bundle_index=tank.bundle_index)

:func:`measure_quality` measures how well a bundle steers (``vsprite inspect
BUNDLE --quality``); :func:`footage_coverage` says which of its goal headings
(``QUALITY_GOALS_DEG``) the footage itself holds.
"""

from ._controls import Controller, FlockSettings, Role, keys_to_goal
from ._identity import DEFAULT_IDENTITY, IDENTITY_MODES, identity_graph
from ._quality import QUALITY_GOALS_DEG, QualityReport, footage_coverage
from ._quality import format_report as format_quality
from ._quality import measure as measure_quality
from ._world import DEFAULT_NOVELTY, PARALLEL_MIN_SPRITES, RECENT_STEPS, World

__all__ = ["World", "Controller", "Role", "FlockSettings", "keys_to_goal",
           "PARALLEL_MIN_SPRITES", "DEFAULT_NOVELTY", "RECENT_STEPS", "QualityReport",
           "measure_quality", "format_quality", "footage_coverage", "QUALITY_GOALS_DEG",
           "IDENTITY_MODES", "DEFAULT_IDENTITY", "identity_graph"]
