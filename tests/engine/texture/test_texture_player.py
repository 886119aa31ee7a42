"""The texture player: Monte Carlo random play, loops, symmetric and hybrid playback."""

import numpy as np
import pytest
from texture_testkit import chain_edges, csr, make_texture

from vsprite.errors import VspriteError
from vsprite.texture import PlaySequence, TexturePlayer, compose_frame, edge_cdf


def fan_texture(value=None, sigma=1.0):
    """Frame 0 branches to 1, 2, 3 (costs 0, 1, 2); each of them returns to 0."""
    edges = [(0, 1, 0.0), (0, 2, 1.0), (0, 3, 2.0), (1, 0, 0.5), (2, 0, 0.5), (3, 0, 0.5)]
    return make_texture(4, edges=edges, value=value, sigma=sigma)


@pytest.mark.parametrize("value, alpha, sigma", [(None, 0.9, 1.0), ([0, 0, 3.0, 0], 0.9, 1.0),
                                                 ([0, 1.0, 0, 0], 0.5, 0.5)])
def test_random_play_draws_edges_with_the_stated_probabilities(value, alpha, sigma):
    tex = make_texture(4, edges=[(0, 1, 0.0), (0, 2, 1.0), (0, 3, 2.0), (1, 0, 0.5),
                                 (2, 0, 0.5), (3, 0, 0.5)],
                       value=np.zeros(4) if value is None else np.array(value, float),
                       alpha=alpha, sigma=sigma)
    seq = TexturePlayer(tex, seed=3).take(200_001).frames
    after_zero = seq[1:][seq[:-1] == 0]
    observed = np.bincount(after_zero, minlength=4)[1:] / after_zero.size
    v = tex.value.astype(float)
    f = np.array([0.0, 1.0, 2.0]) + alpha * v[1:]
    expected = np.exp(-(f - f.min()) / sigma)
    expected /= expected.sum()
    np.testing.assert_allclose(observed, expected, atol=0.006)
    # Every step is an edge of the graph.
    assert set(np.unique(seq[1:][seq[:-1] != 0])) == {0}


def test_edge_cdf_ends_each_frame_at_one_and_never_overflows():
    offsets, target, cost = csr(3, [(0, 1, 0.0), (0, 2, 1e4), (1, 2, 0.0), (2, 0, 5.0)])
    cdf = edge_cdf(offsets, target, cost, np.zeros(3), 0.9, 1e-3)
    np.testing.assert_array_equal(cdf[offsets[1:] - 1], 1.0)
    assert np.isfinite(cdf).all() and cdf[0] == 1.0  # the costly jump has probability 0


def test_same_seed_same_frames_whatever_the_chunks():
    tex = make_texture(12, edges=chain_edges(12) + [(5, 1, 0.3), (9, 4, 0.1), (3, 8, 0.2)],
                       symmetry=np.r_[1, 0, 0, 0.4, 0, 0, 0.5, 0, 0, 0, 0, 1].astype(float))
    for mode in ("random", "symmetric", "hybrid"):
        a = TexturePlayer(tex, mode=mode, seed=7, chunk=5).take(3000)
        b = TexturePlayer(tex, mode=mode, seed=7, chunk=4096).take(3000)
        c = TexturePlayer(tex, mode=mode, seed=8).take(3000)
        np.testing.assert_array_equal(a.frames, b.frames)
        np.testing.assert_array_equal(a.directions, b.directions)
        assert (a.frames != c.frames).any()


def test_advance_steps_at_the_clip_frame_rate():
    tex = make_texture(10, fps=20.0)
    p = TexturePlayer(tex, seed=0)
    assert p.frame == 0
    assert p.advance(0.26) == 5 and p.frame == 5
    assert p.advance(0.01) == 0          # 0.2 of a frame carried over ...
    assert p.advance(0.03) == 1          # ... and used: 0.26 + 0.01 + 0.03 = 0.30 s
    assert p.steps == 6 and p.frame == 6


def test_loop_mode_repeats_the_cycle():
    loop = [4, 5, 6, 7, 1, 2]
    tex = make_texture(10, mode="loop", loop=loop, loop_cost=[0, 0, 0, 0.4, 0, 0.2])
    seq = TexturePlayer(tex).take(3 * len(loop))
    np.testing.assert_array_equal(seq.frames, loop * 3)
    np.testing.assert_array_equal(seq.cuts(), [3, 5, 9, 11, 15])


def test_symmetric_play_bounces_between_the_ends_without_points():
    n = 6
    tex = make_texture(n, mode="symmetric", symmetry=np.r_[1.0, np.zeros(n - 2), 1.0])
    seq = TexturePlayer(tex).take(25)
    np.testing.assert_array_equal(seq.frames[:11], [0, 1, 2, 3, 4, 5, 4, 3, 2, 1, 0])
    assert set(np.abs(np.diff(seq.frames))) == {1}
    assert len(seq.cuts()) == 0  # reversals are not cuts


