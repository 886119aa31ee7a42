"""Inputs the command-line tests share: a small sprite file and a short fish tank."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def sprites_file(tmp_path_factory):
    from vsprite.precompute.extract import save_sprites
    from vsprite.precompute.graph.synthetic import swimming_sprites

    path = tmp_path_factory.mktemp("cli-inputs") / "fish.sprites"
    s = swimming_sprites(400, tile=24, seed=5)
    save_sprites(path, s.meta, s.arrays())
    return path


@pytest.fixture(scope="session")
def small_tank(tmp_path_factory):
    from vsprite.assets.synth import write_fishtank

    path = tmp_path_factory.mktemp("cli-inputs") / "tank.mp4"
    write_fishtank(path, frames=60, seed=4, size=(240, 180))
    return path
