"""The fish bundle that ships in assets/: loadable, small, and steerable everywhere."""

import numpy as np

import vsprite
from vsprite.bundle import default_bundle_path


def test_default_bundle_is_small_valid_and_covers_all_directions():
    path = default_bundle_path()
    assert path.name == "fish.vsb" and path.stat().st_size < 8 * 2**20  # "a few MB"
    bundle = vsprite.load_bundle()
    assert bundle.n_sprites > 1000 and bundle.background is not None
    assert len(bundle.directions) == 8
    stats = bundle.meta["stats"]
    assert min(stats["coverage"]) > 100  # sprites moving in every compass direction
    assert max(stats["rollout_heading_error_deg"]) < 20
    # Every sprite can continue: the shipped graph has no dead end.
    assert (np.diff(bundle.edge_offsets) > 0).all()


def test_default_fish_holds_every_goal_heading():
    """Filmed swimming 16 headings (assets/build_fish_bundle.sh), the footage holds
    each goal of ``inspect --quality``: `inspect` lists none as not held."""
    from vsprite.precompute.graph.report import summary

    info = summary(vsprite.load_bundle())
    assert info["unheld_goals_deg"] == [] and len(info["held_goals_deg"]) == 16

