"""Helpers for engine texture tests: small video textures built by hand (no precompute)."""

from __future__ import annotations

import numpy as np

from vsprite.texture import texture_from_arrays


def numbered_frames(n: int, size=(16, 12)) -> np.ndarray:
    """``n`` flat frames whose red channel is ``10 * i`` (the frame number, readable back)."""
    w, h = size
    frames = np.zeros((n, h, w, 3), np.uint8)
    frames[..., 0] = (10 * np.arange(n) % 256)[:, None, None]
    frames[..., 1] = 100
    return frames


def csr(n: int, edges) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR arrays of ``(source, target, cost)`` triples (sorted by source, then cost)."""
    edges = sorted(edges, key=lambda e: (e[0], e[2], e[1]))
    offsets = np.zeros(n + 1, np.int64)
    for s, _, _ in edges:
        offsets[s + 1] += 1
    offsets = np.cumsum(offsets)
    target = np.array([e[1] for e in edges], np.int32)
    cost = np.array([e[2] for e in edges], np.float32)
    return offsets, target, cost


def chain_edges(n: int, back_cost: float = 1.0):
    """Original successors plus a jump from the last frame back to frame 0."""
    return [(i, i + 1, 0.0) for i in range(n - 1)] + [(n - 1, 0, back_cost)]


def make_texture(n: int = 10, edges=None, value=None, mode: str = "random", symmetry=None,
                 loop=None, loop_cost=None, frames=None, **meta):
    """A valid in-memory :class:`VideoTexture`."""
    frames = numbered_frames(n) if frames is None else frames
    offsets, target, cost = csr(n, chain_edges(n) if edges is None else edges)
    arrays = {"frames": frames, "edge_offsets": offsets, "edge_target": target,
              "edge_cost": cost, "value": np.zeros(n) if value is None else value}
    if symmetry is not None:
        arrays["symmetry"] = symmetry
    if loop is not None:
        arrays["loop_frames"] = np.asarray(loop)
        arrays["loop_cost"] = np.zeros(len(loop)) if loop_cost is None else loop_cost
    base = {"fps": 20.0, "alpha": 0.9, "sigma": 1.0, "mode": mode}
    base.update(meta)
    return texture_from_arrays(base, arrays)
