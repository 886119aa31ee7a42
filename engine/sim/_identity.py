"""Identity modes: who a played creature is, on bundles from several individuals.

A bundle built from footage of several creatures (``vsprite extract --objects N``)
records, per sprite, the individual it shows (the optional ``individual`` array,
FORMAT.md; ``-1`` unknown). The bundle's graph joins sprites of different
individuals wherever they look and move alike, so a free walk changes who is
shown: on pedestrians, clothes change colour. The World offers three modes:

- ``"free"``: the bundle's graph as built (any transition);
- ``"similar"``: an appearance term in the cost of every transition between two
  individuals, ``APPEARANCE_COST`` sigma per unit of their colour distance (the
  distance of their colour histograms over the typical distance of one sprite's
  histogram from its own individual's). Between look-alikes (distance about 1
  or less) a switch costs about what a pose mismatch does, so they still mix;
  to a creature that looks different it costs several sigma, and the tables
  take it only where steering gains more;
- ``"character"``: an individual whose own transitions hold a core that stands
  alone (below) keeps only those: a walk that reaches it stays that individual.
  Individuals that cannot stand alone keep every transition, with the
  appearance term and ``SWITCH_COST`` sigma more on a switch, so that no
  creature is stuck heading one way.

A core stands alone when it is strongly connected and holds moving sprites
heading near every one of the bundle's directions (``COVER_DEG``), so that it can
steer anywhere.

The step kernel is the same in every mode: the mode derives a graph from the
bundle's, re-solves the bundle's value tables on it (the Bellman equations of
FORMAT.md, with :mod:`vsprite.sim.policy`), and the World steers on those. A
bundle without the ``individual`` array (older builds, one creature) steers the
same in every mode.

Measured (``vsprite inspect --quality`` per mode: the share of played
transitions that switch individual; median heading error, compass / half-way
goals; exact cycles):

- vtest.avi, first 300 frames (9 walkers): free 11.6%, 4.2 / 5.2 deg, 2.3%;
  similar 5.6%, 4.5 / 4.8 deg, 2.3%; character 2.0%, 4.5 / 4.3 deg, 1.6%.
- vtest.avi, whole clip (19 walkers): free 13.5%, 1.8 / 2.3 deg; similar 5.5%,
  2.2 / 2.6 deg; character 1.6%, 2.3 / 2.8 deg; no cycles.
- the same with ``--mirror`` (17): free 4.5%, similar 1.7%, character 0.2%;
  cycles 1.6%, 3.9%, 10.9%.
- 3 synthetic fish (two look alike): free 15.2%, 4.7 / 5.0 deg; similar 2.9%,
  5.9 / 6.9 deg; character 0.0%, 10.9 / 9.8 deg; cycles 0, 0, 0.8%.

``similar`` is the default: it cuts switches 2.5 to 5 times for a fraction of
a degree of heading on real footage (in the fish crowd, its remaining switches
are between the two look-alikes). A higher ``APPEARANCE_COST`` cuts more
switches but walks that stay one individual have fewer ways out of a loop
(1.0: mirrored vtest cycles 7 to 11%, half-way error 1.4 -> 3.5 deg).
``character`` is strictest, but an individual that stands alone steers on its
own footage only (the crowd's fish, 900 sprites each: 11 deg), and few of
vtest's walkers cover every direction (0 of 9 in 300 frames, 1 of 19 in all).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
import vsprite.kernel_cache  # noqa: F401  (numba's cache follows every kernel source: see there)

from ..errors import VspriteError
from .policy import solve_table

#: The identity modes of :class:`vsprite.sim.World` (``identity=``).
IDENTITY_MODES = ("free", "similar", "character")
#: The World's default mode (chosen by measurement: see above).
DEFAULT_IDENTITY = "similar"
#: A core stands alone when, for each of the bundle's directions, some of its
#: moving sprites head within this angle of it (beyond half the gap between
#: neighbouring directions, where the in-between tables take over).
COVER_DEG = 10.0
#: Sprites per direction a core needs within the cover angle.
COVER_SPRITES = 2
#: Extra cost, in units of sigma, of a transition to another individual from a
#: sprite whose group does not stand alone.
SWITCH_COST = 1.0
#: Cost, in units of sigma per unit of colour distance (see above), of a
#: transition between two individuals (``"similar"``, ``"character"``).
APPEARANCE_COST = 0.5

_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass
class IdentityGraph:
    """What a mode derives from a bundle: a bundle to steer on, and its figures."""

    mode: str
    derived: object                 # an vsprite.Bundle, or None: steer on the source itself
    individual: np.ndarray          # (N,) i4, -1 unknown
    group: np.ndarray               # (N,) i4: the stand-alone core holding each sprite, -1 none
    individuals: int                # distinct known individuals
    stand_alone: int                # individuals with a stand-alone core of their own
    edges_dropped: int              # transitions of the bundle the mode removed
    source: object = None           # weakref.ref to the bundle (the cache must not hold it)

    @property
    def bundle(self):
        """The bundle the World steers on: the derived one, or the source itself."""
        return self.derived if self.derived is not None else self.source()


def check_mode(identity) -> str:
    mode = str(identity)
    if mode not in IDENTITY_MODES:
        raise VspriteError(f"unknown identity mode {identity!r} (expected one of "
                           f"{', '.join(IDENTITY_MODES)})")
    return mode


def individuals_of(bundle) -> np.ndarray:
    """The bundle's ``individual`` array, or ``-1`` everywhere when it has none."""
    ind = getattr(bundle, "individual", None)
    if ind is None:
        return np.full(len(bundle.velocity), -1, np.int32)
    return np.asarray(ind, np.int32)


