"""Tracking several creatures: blobs are assigned to tracks by position.

Each frame, every live track predicts its position (constant velocity), and the
blobs are matched to the predictions by the Hungarian method on the distance
(gated by the creature's size) plus an appearance term (the distance of colour
histograms). A track is a
creature's identity; its *run* is the stretch of consecutive frames with a
usable matte. A run ends when

* the creature's blob touches the image border;
* it merges with another creature: a live track that found no blob of its own
  predicts a position on (or in the box of) this blob, or the blob is more
  than ``MERGE_GROWTH`` times the track's recent area;
* it disappears (no blob matched in a frame).

A track survives ``max_gap`` frames without a match (hidden, merged or outside
the frame) so identity carries across such breaks; then the track dies and a
later blob starts a new one.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from ._runs import Run

#: A matched blob this much larger than the track's recent area is taken as a merge.
MERGE_GROWTH = 1.5
#: Weight of the appearance difference (0..1) against the gated distance (0..1).
COLOUR_WEIGHT = 1.0


def _near_box(point, box, margin) -> bool:
    if box is None:
        return False
    x0, y0, x1, y1 = box
    return x0 - margin <= point[0] <= x1 + margin and y0 - margin <= point[1] <= y1 + margin


def appearance(blob, track) -> float:
    """Total-variation distance (0 same, 1 disjoint) of colour histograms."""
    return 0.5 * float(np.abs(blob.colour - track.colour).sum())
_FORBIDDEN = 1e6


class Track:
    __slots__ = ("id", "pos", "vel", "area", "colour", "last_seen", "run", "last_usable",
                 "coasting", "region")

    def __init__(self, track_id, blob, frame):
        self.id = track_id
        self.pos = blob.centroid.copy()
        self.vel = np.zeros(2)
        self.area = blob.area
        self.colour = blob.colour.copy()
        self.last_seen = frame
        self.run: Run | None = None
        self.last_usable = -10
        self.coasting = 0
        self.region = None  # box of the merged blob the track is hidden in

    def predict(self, frame) -> np.ndarray:
        return self.pos + self.vel * (frame - self.last_seen)

    def gate(self, frame) -> float:
        gap = frame - self.last_seen
        return max(12.0, 0.7 * np.sqrt(self.area)) * (1.0 + 0.5 * (gap - 1)) \
            + np.hypot(*self.vel) * gap


class Tracker:
    """Assigns blobs to tracks frame by frame and cuts runs.

    Parameters
    ----------
    objects : int
        Most creatures tracked at once (``--objects``).
    on_run_end : callable
        Called with each finished :class:`Run`.
    on_sprite : callable
        Called with the run after each usable sprite is added.
    max_gap : int
        Frames a track may go unseen before it dies.
    new_run : callable, optional
        ``new_run(track_id) -> Run``.
    """

    def __init__(self, objects: int, on_run_end, on_sprite, max_gap: int = 15,
                 new_run=None):
        self.objects = int(objects)
        self.new_run = new_run or (lambda track_id: Run(track=track_id))
        self.on_run_end = on_run_end
        self.on_sprite = on_sprite
        self.max_gap = int(max_gap)
        self.tracks: list[Track] = []
        self.next_id = 0
        self.merged_blobs = 0
        self.border_blobs = 0

    def _end_run(self, track: Track) -> None:
        if track.run is not None:
            self.on_run_end(track.run)
            track.run = None

    def _use(self, track: Track, blob, frame: int, usable: bool) -> None:
        if not usable:
            self._end_run(track)
            return
        if track.run is not None and track.last_usable != frame - 1:
            self._end_run(track)
        if track.run is None:
            track.run = self.new_run(track.id)
        track.run.add(frame, blob)
        track.last_usable = frame
        self.on_sprite(track.run)

    def update(self, frame: int, blobs: list) -> int:
        """Process one frame's blobs (largest first); returns usable sprites added."""
        for t in self.tracks:
            if frame - t.last_seen > self.max_gap:
                self._end_run(t)
        live = [t for t in self.tracks if frame - t.last_seen <= self.max_gap]
        self.tracks = live
        blobs = blobs[: self.objects]
        nb, nt = len(blobs), len(live)
        predicted = [t.predict(frame) for t in live]
        cost = np.full((nt, nb), _FORBIDDEN)
        for j, t in enumerate(live):
            gate = t.gate(frame)
            for b, blob in enumerate(blobs):
                d = float(np.hypot(*(blob.centroid - predicted[j])))
                if t.coasting and (d <= gate or blob.contains(predicted[j]) or
                                   _near_box(blob.centroid, t.region, np.sqrt(t.area))):
                    # Where a creature hidden in a merge went is unknown: any blob
                    # leaving that merge may be it; appearance decides.
                    cost[j, b] = 1.0 + COLOUR_WEIGHT * appearance(blob, t)
                elif d <= gate or blob.contains(predicted[j]):
                    cost[j, b] = min(d / gate, 1.0) + COLOUR_WEIGHT * appearance(blob, t)
        assigned_track, assigned_blob = {}, {}
        if nt and nb:
            rows, cols = linear_sum_assignment(cost)
            for j, b in zip(rows, cols):
                if cost[j, b] < _FORBIDDEN:
                    assigned_track[j], assigned_blob[b] = b, j
        # Merges: a blob also holds a live track that got no blob of its own (its
        # prediction lies on the blob, or in its box for a track already hidden in
        # a merge), or it suddenly grew.
        hidden = {b: [] for b in range(nb)}
        for k, t in enumerate(live):
            if k in assigned_track:
                continue
            margin = 0.3 * np.sqrt(t.area)
            for b, blob in enumerate(blobs):
                x0, y0, x1, y1 = blob.bbox
                p = predicted[k]
                if blob.contains(p, tolerance=3) or (t.coasting and x0 - margin <= p[0] <= x1 + margin
                                                     and y0 - margin <= p[1] <= y1 + margin):
                    hidden[b].append(k)
                    break
        added = 0
        touched = set()
        for b, blob in enumerate(blobs):
            j = assigned_blob.get(b)
            owners = ([j] if j is not None else []) + hidden[b]
            if len(owners) >= 2:
                # A blob whose colour matches one owner and clearly not the others is
                # that creature alone: the others are lost, not hidden in it.
                dist = {k: appearance(blob, live[k]) for k in owners}
                best = min(owners, key=dist.get)
                rest = [dist[k] for k in owners if k != best]
                if dist[best] < 0.15 and min(rest) > 0.5:
                    owners, j = [best], best
                    if best in hidden[b]:
                        assigned_track[best], assigned_blob[b] = b, best
            grew = j is not None and blob.area > MERGE_GROWTH * live[j].area
            if grew and len(owners) == 1:
                # One creature, suddenly larger: something joined it (unusable), or
                # it really grew; the area adapts, so a lasting change is accepted.
                t = live[j]
                self.merged_blobs += 1
                self._end_run(t)
                t.vel = (blob.centroid - t.pos) / max(frame - t.last_seen, 1)
                t.pos = blob.centroid.copy()
                t.area = 0.85 * t.area + 0.15 * blob.area
                t.last_seen = frame
                t.coasting = 0
                touched.add(j)
                continue
            if len(owners) >= 2:
                self.merged_blobs += 1
                for k in owners:
                    t = live[k]
                    self._end_run(t)
                    # Coast on the merged blob until the creatures part.
                    t.pos = blob.nearest_point(predicted[k])
                    t.region = blob.bbox
                    t.last_seen = frame
                    t.vel *= 0.9
                    t.coasting += 1
                    touched.add(k)
                    if t.coasting > 20 * self.max_gap:  # gone for good: let it die
                        t.last_seen = frame - self.max_gap
                continue
            if j is not None:
                t = live[j]
                gap = frame - t.last_seen
                step = (blob.centroid - t.pos) / max(gap, 1)
                fresh = t.last_usable < frame - gap or t.coasting
                t.vel = step if fresh else 0.5 * t.vel + 0.5 * step
                if t.coasting:
                    t.vel = np.zeros(2)
                t.pos = blob.centroid.copy()
                t.area = 0.7 * t.area + 0.3 * blob.area
                t.colour = 0.8 * t.colour + 0.2 * blob.colour
                t.last_seen = frame
                t.coasting = 0
                touched.add(j)
            elif len(self.tracks) < self.objects:
                t = Track(self.next_id, blob, frame)  # a new creature
                self.next_id += 1
                self.tracks.append(t)  # self.tracks is live
                touched.add(len(live) - 1)
            else:
                # All creatures are tracked: a lost one has reappeared far away.
                idle = [k for k in range(len(live)) if k not in touched
                        and k not in assigned_track and frame - live[k].last_seen >= 3]
                if not idle:
                    continue
                k = min(idle, key=lambda k: appearance(blob, live[k]))
                t = live[k]
                self._end_run(t)
                t.pos, t.vel, t.area = blob.centroid.copy(), np.zeros(2), blob.area
                t.colour, t.last_seen, t.coasting = blob.colour.copy(), frame, 0
                touched.add(k)
            if blob.border:
                self.border_blobs += 1
            self._use(t, blob, frame, not blob.border)
            added += int(not blob.border)
        # Tracks with no blob this frame: their run ends here.
        for k, t in enumerate(live):
            if k not in touched:
                self._end_run(t)
        return added

    def close(self) -> None:
        for t in self.tracks:
            self._end_run(t)
