"""Constraint terms: the control cost ``C_c`` of SPEC section 9, compiled for the searches.

Every term evaluates two ways, from the same formulas:

- :meth:`Term.step`: one time step for ``M`` candidate states of one sprite
  (beam search), given the other sprites' planned positions;
- :meth:`Term.sequence`: whole sequences, ``(C, n)`` candidates of one sprite at
  once (hill climbing, random play, the report).

Units. Distances are measured in body lengths and angles in radians, and every
weight is multiplied by the bundle's mean non-zero transition cost, so weight 1
trades a squared body length (or a radian) per frame against an average
transition.
"""

from __future__ import annotations


import numpy as np

from . import _kernels as K

#: The cost of a state that is not allowed at all (backward playback outside the
#: intervals that allow it). Finite, so sums never turn into NaN.
FORBIDDEN = 1e12


def wrap(angle):
    """Angles wrapped into ``[-pi, pi)``."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def heading_error(vel, angle, still: float) -> np.ndarray:
    """``|angle(vel) - angle|``, fading to ``pi/2`` for sprites slower than ``still``.

    A sprite that barely moves has no reliable heading: it neither meets nor
    misses a goal heading, so it is charged the error of a random heading.
    """
    vel = np.asarray(vel)
    speed = np.hypot(vel[..., 0], vel[..., 1])
    err = np.abs(wrap(np.arctan2(vel[..., 1], vel[..., 0]) - angle))
    g = np.clip(speed / max(still, 1e-12), 0.0, 1.0)
    return g * err + (1.0 - g) * (np.pi / 2)


class StepContext:
    """What :meth:`Term.step` sees: ``M`` candidate states of sprite ``i`` at step ``t``."""

    def __init__(self, i, t, nodes, prev_nodes, pos, vel, progress, others, planned):
        self.i = i
        self.t = t
        self.nodes = nodes
        self.prev_nodes = prev_nodes
        self.pos = pos
        self.vel = vel
        self.progress = progress      # term id -> (M,) progress of the parent state
        self.new_progress = {}        # term id -> (M,) progress after this step
        self.others = others          # (S, n, 2) planned positions of every sprite
        self.planned = planned        # (S,) which sprites have a plan


class SequenceContext:
    """What :meth:`Term.sequence` sees: ``C`` candidate sequences of sprite ``i``."""

    def __init__(self, i, nodes, pos, vel, others, planned):
        self.i = i
        self.nodes = nodes
        self.pos = pos
        self.vel = vel
        self.others = others
        self.planned = planned
        self.cache = {}


class Term:
    """Base class. ``sprites`` are the sprites it binds; ``active`` the steps it acts on.

    Attributes
    ----------
    spec : ConstraintSpec or None
        What the scene said (None for internal terms).
    weight : float
        Scene weight times the cost unit.
    active : ndarray of bool, (n,)
    """

    pair = False
    needs_progress = False

    def __init__(self, spec, problem, weight, active, sprites):
        self.spec = spec
        self.weight = float(weight)
        self.active = active
        self.sprites = tuple(sprites)
        self.body = problem.body
        self.still = problem.still_speed
        self._typical_speed = problem.typical_speed
        self.graph = problem.graph
        self.id = id(self)

    @property
    def label(self) -> str:
        return self.spec.label if self.spec is not None else type(self).__name__

    @property
    def kind(self) -> str:
        return self.spec.type if self.spec is not None else "internal"

    def involves(self, i: int) -> bool:
        return i in self.sprites

    def relevant(self, i: int, planned) -> bool:
        """Whether the term can be evaluated for sprite ``i`` now (partners planned)."""
        return self.involves(i)

    def step(self, ctx: StepContext) -> np.ndarray:
        raise NotImplementedError

    def sequence(self, ctx: SequenceContext, share: bool = False) -> np.ndarray:
        """Cost of each candidate sequence, ``(C,)``. ``share``: only the part the
        report attributes to sprite ``ctx.i`` (pair terms split their cost)."""
        raise NotImplementedError

    def lookahead(self, ctx: StepContext) -> np.ndarray | None:
        """An estimate of the cost still to come, for ranking beam entries only."""
        return None

    def _masked_sum(self, per_step):
        return (per_step * self.active[None, :]).sum(axis=1)


# ------------------------------------------------------------------------ unary terms

class PositionTerm(Term):
    """A term that is a function of the sprite's position alone, ``_cost(pos)``."""

    def _cost(self, pos):
        raise NotImplementedError

    def step(self, ctx):
        if not self.active[ctx.t]:
            return 0.0
        return self._cost(ctx.pos)

    def sequence(self, ctx, share=False):
        return self._masked_sum(self._cost(ctx.pos))