def identity_graph(bundle, identity: str = DEFAULT_IDENTITY) -> IdentityGraph:
    """The graph and tables of ``identity`` on ``bundle`` (cached per bundle)."""
    mode = check_mode(identity)
    per_bundle = _cache.setdefault(bundle, {})
    if mode not in per_bundle:
        per_bundle[mode] = _derive(bundle, mode)
        per_bundle[mode].source = weakref.ref(bundle)
    return per_bundle[mode]


def steering_bundle(bundle, identity: str = DEFAULT_IDENTITY):
    """The bundle a World in mode ``identity`` steers on (``bundle`` for "free")."""
    return identity_graph(bundle, identity).bundle


def identity_switches(bundle, came_from, went_to) -> np.ndarray:
    """Per transition, whether it shows another known individual than before."""
    ind = individuals_of(bundle)
    a, b = ind[np.asarray(came_from)], ind[np.asarray(went_to)]
    return (a != b) & (a >= 0) & (b >= 0)


# ---------------------------------------------------------------- appearance

#: Colour histogram bins per channel of the appearance term.
COLOUR_BINS = 4


def appearance(bundle) -> np.ndarray:
    """Per sprite, the histogram of its opaque pixels' colours (``COLOUR_BINS``
    per channel, weighted by alpha, summing to 1): ``(N, COLOUR_BINS**3)``. A
    histogram does not change as the creature turns in its tile, and holds both
    colours of a two-coloured creature (a shirt and trousers)."""
    tiles = np.ascontiguousarray(bundle.tiles)
    n = tiles.shape[0]
    out = np.zeros((n, COLOUR_BINS ** 3), np.float64)
    _colour_histograms(tiles.reshape(n, -1, 4), COLOUR_BINS, out)
    return out


@njit(cache=True, parallel=True)
def _colour_histograms(tiles, bins, out):
    # Premultiplied: a channel's colour is rgb / alpha; faint edge pixels
    # (alpha < 128) are left out.
    for i in prange(tiles.shape[0]):
        total = 0.0
        for p in range(tiles.shape[1]):
            a = np.int64(tiles[i, p, 3])
            if a < 128:
                continue
            cell = 0
            for c in range(3):
                q = (np.int64(tiles[i, p, c]) * bins) // a
                cell = cell * bins + min(q, bins - 1)
            out[i, cell] += a
            total += a
        if total > 0:
            for k in range(out.shape[1]):
                out[i, k] /= total


def individual_colours(bundle, ind: np.ndarray):
    """``(colour, typical)``: per sprite, the mean appearance of its individual
    (its own where unknown), and the median distance (half the L1 norm: the
    share of pixels whose colour differs) of a sprite's appearance from its
    individual's: the scale look-alikes are judged on."""
    look = appearance(bundle)
    colour = look.copy()
    known = ind >= 0
    if not known.any():
        return colour, 1.0
    ids, which = np.unique(ind[known], return_inverse=True)
    rows = np.flatnonzero(known)
    spread = np.empty(len(rows))
    for k in range(len(ids)):
        mine = rows[which == k]
        colour[mine] = look[mine].mean(0)
        spread[which == k] = 0.5 * np.abs(look[mine] - colour[mine]).sum(1)
    return colour, max(float(np.median(spread)), 1e-3)


# ---------------------------------------------------------------- derivation

