"""Shared data for the scripted-animation tests: synthetic bundles, scenes."""

from __future__ import annotations

import textwrap

import pytest

from vsprite.bundle import default_bundle_path, load_bundle


@pytest.fixture(scope="session")
def swim_bundle_path(tmp_path_factory):
    """A bundle built by ``vsprite build`` from 1,500 sprites of a synthetic fish
    swimming in every direction (ground plane, 32 px tiles, known velocities)."""
    from vsprite.precompute.graph import BuildOptions, build_bundle
    from vsprite.precompute.graph.synthetic import swimming_sprites

    sprites = swimming_sprites(1500, tile=32, seed=0)
    built = build_bundle(sprites, BuildOptions(), source="swim.sprites", progress=False)
    return built.save(tmp_path_factory.mktemp("animate") / "swim.vsb")


@pytest.fixture(scope="session")
def swim_bundle(swim_bundle_path):
    return load_bundle(swim_bundle_path)


@pytest.fixture(scope="session")
def default_bundle():
    """The fish bundle that ships with vsprite (``assets/fish.vsb``)."""
    path = default_bundle_path()
    if not path.exists():
        pytest.skip(f"the default fish bundle {path} does not exist yet (it is built from "
                    f"the synthetic fish-tank footage by a later issue)")
    return load_bundle(path)


@pytest.fixture
def scene_file(tmp_path):
    """Write scene TOML (dedented) to ``tmp_path / name`` and return the path."""

    def write(text: str, name: str = "scene.toml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
        return path

    return write
