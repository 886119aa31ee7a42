"""Video loops: the dynamic programme, the scheduling rule, and a periodic clip."""

import numpy as np
import pytest

from vsprite.assets.synth._periodic import periodic_clip
from vsprite.errors import VspriteError
from vsprite.precompute.texture import (PrimitiveLoops, TextureOptions, analyse, build_texture,
                                compound_loop_table, find_loop, loop_sequence, pair_distances,
                                play, schedule_jumps)


def random_loops(rng, count, frames=40, longest=12):
    source = rng.integers(3, frames, count)
    length = rng.integers(2, longest, count)
    target = np.maximum(source - length + 1, 0)
    cost = rng.uniform(0.1, 1.0, count)
    return PrimitiveLoops(source.astype(np.int64), target.astype(np.int64), cost)


def connected(ranges) -> bool:
    order = sorted(ranges)
    reach = order[0][1]
    for t, s in order[1:]:
        if t > reach:
            return False
        reach = max(reach, s)
    return True


def brute_force(loops: PrimitiveLoops, max_length: int) -> np.ndarray:
    """Least cost of any connected multiset of primitive loops, per total length."""
    best = np.full(max_length + 1, np.inf)
    lengths = loops.length
    p = len(loops)

    def grow(start, members, length, cost):
        if members and connected([(int(loops.target[m]), int(loops.source[m]))
                                  for m in members]):
            best[length] = min(best[length], cost)
        for q in range(start, p):
            if length + lengths[q] <= max_length:
                grow(q, members + [q], length + lengths[q], cost + loops.cost[q])

    grow(0, [], 0, 0.0)
    return best


@pytest.mark.parametrize("seed", range(6))
def test_dynamic_programme_finds_the_best_loop_of_every_length(seed):
    rng = np.random.default_rng(seed)
    loops = random_loops(rng, 7)
    max_length = 20
    table, _, _ = compound_loop_table(loops, max_length)
    np.testing.assert_allclose(table.min(axis=1), brute_force(loops, max_length))


@pytest.mark.parametrize("seed", range(40))
def test_scheduled_jumps_play_the_whole_compound_loop(seed):
    rng = np.random.default_rng(100 + seed)
    while True:
        loops = random_loops(rng, int(rng.integers(1, 9)), frames=60, longest=20)
        # A multiset: repeat some primitive loops.
        picks = rng.integers(0, len(loops), int(rng.integers(1, 10)))
        jumps = [(int(loops.source[k]), int(loops.target[k])) for k in picks]
        if connected([(t, s) for s, t in jumps]):
            break
    ordered = schedule_jumps(jumps)
    # The first jump taken is the one from the end of the range.
    assert ordered[0][0] == max(s for s, _ in jumps)
    frames, jump_at = loop_sequence(ordered)
    assert len(frames) == sum(s - t + 1 for s, t in jumps)
    nxt = np.roll(frames, -1)
    cuts = np.flatnonzero(nxt != frames + 1)
    np.testing.assert_array_equal(np.sort(cuts), np.sort(jump_at))
    assert sorted(zip(frames[cuts].tolist(), nxt[cuts].tolist())) == sorted(jumps)


def test_disconnected_jumps_cannot_be_scheduled():
    with pytest.raises(ValueError, match="overlap"):
        schedule_jumps([(5, 2), (12, 8)])


def test_no_loop_is_a_one_line_error():
    empty = PrimitiveLoops(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    with pytest.raises(VspriteError, match="no backward jump"):
        find_loop(empty, 50)
    long_only = PrimitiveLoops(np.array([40]), np.array([1]), np.array([0.1]))
    with pytest.raises(VspriteError, match="raise --max-length"):
        find_loop(long_only, 20)


@pytest.fixture(scope="module")
def periodic():
    return periodic_clip()


@pytest.mark.parametrize("max_length", [40, 100, 150])
def test_periodic_clip_loops_at_a_multiple_of_the_period_at_the_noise_floor(periodic,
                                                                             max_length):
    period = int(periodic.truth["period"])
    frames = periodic.frames
    analysis = analyse(frames, periodic.fps, "loop", TextureOptions(max_length=max_length),
                       progress=False)
    loop = analysis.loop
    assert loop.length <= max_length
    assert loop.length % period == 0
    assert loop.length >= max_length - period  # as long as it can be: fewer repeats
    i = np.arange(len(frames) - period)
    noise_floor = np.median(pair_distances(frames, i, i + period))  # same phase: noise only
    one_step = np.median(pair_distances(frames, i, i + 1))
    assert one_step > 4 * noise_floor  # the motion is well above the noise
    assert loop.jump_cost.max() < 1.1 * noise_floor
    # Played back (as the engine plays it), the only jumps are the chosen ones.
    texture = build_texture(analysis)
    seq = play(texture, 3 * loop.length, mode="loop")
    f = seq.frames.astype(np.int64)
    cuts = np.flatnonzero(f[1:] != f[:-1] + 1)
    chosen = {tuple(j) for j in loop.jumps.tolist()}
    assert {(f[c], f[c + 1]) for c in cuts} == chosen
    assert analysis.cost[f[cuts], f[cuts + 1]].max() <= loop.jump_cost.max()
    # The file loops seamlessly: its last frame jumps to its first by a chosen jump.
    assert (int(texture.loop_frames[-1]), int(texture.loop_frames[0])) in chosen