class LocationTerm(PositionTerm):
    """``w * min(d, cap)^2``, ``d`` the distance to a fixed point in body lengths."""

    def __init__(self, spec, problem, weight, active, sprites, target, cap):
        super().__init__(spec, problem, weight, active, sprites)
        self.target = np.asarray(target, dtype=np.float64)
        self.cap2 = np.inf if cap is None else (cap / self.body) ** 2

    def _cost(self, pos):
        d2 = ((pos - self.target) ** 2).sum(axis=-1) / self.body ** 2
        return self.weight * np.minimum(d2, self.cap2)

    def lookahead(self, ctx):
        # Before the interval: the distance a sprite swimming at a typical speed
        # cannot cover by the first active step will be charged there, so the beam
        # heads for a target it must reach at a given time (a ranking heuristic).
        steps = np.flatnonzero(self.active)
        if not steps.size or ctx.t >= steps[0]:
            return None
        v = self._typical_speed / self.body                 # body lengths per step
        reach = v * (steps[0] - ctx.t)
        d = np.sqrt(((ctx.pos - self.target) ** 2).sum(axis=-1)) / self.body
        late = np.maximum(d - reach, 0.0)
        # sum over the active steps k = 0.. of max(late - v k, 0)^2, in closed form.
        k = np.minimum(np.ceil(late / v), steps.size)
        s1 = k * (k - 1) / 2
        s2 = (k - 1) * k * (2 * k - 1) / 6
        total = k * late ** 2 - 2 * late * v * s1 + v * v * s2
        return self.weight * np.minimum(total, steps.size * self.cap2)


class VelocityTerm(Term):
    """``w * |angle(v) - heading|``."""

    def __init__(self, spec, problem, weight, active, sprites, angle):
        super().__init__(spec, problem, weight, active, sprites)
        self.angle = float(angle)

    def step(self, ctx):
        if not self.active[ctx.t]:
            return 0.0
        return self.weight * heading_error(ctx.vel, self.angle, self.still)

    def sequence(self, ctx, share=False):
        return self._masked_sum(self.weight * heading_error(ctx.vel, self.angle, self.still))


class FrameTerm(Term):
    """``0`` while the shown sprite is in the allowed set, else ``w`` per frame."""

    def __init__(self, spec, problem, weight, active, sprites, allowed_sprites):
        super().__init__(spec, problem, weight, active, sprites)
        self.allowed = allowed_sprites[self.graph.sprite]      # per node
        self.penalty = np.where(self.allowed, 0.0, self.weight)
        steps = np.flatnonzero(active)
        self.first = int(steps[0]) if steps.size else 0
        self.last = int(steps[-1]) if steps.size else -1
        self._hops = None
        self._problem = problem

    def hops_to_allowed(self):
        """Fewest transitions from each node into the allowed set (inf: never)."""
        if self._hops is None:
            from ._dijkstra import distances

            goal = np.flatnonzero(self.allowed)
            self._hops = distances(self.graph, goal, weights=np.ones(self.graph.n_edges),
                                   reverse=True) if goal.size else np.full(
                self.graph.n_nodes, np.inf)
        return self._hops

    def step(self, ctx):
        if not self.active[ctx.t]:
            return 0.0
        return self.penalty[ctx.nodes]

    def sequence(self, ctx, share=False):
        return self._masked_sum(self.penalty[ctx.nodes])

    def lookahead(self, ctx):
        t = ctx.t
        if t > self.last:
            return None
        hops = self.hops_to_allowed()[ctx.nodes]
        hops = np.where(np.isfinite(hops), hops, 1e6)
        if t < self.first:
            late = np.maximum(hops - (self.first - t), 0.0)
        else:
            late = np.maximum(hops - 1.0, 0.0)
        return self.weight * np.minimum(late, self.last - max(t, self.first - 1))


