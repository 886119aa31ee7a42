"""Identity modes (free / similar / character) on bundles from several creatures.

A synthetic crowd with known truth: three fish, each its own swimming process
(every direction covered), tinted so that two look alike and the third does not;
and OpenCV's vtest.avi (pedestrians), extracted with ``--objects 8``.
"""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.bundle import Bundle, load_bundle, save_bundle
from vsprite.errors import BundleError, VspriteError
from vsprite.sim import DEFAULT_IDENTITY, World, measure_quality
from vsprite.sim._identity import (identity_graph, identity_switches, individuals_of,
                                  steering_bundle)
from vsprite.sim.policy import backup

#: Tints of the three fish: the first two look alike, the third is bluish.
TINTS = [(1.0, 0.75, 0.75), (0.99, 0.75, 0.76), (0.75, 0.8, 1.0)]
PER_FISH = 900


def crowd_sprites():
    """Three synthetic fish filmed at once: runs of each, track id = fish."""
    from vsprite.precompute.extract import SpriteSet
    from vsprite.precompute.graph.synthetic import swimming_sprites

    parts = [swimming_sprites(PER_FISH, tile=32, seed=11 + k) for k in range(len(TINTS))]
    arrays, runs = {}, 0
    for k, part in enumerate(parts):
        a = dict(part.arrays())
        tiles = a["tiles"].astype(np.float32)
        tiles[..., :3] *= np.array(TINTS[k], np.float32)   # premultiplied: rgb <= alpha
        a["tiles"] = np.clip(np.round(tiles), 0, 255).astype(np.uint8)
        a["track"] = np.full(len(part), k, np.int32)
        a["run"] = a["run"] + runs
        runs = int(a["run"].max()) + 1
        for key, value in a.items():
            arrays.setdefault(key, []).append(value)
    meta = dict(parts[0].meta, source="synthetic crowd of three fish")
    return SpriteSet(meta, {k: np.concatenate(v) for k, v in arrays.items()})


@pytest.fixture(scope="module")
def crowd(tmp_path_factory):
    from vsprite.precompute.graph import BuildOptions, build_bundle

    built = build_bundle(crowd_sprites(), BuildOptions(), source="crowd", progress=False)
    return load_bundle(built.save(tmp_path_factory.mktemp("identity") / "crowd.vsb"))


@pytest.fixture(scope="module")
def walkers(opencv_sample, tmp_path_factory):
    from vsprite.precompute.extract import extract_sprites
    from vsprite.precompute.graph import BuildOptions, build_bundle

    sprites = extract_sprites(opencv_sample("vtest.avi"), objects=8, end=300, progress=False)
    built = build_bundle(sprites, BuildOptions(), source="vtest.sprites", progress=False)
    return load_bundle(built.save(tmp_path_factory.mktemp("vtest") / "vtest.vsb"))


def truth_fish(bundle):
    """The fish each sprite of the crowd shows (from its index in the sprite set)."""
    return np.asarray(bundle.source_index) // PER_FISH


def steer(bundle, mode, steps=300, per_goal=4, seed=0, warmup=200):
    """Scripted sprites on 16 goals in a wall-less tank: (came_from, went_to) per step."""
    world = World(bundle, seed=seed, identity=mode)
    world.set_bounds(((-1e6,) * 3, (1e6,) * 3), wall_margin=0.0)
    goals = np.repeat(np.radians(np.arange(16) * 22.5), per_goal)
    ids = world.add(len(goals), position=np.zeros((len(goals), 3)), controller="scripted")
    world.set_goal(ids, goals)
    world.step(warmup)
    came, went = [], []
    for _ in range(steps):
        world.step(1)
        a, b, _ = world.last_transitions
        came.append(a.copy())
        went.append(b.copy())
    return np.array(came), np.array(went)


# ------------------------------------------------------------------ the crowd

def test_build_records_each_fish_as_one_individual(crowd):
    ind = individuals_of(crowd)
    fish = truth_fish(crowd)
    assert (ind >= 0).all()
    # One individual per fish, and one fish per individual.
    pairs = np.unique(np.stack([ind, fish], 1), axis=0)
    assert len(pairs) == len(np.unique(fish)) == len(np.unique(ind)) == 3


