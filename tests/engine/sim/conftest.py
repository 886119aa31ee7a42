"""Fixtures for the simulation tests: synthetic bundles with known velocities."""

from __future__ import annotations

import pytest
from sim_bundles import make_bundle


@pytest.fixture(scope="session")
def bundle(tmp_path_factory):
    """A synthetic side-view ("image" plane) bundle: 24 runs turning slowly."""
    return make_bundle(tmp_path_factory.mktemp("sim") / "image.vsb")


@pytest.fixture(scope="session")
def ground_bundle(tmp_path_factory):
    """The same footage, declared as seen on the ground plane."""
    return make_bundle(tmp_path_factory.mktemp("sim") / "ground.vsb", plane="ground")
