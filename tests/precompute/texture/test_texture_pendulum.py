"""Future cost on a pendulum that swings and then comes to rest (SPEC sections 7, 12).

The clip's resting stretch runs to the end of the clip with no cheap way back
(see ``assets/synth/_pendulum.py``). sigma = 1 mean candidate cost keeps only
jumps at about the noise level, so no jump leads from the resting pendulum back
to a swinging one.
"""

import numpy as np
import pytest

from vsprite.assets.synth._pendulum import pendulum_clip
from vsprite.texture import TexturePlayer
from vsprite.precompute.texture import TextureOptions, analyse, build_texture

STEPS = 10_000
SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def clip():
    return pendulum_clip()


def played(clip, seed, **options):
    analysis = analyse(clip.frames, clip.fps, "random", TextureOptions(sigma=1.0, **options),
                       progress=False)
    return analysis, TexturePlayer(build_texture(analysis), seed=seed).take(STEPS)


def longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for m in mask:
        run = run + 1 if m else 0
        best = max(best, run)
    return best


@pytest.mark.parametrize("seed", SEEDS)
def test_without_future_cost_random_play_stalls_in_the_resting_part(clip, seed):
    _, seq = played(clip, seed, future_cost=False, restrict_scc=False)
    resting = clip.truth["resting"][seq.frames]
    rest_frames = int(clip.truth["resting"].sum())
    # It gets there, and once there it plays the still stretch over and over.
    assert resting.mean() > 0.5
    assert resting[-STEPS // 4:].mean() > 0.8
    assert longest_run(resting) >= rest_frames


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("restrict_scc", [False, True])
def test_with_future_cost_random_play_keeps_swinging(clip, seed, restrict_scc):
    analysis, seq = played(clip, seed, future_cost=True, restrict_scc=restrict_scc)
    amplitude = clip.truth["amplitude"][seq.frames]
    swinging = amplitude >= 0.5 * float(clip.truth["max_amplitude"])
    assert swinging.mean() > 0.95
    assert not clip.truth["resting"][seq.frames].any()
    assert swinging[-1000:].all()
    # The future cost is what anticipates it: the still stretch is dear, the swing cheap.
    value = analysis.value
    resting = clip.truth["resting"]
    assert value[resting].min() > 10 * np.median(value[~resting])


def test_the_same_graph_without_future_cost_has_zero_values(clip):
    analysis, _ = played(clip, 0, future_cost=False, restrict_scc=False)
    assert not analysis.value.any()
    assert build_texture(analysis).meta["future_cost"] is False