class AreaTerm(PositionTerm):
    """``0`` inside the area, else ``w * (1 + distance outside in body lengths)``.

    The distance term is an extension of SPEC's flat penalty: it tells the
    searches which way is back inside.
    """

    def __init__(self, spec, problem, weight, active, sprites, polygon=None, mask=None,
                 extent=None):
        super().__init__(spec, problem, weight, active, sprites)
        self.polygon = None if polygon is None else np.asarray(polygon, dtype=np.float64)
        if mask is not None:
            from scipy.ndimage import distance_transform_edt

            self.inside = mask  # (H, W) bool, row 0 at the top (largest v)
            self.extent = np.asarray(extent, dtype=np.float64)
            h, w = mask.shape
            self.pixel = np.array([(extent[2] - extent[0]) / w, (extent[3] - extent[1]) / h])
            self.outside_dist = distance_transform_edt(~mask, sampling=self.pixel[::-1])

    def outside_distance(self, pos):
        """0 inside, else the distance to the area (world units), ``pos (..., 2)``."""
        if self.polygon is not None:
            return _polygon_outside(self.polygon, pos)
        u0, v0, u1, v1 = self.extent
        h, w = self.inside.shape
        col = np.floor((pos[..., 0] - u0) / self.pixel[0]).astype(np.int64)
        row = np.floor((v1 - pos[..., 1]) / self.pixel[1]).astype(np.int64)
        cc = np.clip(col, 0, w - 1)
        rr = np.clip(row, 0, h - 1)
        d = self.outside_dist[rr, cc]
        # Beyond the image everything is outside: add the distance to the image.
        du = np.maximum(np.maximum(u0 - pos[..., 0], pos[..., 0] - u1), 0.0)
        dv = np.maximum(np.maximum(v0 - pos[..., 1], pos[..., 1] - v1), 0.0)
        beyond = np.hypot(du, dv)
        d = np.where(beyond > 0, d + beyond + 0.5 * self.pixel.min(), d)
        return d

    def _cost(self, pos):
        d = self.outside_distance(pos)
        return np.where(d > 0, self.weight * (1.0 + d / self.body), 0.0)


def _polygon_outside(poly, pos):
    """Distance from points to a polygon, 0 inside (even-odd rule)."""
    p = np.asarray(pos, dtype=np.float64)
    x = p[..., 0][..., None]
    y = p[..., 1][..., None]
    a = poly
    b = np.roll(poly, -1, axis=0)
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    crosses = ((ay > y) != (by > y)) & (x < (bx - ax) * (y - ay) / np.where(
        by != ay, by - ay, 1e-300) + ax)
    inside = (crosses.sum(axis=-1) % 2) == 1
    dx, dy = bx - ax, by - ay
    dd = np.maximum(dx * dx + dy * dy, 1e-300)
    u = np.clip(((x - ax) * dx + (y - ay) * dy) / dd, 0.0, 1.0)
    rx, ry = x - ax - u * dx, y - ay - u * dy
    d = np.sqrt((rx * rx + ry * ry).min(axis=-1))
    return np.where(inside, 0.0, d)


class TimedPathTerm(Term):
    """A target moving along the path: ``w * (d/body)^2 + w * h * heading error``.

    The target's arc length is a function of time: an even pace over the active
    interval, or piecewise even between keyframe times. Following a moving target
    gives an even speed instead of rushing to a keyframe and waiting there.
    """

    def __init__(self, spec, problem, weight, active, sprites, curve, arc_of_step,
                 heading_weight):
        super().__init__(spec, problem, weight, active, sprites)
        self.curve = curve
        self.arc = arc_of_step                      # (n,) target arc length per step
        self.target = curve.at(arc_of_step)         # (n, 2)
        self.tangent = curve.tangent_angle(arc_of_step)
        self.heading_weight = float(heading_weight)

    def _cost(self, pos, vel, t):
        d2 = ((pos - self.target[t]) ** 2).sum(axis=-1) / self.body ** 2
        cost = self.weight * d2
        if self.heading_weight > 0:
            cost = cost + self.weight * self.heading_weight * heading_error(
                vel, self.tangent[t], self.still)
        return cost

    def step(self, ctx):
        if not self.active[ctx.t]:
            return 0.0
        return self._cost(ctx.pos, ctx.vel, ctx.t)

    def sequence(self, ctx, share=False):
        n = ctx.pos.shape[1]
        return self._masked_sum(self._cost(ctx.pos, ctx.vel, np.arange(n)[None, :]))


