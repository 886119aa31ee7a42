"""Shared data for the graph tests: a synthetic swimming fish and its bundle."""

from __future__ import annotations

import pytest

from vsprite.precompute.graph import BuildOptions, build_bundle
from vsprite.precompute.graph.synthetic import swimming_sprites


@pytest.fixture(scope="session")
def fish_sprites():
    """1,500 sprites of a fish swimming in every direction, 32 px tiles, known velocity."""
    return swimming_sprites(1500, tile=32, seed=0)


@pytest.fixture(scope="session")
def fish_built(fish_sprites):
    """The bundle `vsprite build` makes from :func:`fish_sprites` with default options."""
    return build_bundle(fish_sprites, BuildOptions(), source="fish.sprites", progress=False)