def test_every_fish_stands_alone_and_characters_never_switch(crowd):
    graph = identity_graph(crowd, "character")
    assert graph.individuals == 3 and graph.stand_alone == 3
    came, went = steer(crowd, "character")
    assert identity_switches(crowd, came, went).mean() <= 0.02
    # Truth, not the bundle's own labels: the fish shown stays the fish.
    fish = truth_fish(crowd)
    assert (fish[came] != fish[went]).mean() <= 0.02
    # A sprite in a stand-alone core has no transition to another individual.
    steered = graph.bundle
    source = np.repeat(np.arange(len(fish)), np.diff(steered.edge_offsets))
    in_core = graph.group[source] >= 0
    assert in_core.mean() > 0.9
    assert (fish[source][in_core] == fish[steered.edge_target][in_core]).all()


def test_free_play_switches_fish(crowd):
    came, went = steer(crowd, "free")
    assert identity_switches(crowd, came, went).mean() > 0.04


def test_similar_mode_switches_only_between_look_alikes(crowd):
    fish = truth_fish(crowd)
    came, went = steer(crowd, "similar")
    switch = fish[came] != fish[went]
    to_blue = switch & ((fish[came] == 2) | (fish[went] == 2))
    free_came, free_went = steer(crowd, "free")
    free_switch = fish[free_came] != fish[free_went]
    free_blue = free_switch & ((fish[free_came] == 2) | (fish[free_went] == 2))
    assert switch.mean() < 0.25 * free_switch.mean()
    # The look-alike pair still mixes; the bluish fish almost never joins it.
    assert to_blue.mean() <= 0.002 < free_blue.mean()


def test_default_mode_on_the_crowd_never_replays_a_cycle(crowd):
    report = measure_quality(crowd, per_goal=8, pointer_count=1)
    assert report.identity == DEFAULT_IDENTITY
    assert report.cycle_share == 0.0
    assert report.individuals == 3 and report.stand_alone == 3
    by_mode = report.identity_switches_by_mode
    assert set(by_mode) == {"free", "similar", "character"}
    assert report.identity_switches == by_mode[DEFAULT_IDENTITY]
    assert by_mode["character"] <= 0.02
    assert by_mode["character"] <= by_mode["similar"] < 0.25 * by_mode["free"]