def test_a_reversal_lowers_the_probability_and_a_pass_raises_it():
    # Point 4 reverses with probability 0.5; the increment 0.5 takes it to 0 after
    # a reversal (the next visit must pass) and back to 0.5 after a pass.
    n = 9
    q = np.zeros(n)
    q[[0, -1]] = 1.0
    q[4] = 0.5
    tex = make_texture(n, mode="symmetric", symmetry=q, reversal_increment=0.5)
    seq = TexturePlayer(tex, seed=1).take(20_000)
    f, d = seq.frames, seq.directions.astype(int)
    at_point = np.flatnonzero(f[:-1] == 4)
    reversed_ = d[at_point] != d[at_point - 1]
    assert 0.2 < reversed_.mean() < 0.45          # fewer than half: spread out
    assert not (reversed_[1:] & reversed_[:-1]).any()
    # Without the update the same point reverses half the time.
    tex0 = make_texture(n, mode="symmetric", symmetry=q, reversal_increment=0.0)
    s0 = TexturePlayer(tex0, seed=1).take(20_000)
    idx = np.flatnonzero(s0.frames[:-1] == 4)
    rev0 = s0.directions[idx] != s0.directions[idx - 1]
    assert abs(rev0.mean() - 0.5) < 0.03


def test_hybrid_adds_the_graph_jumps_in_the_direction_at_the_symmetry_points():
    n = 14
    # Point 6 has a forward jump (6 -> 12) and, backward, the reversed 9 -> 6; the
    # jumps from 3, 10 and 11 are not at a point and are never taken.
    jumps = [(3, 9, 0.1), (10, 2, 0.2), (6, 12, 0.1), (11, 5, 0.3), (9, 6, 0.2)]
    tex = make_texture(n, edges=chain_edges(n, 0.5) + jumps,
                       symmetry=np.r_[1, np.zeros(5), 0.45, np.zeros(6), 1.0], mode="hybrid",
                       sigma=0.5)
    forward = {(s, t) for s, t, _ in chain_edges(n, 0.5) + jumps}
    seq = TexturePlayer(tex, seed=2).take(20_000)
    f, d = seq.frames.astype(int), seq.directions.astype(int)
    kinds = set()
    for t in range(len(f) - 1):
        a, b = f[t], f[t + 1]
        if b == a + d[t]:
            kinds.add("reversal" if t and d[t] != d[t - 1] else "continue")
        elif d[t] > 0:
            assert a == 6 and (a, b) in forward, (a, b)
            kinds.add("forward jump")
        else:
            assert a == 6 and (b, a) in forward, (a, b)  # an edge into a, in reverse
            kinds.add("backward jump")
    assert kinds == {"continue", "reversal", "forward jump", "backward jump"}
    assert len(seq.cuts()) > 0 and (seq.step_cost[seq.cuts()] > 0).all()


def test_unavailable_mode_and_bad_start_are_refused():
    tex = make_texture(5)
    with pytest.raises(VspriteError, match="cannot play mode 'loop'"):
        TexturePlayer(tex, mode="loop")
    with pytest.raises(VspriteError, match="start frame 9"):
        TexturePlayer(tex, start=9)


def test_cross_fade_blends_the_continuation_out_after_a_weak_jump():
    tex = make_texture(12)  # frame i has red = 10 i
    seq = PlaySequence(np.array([0, 1, 2, 7, 8, 9, 10], np.int32), np.ones(7, np.int8),
                       np.array([0, 0, 1.0, 0, 0, 0, 0], np.float32))
    red = [int(compose_frame(tex.frames, seq, t, 2)[0, 0, 0]) for t in range(7)]
    # t=3: 2/3 of frame 3 + 1/3 of frame 7; t=4: 1/3 of frame 4 + 2/3 of frame 8.
    assert red == [0, 10, 20, 43, 67, 90, 100]
    assert [int(compose_frame(tex.frames, seq, t, 0)[0, 0, 0]) for t in range(7)] == \
        [0, 10, 20, 70, 80, 90, 100]
    # A jump cheaper than fade_cost is not weak: hard cut.
    assert int(compose_frame(tex.frames, seq, 3, 2, fade_cost=1.5)[0, 0, 0]) == 70
    # One cycle of a loop: the fade after the wrap-around jump (6 -> 3) starts the clip.
    loop = PlaySequence(np.array([3, 4, 5, 6], np.int32), np.ones(4, np.int8),
                        np.array([0, 0, 0, 1.0], np.float32))
    assert int(compose_frame(tex.frames, loop, 0, 2, cyclic=True)[0, 0, 0]) == 57  # 2/3*70+1/3*30


def test_player_image_applies_the_texture_cross_fade():
    tex = make_texture(10, edges=chain_edges(10, back_cost=1.0), crossfade=3)
    p = TexturePlayer(tex)
    p.step(9)
    assert p.frame == 9 and int(p.image()[0, 0, 0]) == 90
    p.step()  # the jump 9 -> 0; the continuation 10 is past the end, so no blend
    assert p.frame == 0 and int(p.image()[0, 0, 0]) == 0
    edges = chain_edges(10, 0.5) + [(4, 0, 1.0)]
    tex = make_texture(10, edges=edges, crossfade=1, sigma=1e-3,
                       value=np.r_[np.zeros(4), np.full(6, 50.0)])
    p = TexturePlayer(tex)
    p.step(5)  # 0 1 2 3 4 then the jump to 0 (the future cost makes 5.. too costly)
    assert p.frame == 0
    assert int(p.image()[0, 0, 0]) == 25  # (1 - 1/2) * frame 5 + 1/2 * frame 0
