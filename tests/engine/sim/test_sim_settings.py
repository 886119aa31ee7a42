"""The World's settings: each reads back what was set, refuses bad values in one
line, and reaches the kernels (heading smoothing, read back from the state)."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.errors import VspriteError
from vsprite.sim import World

SETTINGS = ("wall_margin", "wall_gain", "wall_look", "obstacle_margin", "obstacle_gain",
            "goal_epsilon", "heading_trim", "idle_radius", "resume_radius", "heading_keep")


@pytest.mark.parametrize("name", SETTINGS)
def test_settings_read_back_and_refuse_bad_values(bundle, name):
    world = World(bundle)
    setattr(world, name, 0.25)
    assert getattr(world, name) == 0.25 and isinstance(getattr(world, name), float)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(VspriteError, match=name) as err:
            setattr(world, name, bad)
        assert "\n" not in str(err.value)
    assert getattr(world, name) == 0.25
    assert getattr(World, name).__doc__  # documented where IDEs look


def test_heading_keep_smooths_the_heading_as_documented(bundle):
    for keep in (0.0, 0.5, 0.8):
        world = World(bundle, seed=2)
        world.heading_keep = keep
        world.add(50, controller="free", scale=np.linspace(0.5, 1.5, 50))
        for _ in range(3):
            before = world.heading.astype(np.float64)
            world.step(1)
            v = bundle.velocity[world.sprite].astype(np.float64) * world.scale[:, None]
            np.testing.assert_allclose(world.heading, keep * before + (1 - keep) * v,
                                       rtol=1e-5, atol=1e-5)
    with pytest.raises(VspriteError, match="heading_keep"):
        world.heading_keep = 1.0  # would never follow the footage again
