"""Real footage: OpenCV's tree.avi (frames 0 to 50; a hand enters later) in every mode."""

import numpy as np
import pytest

from vsprite.texture import TexturePlayer
from vsprite.precompute.footage import open_footage
from vsprite.precompute.texture import TextureOptions, analyse, build_texture, pair_distances

END = 51


@pytest.fixture(scope="module")
def tree(opencv_sample):
    clip = open_footage(opencv_sample("tree.avi"), end=END)
    frames = np.stack([rgb for _, rgb in clip])
    assert frames.shape == (END, 240, 320, 3)
    return frames, clip.fps


@pytest.fixture(scope="module")
def analyses(tree):
    frames, fps = tree
    return {mode: analyse(frames, fps, mode, TextureOptions(), progress=False)
            for mode in ("random", "loop", "symmetric", "hybrid")}


def test_random_play_makes_no_jump_costlier_than_three_median_steps(tree, analyses):
    frames, _ = tree
    analysis = analyses["random"]
    seq = TexturePlayer(build_texture(analysis), seed=0).take(600)
    f = seq.frames.astype(np.int64)
    cuts = seq.cuts()
    median_step = np.median(analysis.successor_distance)
    assert len(cuts) >= 20                                   # it does jump, often
    assert len(np.unique(f)) >= 20                           # and shows much of the clip
    cost = analysis.cost[f[cuts], f[cuts + 1]]               # C[i->j], the jump's cost
    assert cost.max() <= 3 * median_step
    # The picture change across a jump is that of an ordinary step too.
    assert pair_distances(frames, f[cuts], f[cuts + 1]).max() <= 3 * median_step
    # Every step is a stored edge, and play never enters a frame it cannot leave.
    g = analysis.graph
    for a, b in zip(f[:-1], f[1:]):
        assert b in g.successors(a)[0]
    assert analysis.closed[f].all()


def test_every_mode_runs_and_plays(tree, analyses):
    frames, _ = tree
    median_step = np.median(analyses["random"].successor_distance)
    loop = analyses["loop"].loop
    assert 2 <= loop.length <= TextureOptions().max_length
    assert loop.jump_cost.max() <= 3 * median_step
    for mode, analysis in analyses.items():
        texture = build_texture(analysis)
        assert texture.mode == mode
        seq = TexturePlayer(texture, seed=1).take(300)
        assert 0 <= seq.frames.min() and seq.frames.max() < END
        steps = pair_distances(frames, seq.frames[:-1], seq.frames[1:])
        assert steps.max() <= 3 * median_step, mode
    assert len(analyses["symmetric"].symmetry.points) >= 1
    assert analyses["symmetric"].distance is None          # no all-pairs in symmetric mode
    assert analyses["hybrid"].symmetry is not None and analyses["hybrid"].graph.n_edges > END


def test_the_clip_end_makes_no_stutter_back(analyses):
    """The last frame is held to the local-window rule of every other frame.

    Its cheapest jumps by cost are a few frames back (a visible stutter); the
    candidate selection leaves them out, as the original successor does for
    the other frames.
    """
    analysis = analyses["random"]
    last, local = analysis.n_frames - 1, analysis.options.local_window
    behind = np.arange(last - local + 1, last)
    targets = analysis.candidates.target[last]
    targets = targets[targets >= 0]
    assert len(targets) >= 1
    assert analysis.cost[last, behind].min() < analysis.candidates.cost[last, 0]
    assert not np.isin(targets, behind).any()
    assert not np.isin(analysis.graph.successors(last)[0], behind).any()
