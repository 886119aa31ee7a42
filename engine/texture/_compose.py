"""Output pictures of a play sequence, with cross-fades across weak jumps.

A jump from step ``s`` (frame ``a``, playing in direction ``d``) to step ``s+1``
cuts away from the frames the clip would have shown next, ``a + d``, ``a + 2d``,
... For ``K`` frames after a cut whose cost exceeds ``fade_cost``, that
continuation is blended out: output ``s + 1 + u`` (``u = 0 .. K-1``) becomes

    (1 - w_u) * frames[a + d (u + 1)] + w_u * picture,   w_u = (u + 1) / (K + 1)

so the old motion fades into the new one instead of cutting (it blurs a little,
SPEC section 8). Continuation frames past either end of the clip are skipped.
``K = 0`` gives hard cuts. Reversals (symmetric playback) are not cuts.
"""

from __future__ import annotations

import numpy as np


def compose_frame(frames: np.ndarray, seq, t: int, crossfade: int, fade_cost: float = 0.0,
                  cyclic: bool = False) -> np.ndarray:
    """The picture at step ``t`` of ``seq`` (a :class:`PlaySequence`), ``(H, W, 3)`` uint8.

    Parameters
    ----------
    frames : ndarray, uint8, shape (N, H, W, 3)
    seq : PlaySequence
    t : int
        Output step.
    crossfade : int
        ``K``, frames blended after a cut (0: hard cuts).
    fade_cost : float
        Only cuts costlier than this are blended.
    cyclic : bool
        ``seq`` is one cycle of a loop: the steps before 0 are the cycle's end.
    """
    m = len(seq)
    n = frames.shape[0]
    picture = None
    for back in range(min(crossfade, m - 1 if cyclic else t), 0, -1):
        s = t - back          # the cut is s -> s + 1; t = s + 1 + u
        if s < 0:
            if not cyclic:
                continue
            s += m
        nxt = (s + 1) % m if cyclic else s + 1
        if nxt >= m:
            continue
        a = int(seq.frames[s])
        d = int(seq.directions[s])
        if int(seq.frames[nxt]) == a + d or float(seq.step_cost[s]) <= fade_cost:
            continue
        u = back - 1
        c = a + d * (u + 1)
        if not (0 <= c < n):
            continue
        if picture is None:
            picture = frames[int(seq.frames[t % m])].astype(np.float32)
        w = (u + 1) / (crossfade + 1)
        picture = (1.0 - w) * frames[c].astype(np.float32) + w * picture
    if picture is None:
        return frames[int(seq.frames[t % m])]
    return np.clip(np.rint(picture), 0, 255).astype(np.uint8)


def compose_sequence(frames: np.ndarray, seq, crossfade: int = 0, fade_cost: float = 0.0,
                     cyclic: bool = False):
    """Yield the picture of every step of ``seq`` (see :func:`compose_frame`)."""
    for t in range(len(seq)):
        yield compose_frame(frames, seq, t, crossfade, fade_cost, cyclic)