class PathTerm(Term):
    """Follow a path, with the progress along it in the state (SPEC section 9).

    Per step: ``w * (d/body)^2`` for the distance ``d`` to the path near the
    progress so far, ``w * h * |angle(v) - angle(tangent)|``, and ``w * g *
    (remaining length)/body`` so that of two states the one further along is
    preferred. After the end of the path only the distance (to its end) counts.
    """

    needs_progress = True

    def __init__(self, spec, problem, weight, active, sprites, curve, heading_weight,
                 progress_weight, max_speed):
        super().__init__(spec, problem, weight, active, sprites)
        self.curve = curve
        self.spacing = float(curve.s[1] - curve.s[0])
        self.heading_weight = float(heading_weight)
        self.progress_weight = float(progress_weight)
        self.back = 1.0 * max_speed + self.spacing
        self.fwd = 4.0 * max_speed + 2 * self.spacing
        self.angles = np.concatenate([curve.segment_angle, curve.segment_angle[-1:]])
        steps = np.flatnonzero(active)
        self.first = int(steps[0]) if steps.size else 0
        self.last = int(steps[-1]) if steps.size else -1

    def _cost(self, dist, progress, segment, vel):
        length = self.curve.length
        cost = self.weight * (dist / self.body) ** 2
        remaining = np.maximum(length - progress, 0.0)
        if self.progress_weight > 0:
            cost = cost + self.weight * self.progress_weight * remaining / self.body
        if self.heading_weight > 0:
            err = heading_error(vel, self.angles[segment], self.still)
            going = remaining > 0.5 * self.spacing
            cost = cost + np.where(going, self.weight * self.heading_weight * err, 0.0)
        return cost

    def step(self, ctx):
        t = ctx.t
        prog = ctx.progress.get(self.id)
        m = ctx.pos.shape[0]
        if prog is None or t == self.first:
            prog = np.zeros(m)
        if not self.active[t]:
            ctx.new_progress[self.id] = prog
            return 0.0
        dist = np.empty(m)
        new = np.empty(m)
        seg = np.empty(m, np.int64)
        K.path_step(self.curve.points, self.spacing, self.back, self.fwd,
                    np.ascontiguousarray(ctx.pos), np.ascontiguousarray(prog, np.float64),
                    dist, new, seg)
        ctx.new_progress[self.id] = new
        return self._cost(dist, new, seg, ctx.vel)

    def scan(self, pos):
        """Distance, progress and segment along sequences ``pos (C, n, 2)``."""
        c, n = pos.shape[:2]
        dist = np.zeros((c, n))
        prog = np.zeros((c, n))
        seg = np.zeros((c, n), np.int64)
        if self.last >= self.first:
            K.path_scan(self.curve.points, self.spacing, self.back, self.fwd,
                        np.ascontiguousarray(pos, np.float64), self.first, self.last, dist,
                        prog, seg)
        return dist, prog, seg

    def sequence(self, ctx, share=False):
        dist, prog, seg = self.scan(ctx.pos)
        return self._masked_sum(self._cost(dist, prog, seg, ctx.vel))


class BackwardTerm(Term):
    """Backward playback allowed: ``w`` per frame played backward, plus
    ``reverse_cost`` (times the cost unit) per change of direction."""

    def __init__(self, spec, problem, weight, active, sprites, reverse_cost):
        super().__init__(spec, problem, weight, active, sprites)
        self.reverse = float(reverse_cost)
        self.back = self.graph.backward

    def step(self, ctx):
        if not self.active[ctx.t]:
            return 0.0
        cost = self.weight * self.back[ctx.nodes]
        if ctx.prev_nodes is not None:
            cost = cost + self.reverse * (self.back[ctx.nodes] != self.back[ctx.prev_nodes])
        return cost

    def sequence(self, ctx, share=False):
        b = self.back[ctx.nodes]
        flips = np.zeros(b.shape)
        flips[:, 1:] = b[:, 1:] != b[:, :-1]
        return self._masked_sum(self.weight * b + self.reverse * flips)