def test_inspect_reports_the_individuals_that_stand_alone(crowd, capsys):
    import json

    from vsprite.precompute.cli import main

    assert main(["inspect", str(crowd.path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["individuals"] == 3 and info["stand_alone_individuals"] == 3
    assert main(["inspect", str(crowd.path)]) == 0
    assert "3 individuals, 3 can stand alone as characters" in capsys.readouterr().out


@pytest.mark.parametrize("mode", ["similar", "character"])
def test_derived_tables_solve_the_bellman_equations_of_their_graph(crowd, mode):
    steered = steering_bundle(crowd, mode)
    assert steered is not crowd
    offsets = np.asarray(steered.edge_offsets, np.int64)
    assert (np.diff(offsets) > 0).all()            # no dead end
    target = np.asarray(steered.edge_target, np.int64)
    cost = np.asarray(steered.edge_cost, np.float64)
    alpha = crowd.alpha
    scale = float(np.abs(steered.value_free).max())
    out = np.empty(len(offsets) - 1)
    backup(offsets, target, cost, np.zeros(len(out)), alpha,
           steered.value_free.astype(np.float64), out)
    assert np.abs(out - steered.value_free).max() <= 1e-5 * scale
    for d in range(len(steered.directions)):
        v0 = steered.value_direction[d, 0].astype(np.float64)
        backup(offsets, target, cost, steered.direction_cost[d].astype(np.float64), alpha,
               v0, out)
        assert np.abs(out - v0).max() <= 1e-5 * max(float(np.abs(v0).max()), 1.0)
    # The derived bundle is a valid bundle (the loader's checks).
    from vsprite.bundle._container import validate
    from vsprite.bundle.schema import BUNDLE_SCHEMA

    validate("<derived>", steered.meta, steered.arrays(), BUNDLE_SCHEMA)


# ------------------------------------------------------------ one creature / API

def test_a_bundle_without_individuals_steers_the_same_in_every_mode(bundle):
    assert getattr(bundle, "individual", None) is None
    runs = {mode: steer(bundle, mode, steps=60, per_goal=1, warmup=20)[1]
            for mode in ("free", "similar", "character")}
    assert (runs["free"] == runs["similar"]).all()
    assert (runs["free"] == runs["character"]).all()
    assert World(bundle, identity="character").identity == "character"


@pytest.mark.parametrize("mode", ["free", "similar", "character"])
def test_the_identity_cache_lets_bundles_go(crowd, mode):
    import gc
    import weakref

    fresh = load_bundle(crowd.path)
    World(fresh, identity=mode).add(2)
    gone = weakref.ref(fresh)
    del fresh
    gc.collect()
    assert gone() is None


def test_unknown_identity_mode_is_one_clear_error(bundle):
    with pytest.raises(VspriteError, match="unknown identity mode 'crowd'"):
        World(bundle, identity="crowd")


@pytest.mark.parametrize("bad", [-2, 10 ** 6])
def test_bundle_with_impossible_individual_ids_is_refused(bundle, tmp_path, bad):
    arrays = bundle.arrays()
    ind = np.zeros(bundle.n_sprites, np.int32)
    ind[3] = bad
    arrays["individual"] = ind
    with pytest.raises(BundleError, match="individual"):
        save_bundle(tmp_path / "bad.vsb", bundle.meta, arrays)
    # -1 (unknown) is allowed, and an in-memory bundle is checked by the World.
    ind[3] = -1
    path = save_bundle(tmp_path / "ok.vsb", bundle.meta, arrays)
    assert (load_bundle(path).individual == ind).all()
    ind[3] = bad
    with pytest.raises(VspriteError, match="individual"):
        World(Bundle(bundle.meta, arrays))


def test_build_individuals_from_tracks():
    from vsprite.precompute.extract import SpriteSet
    from vsprite.precompute.graph._build import individual_ids

    def sprites(track, frame, mirrored):
        n = len(track)
        return SpriteSet({}, {"track": np.array(track, np.int32),
                              "frame": np.array(frame, np.int32),
                              "mirrored": np.array(mirrored, np.uint8),
                              "run": np.zeros(n, np.int32)})

    # Two tracks seen in the same frame: two individuals; mirrored copies (the
    # extraction numbers their tracks after the originals) are their originals.
    both = sprites([0, 1, 0, 1, 2, 3, 2, 3], [5, 5, 6, 6, 5, 5, 6, 6], [0, 0, 0, 0, 1, 1, 1, 1])
    assert individual_ids(both).tolist() == [0, 1, 0, 1, 0, 1, 0, 1]
    # One creature lost and found again: tracks never overlap, one individual.
    alone = sprites([0, 0, 1, 1], [1, 2, 7, 8], [0, 0, 0, 0])
    assert individual_ids(alone).tolist() == [0, 0, 0, 0]


def test_cli_offers_the_identity_modes():
    from vsprite.cli._options import add_scene_options
    import argparse

    parser = argparse.ArgumentParser()
    add_scene_options(parser, default_control="mouse")
    assert parser.parse_args([]).identity == DEFAULT_IDENTITY
    assert parser.parse_args(["--identity", "character"]).identity == "character"
    with pytest.raises(SystemExit):
        parser.parse_args(["--identity", "crowd"])


# ------------------------------------------------------------------ pedestrians

def test_pedestrians_keep_their_clothes(walkers):
    from vsprite.precompute.graph.report import identity_summary

    info = identity_summary(walkers)
    graph = identity_graph(walkers, "character")
    assert info["individuals"] == graph.individuals >= 4
    assert info["stand_alone_individuals"] == graph.stand_alone
    share = {}
    for mode in ("free", "similar", "character"):
        came, went = steer(walkers, mode, per_goal=2)
        share[mode] = identity_switches(walkers, came, went).mean()
    # Free play swaps people often (measured 11.6%); the identity modes cut
    # that (similar 5.6%, character 2.0%).
    assert share["free"] > 0.04
    assert share["similar"] <= 0.6 * share["free"]
    assert share["character"] <= 0.3 * share["free"]