def _derive(bundle, mode: str) -> IdentityGraph:
    ind = individuals_of(bundle)
    known = np.unique(ind[ind >= 0])
    n = len(ind)
    offsets = np.asarray(bundle.edge_offsets, np.int64)
    target = np.asarray(bundle.edge_target, np.int64)
    source = np.repeat(np.arange(n), np.diff(offsets))
    same = (ind[source] == ind[target]) & (ind[source] >= 0)
    core = _stand_alone_cores(bundle, source, target, same)
    stand = int(len(np.unique(ind[core >= 0])))
    if mode == "free" or len(known) < 2:
        return IdentityGraph(mode, None, ind, np.full(n, -1, np.int32), len(known), stand, 0)
    switch = ~same & (ind[source] >= 0) & (ind[target] >= 0)
    # The appearance term: a switch costs in proportion to how much the two
    # individuals differ (in units of one individual's own spread).
    colours, typical = individual_colours(bundle, ind)
    dist = np.zeros(len(target))
    dist[switch] = 0.5 * np.abs(colours[source[switch]] - colours[target[switch]]).sum(1) \
        / typical
    cost = np.asarray(bundle.edge_cost, np.float64) + APPEARANCE_COST * bundle.sigma * dist
    group = np.full(n, -1, np.int64)
    keep = np.ones(len(target), bool)
    if mode == "character":
        # Individuals that stand alone keep their own core's transitions only;
        # the others switch where steering needs it, at a price.
        group = core
        in_core = group[source] >= 0
        keep = np.where(in_core, same & (group[target] == group[source]), True)
        cost = np.where(~in_core & switch, cost + SWITCH_COST * bundle.sigma, cost)
    derived = _resolved(bundle, keep, cost)
    return IdentityGraph(mode, derived, ind, group.astype(np.int32), len(known), stand,
                         int((~keep).sum()))


def _stand_alone_cores(bundle, source, target, allowed) -> np.ndarray:
    """Per sprite, the id of the strongly connected component of the ``allowed``
    transitions that holds it, where that component stands alone; else -1."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(bundle.velocity)
    s, t = source[allowed], target[allowed]
    graph = csr_matrix((np.ones(len(s), np.int8), (s, t)), shape=(n, n))
    _, labels = connected_components(graph, directed=True, connection="strong")
    sizes = np.bincount(labels, minlength=labels.max() + 1 if n else 0)
    heading = np.arctan2(bundle.velocity[:, 1], bundle.velocity[:, 0]).astype(np.float64)
    speed = np.hypot(bundle.velocity[:, 0], bundle.velocity[:, 1]).astype(np.float64)
    moving = speed > max(float(bundle.meta.get("still_speed", 0.0)),
                         0.1 * float(np.percentile(speed, 90)) if n else 0.0)
    directions = np.asarray(bundle.directions, np.float64)
    gaps = np.diff(np.append(np.sort(directions), directions.min() + 2 * np.pi))
    reach = 0.5 * float(gaps.max()) + math.radians(COVER_DEG)
    # diff[d, i]: angle from direction d to sprite i's heading.
    diff = np.abs((heading[None, :] - directions[:, None] + np.pi) % (2 * np.pi) - np.pi)
    near = (diff <= reach) & moving[None, :]
    # Per component and direction, its sprites heading near that direction.
    cover = np.stack([np.bincount(labels[row], minlength=len(sizes)) for row in near])
    alone = (sizes >= 2) & (cover >= COVER_SPRITES).all(0)
    out = np.where(alone[labels], labels, -1).astype(np.int64)
    return out


def _resolved(bundle, keep: np.ndarray, cost: np.ndarray):
    """A bundle with only the ``keep`` transitions at ``cost`` and its value
    tables solved anew on them (the bundle's direction terms unchanged)."""
    from vsprite.bundle import Bundle

    offsets = np.asarray(bundle.edge_offsets, np.int64)
    n = len(offsets) - 1
    source = np.repeat(np.arange(n), np.diff(offsets))
    counts = np.bincount(source[keep], minlength=n)
    new_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    new_target = np.ascontiguousarray(np.asarray(bundle.edge_target)[keep], np.int64)
    new_cost64 = np.ascontiguousarray(cost[keep], np.float64)
    new_cost = new_cost64.astype(np.float32)
    # Solve with the float32 costs the kernels read, so the tables agree with them.
    solve_cost = new_cost.astype(np.float64)
    alpha = float(bundle.alpha)
    dcost = np.asarray(bundle.direction_cost, np.float64)
    old = np.asarray(bundle.value_direction, np.float64)
    values = np.stack([solve_table(new_offsets, new_target, solve_cost, dcost[d], alpha,
                                   old[d, 0], old.shape[1]) for d in range(old.shape[0])])
    free = solve_table(new_offsets, new_target, solve_cost, np.zeros(n), alpha,
                       bundle.value_free, 1)[0]
    arrays = bundle.arrays()
    arrays.update(edge_offsets=new_offsets, edge_target=new_target.astype(np.int32),
                  edge_cost=new_cost, value_direction=values.astype(np.float32),
                  value_free=free.astype(np.float32))
    return Bundle(bundle.meta, arrays, None)