class BackwardForbiddenTerm(Term):
    """Internal: backward nodes are not allowed where no backward constraint acts."""

    def __init__(self, problem, active, sprite):
        super().__init__(None, problem, FORBIDDEN, active, (sprite,))
        self.back = self.graph.backward

    @property
    def label(self):
        return "backward not allowed"

    def step(self, ctx):
        if not self.active[ctx.t]:
            return 0.0
        return FORBIDDEN * self.back[ctx.nodes]

    def sequence(self, ctx, share=False):
        return self._masked_sum(FORBIDDEN * self.back[ctx.nodes])


# ------------------------------------------------------------------------- pair terms

class FollowTerm(Term):
    """Location with another sprite as the target: ``w * min(d, cap)^2`` with ``d``
    the distance from the follower to the leader's position plus ``offset``."""

    pair = True

    def __init__(self, spec, problem, weight, active, followers, leader, offset, cap):
        super().__init__(spec, problem, weight, active, tuple(followers) + (leader,))
        self.followers = tuple(followers)
        self.leader = int(leader)
        self.offset = np.asarray(offset, dtype=np.float64)
        self.cap2 = np.inf if cap is None else (cap / self.body) ** 2

    def relevant(self, i, planned):
        if i == self.leader:
            return any(planned[f] for f in self.followers)
        return i in self.followers and bool(planned[self.leader])

    def _cost(self, follower_pos, leader_pos):
        d2 = ((follower_pos - leader_pos - self.offset) ** 2).sum(axis=-1) / self.body ** 2
        return self.weight * np.minimum(d2, self.cap2)

    def step(self, ctx):
        t = ctx.t
        if not self.active[t]:
            return 0.0
        if ctx.i == self.leader:
            total = 0.0
            for f in self.followers:
                if ctx.planned[f]:
                    total = total + self._cost(ctx.others[f, t][None, :], ctx.pos)
            return total
        return self._cost(ctx.pos, ctx.others[self.leader, t][None, :])

    def sequence(self, ctx, share=False):
        if ctx.i == self.leader:
            if share:
                return np.zeros(ctx.pos.shape[0])
            total = np.zeros(ctx.pos.shape[0])
            for f in self.followers:
                if ctx.planned[f]:
                    total += self._masked_sum(self._cost(ctx.others[f][None], ctx.pos))
            return total
        if not ctx.planned[self.leader]:
            return np.zeros(ctx.pos.shape[0])
        return self._masked_sum(self._cost(ctx.pos, ctx.others[self.leader][None]))


class CollisionTerm(Term):
    """``w * (1 + (d_min - d) / body)`` per frame for every pair of its sprites closer
    than ``d_min``.

    SPEC's ``w * max(d_min - d, 0)`` with a step at ``d_min`` (the steeper falloff
    SPEC allows), as the area term has: a pair that touches costs ``w`` per frame
    however slightly it overlaps, so the searches do not trade a small overlap for
    a little smoothness, and the linear part says which way is apart.
    """

    pair = True

    def __init__(self, spec, problem, weight, active, sprites, min_distance):
        super().__init__(spec, problem, weight, active, sprites)
        self.min_distance = float(min_distance)

    def relevant(self, i, planned):
        return i in self.sprites and any(planned[j] for j in self.sprites if j != i)

    def _cost(self, a, b):
        d = np.sqrt(((a - b) ** 2).sum(axis=-1))
        overlap = self.min_distance - d
        return np.where(overlap > 0, self.weight * (1.0 + overlap / self.body), 0.0)

    def step(self, ctx):
        t = ctx.t
        if not self.active[t]:
            return 0.0
        total = 0.0
        for j in self.sprites:
            if j != ctx.i and ctx.planned[j]:
                total = total + self._cost(ctx.pos, ctx.others[j, t][None, :])
        return total

    def sequence(self, ctx, share=False):
        total = np.zeros(ctx.pos.shape[0])
        for j in self.sprites:
            if j != ctx.i and ctx.planned[j]:
                total += self._masked_sum(self._cost(ctx.pos, ctx.others[j][None]))
        return 0.5 * total if share else total

    def collisions(self, positions) -> int:
        """Frames (within the active interval) in which any pair is closer than d_min."""
        hit = np.zeros(positions.shape[1], dtype=bool)
        for a in range(len(self.sprites)):
            for b in range(a + 1, len(self.sprites)):
                pa, pb = positions[self.sprites[a]], positions[self.sprites[b]]
                hit |= np.sqrt(((pa - pb) ** 2).sum(axis=-1)) < self.min_distance
        return int((hit & self.active).sum())
