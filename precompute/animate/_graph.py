"""The animation graph: the bundle's transition graph, optionally with backward playback.

Nodes ``0 .. N-1`` show bundle sprite ``i`` played forward. With backward playback
nodes ``N .. 2N-1`` show sprite ``i`` played in reverse, and the edges are

- forward ``i -> j`` for every bundle edge ``i -> j``;
- backward ``i' -> h'`` for every bundle edge ``h -> i`` (the footage played in
  reverse: the same cost ``C[h->i]``);
- reversals ``i -> h'`` (start playing backward) and ``i' -> j`` (forward again).

Positions integrate the velocity of each node entered, as the real-time
simulation does (``position += velocity[next sprite]``): a forward node moves by
the sprite's velocity, a backward node by its negation. The costs of playing
backward and of reversing are constraint terms (they may depend on time and
sprite); the graph itself holds the footage's smoothness costs only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsprite.errors import VspriteError


@dataclass
class AnimGraph:
    """CSR graph over animation nodes.

    Attributes
    ----------
    offsets : int64 (V+1,), target : int32 (E,), cost : float64 (E,)
        Out-edges of node ``v`` are ``offsets[v]:offsets[v+1]``; ``cost`` is ``C``.
    sprite : int32 (V,)
        Bundle sprite shown by each node.
    backward : bool (V,)
        Whether the node plays its sprite in reverse.
    velocity : float64 (V, 2)
        Displacement in the motion plane when the node is entered (world units).
    reversal : bool (E,)
        Edges that change the playing direction.
    n_sprites : int
        Sprites in the bundle (``V`` is ``n_sprites`` or ``2 * n_sprites``).
    """

    offsets: np.ndarray
    target: np.ndarray
    cost: np.ndarray
    sprite: np.ndarray
    backward: np.ndarray
    velocity: np.ndarray
    reversal: np.ndarray
    n_sprites: int

    @property
    def n_nodes(self) -> int:
        return int(self.sprite.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.target.shape[0])

    @property
    def has_backward(self) -> bool:
        return self.n_nodes > self.n_sprites

    def sources(self) -> np.ndarray:
        """Source node of every edge, (E,)."""
        return np.repeat(np.arange(self.n_nodes, dtype=np.int32), np.diff(self.offsets))

    def transpose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """In-edges: ``(offsets, source, edge)`` with node ``v``'s in-edges at
        ``offsets[v]:offsets[v+1]``, their sources and their indices in this graph."""
        order = np.argsort(self.target, kind="stable")
        counts = np.bincount(self.target, minlength=self.n_nodes)
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return offsets, self.sources()[order].astype(np.int32), order.astype(np.int64)

    def to_scipy(self, weights=None):
        """The graph as a ``scipy.sparse.csr_matrix`` (parallel edges: the cheapest)."""
        from scipy.sparse import csr_matrix

        w = self.cost if weights is None else weights
        src = self.sources()
        # Keep the cheapest of parallel edges: csr_matrix would add them up.
        order = np.lexsort((w, self.target, src))
        s, t, c = src[order], self.target[order], w[order]
        first = np.ones(s.shape[0], dtype=bool)
        first[1:] = (s[1:] != s[:-1]) | (t[1:] != t[:-1])
        m = csr_matrix((c[first], (s[first], t[first])), shape=(self.n_nodes,) * 2)
        return m


def plane_velocity(bundle) -> np.ndarray:
    """Sprite velocities in motion-plane coordinates ``(u, v)`` (float64, (N, 2)).

    The bundle stores them already in the plane (x right, y up in the plane; for a
    ground plane v runs along world -z), so this is a copy in float64.
    """
    return np.asarray(bundle.velocity, dtype=np.float64).copy()


def build_graph(bundle, backward: bool = False) -> AnimGraph:
    """The animation graph of a bundle, with backward playback if ``backward``."""
    n = bundle.n_sprites
    offsets = np.asarray(bundle.edge_offsets, dtype=np.int64)
    target = np.asarray(bundle.edge_target, dtype=np.int32)
    cost = np.asarray(bundle.edge_cost, dtype=np.float64)
    velocity = plane_velocity(bundle)
    sprite = np.arange(n, dtype=np.int32)
    if not backward:
        return AnimGraph(offsets=offsets.copy(), target=target.copy(), cost=cost.copy(),
                         sprite=sprite, backward=np.zeros(n, dtype=bool), velocity=velocity,
                         reversal=np.zeros(target.shape[0], dtype=bool), n_sprites=n)
    src = np.repeat(np.arange(n, dtype=np.int64), np.diff(offsets))
    dst = target.astype(np.int64)
    # The four edge families: forward, backward, reversal into backward, reversal
    # into forward (see the module docstring).
    fam_src = [src, dst + n, dst, src + n]
    fam_dst = [dst, src + n, src + n, dst]
    fam_rev = [False, False, True, True]
    all_src = np.concatenate(fam_src)
    all_dst = np.concatenate(fam_dst)
    all_cost = np.concatenate([cost] * 4)
    all_rev = np.concatenate([np.full(src.shape[0], r) for r in fam_rev])
    order = np.lexsort((all_dst, all_src))
    all_src, all_dst, all_cost, all_rev = (all_src[order], all_dst[order], all_cost[order],
                                           all_rev[order])
    counts = np.bincount(all_src, minlength=2 * n)
    new_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return AnimGraph(offsets=new_offsets, target=all_dst.astype(np.int32), cost=all_cost,
                     sprite=np.concatenate([sprite, sprite]),
                     backward=np.concatenate([np.zeros(n, bool), np.ones(n, bool)]),
                     velocity=np.concatenate([velocity, -velocity]), reversal=all_rev,
                     n_sprites=n)


def cost_unit(bundle) -> float:
    """Mean non-zero transition cost of the bundle: the unit of constraint weights."""
    c = np.asarray(bundle.edge_cost, dtype=np.float64)
    c = c[np.isfinite(c) & (c > 0)]
    return float(c.mean()) if c.size else 1.0


def body_length(bundle, samples: int = 512, threshold: int = 128) -> float:
    """The creature's length in world units: the median opaque extent of its tiles
    along their principal axis, over ``samples`` evenly spaced sprites, divided by
    ``tile_scale``.

    Raises
    ------
    VspriteError
        If the sampled tiles are all transparent.
    """
    n = bundle.n_sprites
    pick = np.unique(np.linspace(0, n - 1, min(n, samples)).round().astype(np.int64))
    alpha = np.asarray(bundle.tiles[pick, :, :, 3])
    t = alpha.shape[1]
    mask = alpha >= threshold
    yy, xx = np.mgrid[0:t, 0:t].astype(np.float64) + 0.5
    w = mask.astype(np.float64)
    total = w.sum(axis=(1, 2))
    ok = total >= 2
    if not ok.any():
        raise VspriteError(f"{bundle.path or 'bundle'}: the tiles are transparent; cannot "
                           f"measure the creature's length")
    w, total, mask = w[ok], total[ok], mask[ok]
    mx = (w * xx).sum(axis=(1, 2)) / total
    my = (w * yy).sum(axis=(1, 2)) / total
    dx = xx[None] - mx[:, None, None]
    dy = yy[None] - my[:, None, None]
    sxx = (w * dx * dx).sum(axis=(1, 2))
    syy = (w * dy * dy).sum(axis=(1, 2))
    sxy = (w * dx * dy).sum(axis=(1, 2))
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # principal axis
    proj = dx * np.cos(angle)[:, None, None] + dy * np.sin(angle)[:, None, None]
    hi = np.where(mask, proj, -np.inf).max(axis=(1, 2))
    lo = np.where(mask, proj, np.inf).min(axis=(1, 2))
    extent = hi - lo + 1.0
    return float(np.median(extent)) / float(bundle.tile_scale)
