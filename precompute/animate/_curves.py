"""Paths for the path constraint: polylines, Catmull-Rom and Bézier curves.

Every curve is turned into one dense polyline sampled evenly by arc length, so the
searches only ever measure distances to short straight segments and read
positions and tangents by arc length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CURVES = ("polyline", "catmull-rom", "bezier")
_FINE = 64  # samples per curve segment before resampling by arc length


@dataclass(frozen=True)
class Curve:
    """A path sampled evenly by arc length.

    Attributes
    ----------
    points : ndarray, (M, 2)
        Samples in the motion plane, ``spacing`` apart along the curve.
    s : ndarray, (M,)
        Arc length at each sample (``s[0] = 0``, ``s[-1] = length``).
    knots : ndarray, (K,)
        Arc length of each on-curve control point (all points of a polyline or
        Catmull-Rom curve; every third point of a Bézier curve): the keyframes.
    """

    points: np.ndarray
    s: np.ndarray
    knots: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def segment_angle(self) -> np.ndarray:
        """Heading of each sample segment (radians, CCW from +u), (M-1,)."""
        d = np.diff(self.points, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])

    def at(self, s) -> np.ndarray:
        """Points at arc lengths ``s`` (clamped to the curve), shape ``s.shape + (2,)``."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        return np.stack([np.interp(s, self.s, self.points[:, 0]),
                         np.interp(s, self.s, self.points[:, 1])], axis=-1)

    def tangent_angle(self, s) -> np.ndarray:
        """Heading of the curve at arc lengths ``s`` (radians)."""
        s = np.asarray(s, dtype=np.float64)
        seg = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        return self.segment_angle[seg]

    def distance(self, points, chunk: int = 4096) -> np.ndarray:
        """Distance of each point ``(..., 2)`` to the nearest point of the whole curve."""
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        a = self.points[:-1]
        d = self.points[1:] - a
        dd = np.maximum((d * d).sum(axis=1), 1e-18)
        out = np.empty(flat.shape[0])
        for lo in range(0, flat.shape[0], chunk):
            p = flat[lo:lo + chunk, None, :] - a[None, :, :]
            t = np.clip((p * d[None]).sum(axis=2) / dd[None], 0.0, 1.0)
            r = p - t[..., None] * d[None]
            out[lo:lo + chunk] = np.sqrt((r * r).sum(axis=2).min(axis=1))
        return out.reshape(pts.shape[:-1])

    def nearest_s(self, points, chunk: int = 4096) -> np.ndarray:
        """Arc length of the nearest curve point to each point ``(..., 2)``."""
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        a = self.points[:-1]
        d = self.points[1:] - a
        seg_len = np.sqrt((d * d).sum(axis=1))
        dd = np.maximum(seg_len ** 2, 1e-18)
        out = np.empty(flat.shape[0])
        for lo in range(0, flat.shape[0], chunk):
            p = flat[lo:lo + chunk, None, :] - a[None, :, :]
            t = np.clip((p * d[None]).sum(axis=2) / dd[None], 0.0, 1.0)
            r = p - t[..., None] * d[None]
            best = (r * r).sum(axis=2).argmin(axis=1)
            rows = np.arange(best.shape[0])
            out[lo:lo + chunk] = self.s[best] + t[rows, best] * seg_len[best]
        return out.reshape(pts.shape[:-1])


def on_curve_count(n_points: int, kind: str) -> int:
    """Number of keyframe (on-curve) points of a curve with ``n_points`` control points."""
    return (n_points - 1) // 3 + 1 if kind == "bezier" else n_points


def make_curve(points, kind: str = "polyline", spacing: float = 1.0) -> Curve:
    """Sample a curve through ``points`` evenly by arc length.

    Parameters
    ----------
    points : array_like, (K, 2)
        Control points in the motion plane. ``"polyline"`` and ``"catmull-rom"``
        pass through all of them (Catmull-Rom is the centripetal form, which never
        loops or cusps inside a segment); ``"bezier"`` is a chain of cubic
        segments ``P0 C1 C2 P1 C3 C4 P2 ...`` (``K = 3m + 1``) through every
        third point.
    kind : str
        One of :data:`CURVES`.
    spacing : float
        Distance between samples (world units).

    Raises
    ------
    ValueError
        Fewer than 2 points, a Bézier chain of the wrong length, or an unknown kind.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
        raise ValueError("a path needs at least 2 points of 2 coordinates")
    if kind == "polyline":
        fine, knot_index = _polyline(p)
    elif kind == "catmull-rom":
        fine, knot_index = _catmull_rom(p)
    elif kind == "bezier":
        if (p.shape[0] - 1) % 3:
            raise ValueError(f"a Bézier path needs 3m+1 points (P0 C1 C2 P1 ...), got "
                             f"{p.shape[0]}")
        fine, knot_index = _bezier(p)
    else:
        raise ValueError(f"unknown curve {kind!r}")
    step = np.sqrt((np.diff(fine, axis=0) ** 2).sum(axis=1))
    s_fine = np.concatenate([[0.0], np.cumsum(step)])
    length = float(s_fine[-1])
    if not length > 0:
        raise ValueError("the path has zero length (all points coincide)")
    count = max(2, int(np.ceil(length / max(float(spacing), 1e-9))) + 1)
    s = np.linspace(0.0, length, count)
    # Resample by arc length; duplicate fine samples (zero steps) are harmless to interp
    # only if s_fine increases strictly, so drop them.
    keep = np.concatenate([[True], step > 0])
    sf, ff = s_fine[keep], fine[keep]
    pts = np.stack([np.interp(s, sf, ff[:, 0]), np.interp(s, sf, ff[:, 1])], axis=1)
    return Curve(points=pts, s=s, knots=s_fine[knot_index])


def _polyline(p):
    t = np.linspace(0.0, 1.0, _FINE + 1)[:-1, None]
    parts = [p[i] + t * (p[i + 1] - p[i]) for i in range(p.shape[0] - 1)]
    fine = np.concatenate(parts + [p[-1:]])
    return fine, np.arange(p.shape[0]) * _FINE


def _catmull_rom(p):
    ext = np.concatenate([2 * p[:1] - p[1:2], p, 2 * p[-1:] - p[-2:-1]])
    parts = []
    for i in range(p.shape[0] - 1):
        parts.append(_centripetal_segment(ext[i], ext[i + 1], ext[i + 2], ext[i + 3]))
    fine = np.concatenate(parts + [p[-1:]])
    return fine, np.arange(p.shape[0]) * _FINE


def _centripetal_segment(p0, p1, p2, p3, alpha: float = 0.5):
    """Barry-Goldman evaluation of one centripetal Catmull-Rom segment p1 -> p2."""
    def knot(t, a, b):
        return t + max(float(np.linalg.norm(b - a)) ** alpha, 1e-9)

    t0 = 0.0
    t1 = knot(t0, p0, p1)
    t2 = knot(t1, p1, p2)
    t3 = knot(t2, p2, p3)
    t = np.linspace(t1, t2, _FINE + 1)[:-1, None]
    a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
    a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
    a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
    b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
    b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
    return (t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2


def _bezier(p):
    t = np.linspace(0.0, 1.0, _FINE + 1)[:-1, None]
    parts = []
    for i in range(0, p.shape[0] - 1, 3):
        a, b, c, d = p[i], p[i + 1], p[i + 2], p[i + 3]
        u = 1 - t
        parts.append(u ** 3 * a + 3 * u ** 2 * t * b + 3 * u * t ** 2 * c + t ** 3 * d)
    fine = np.concatenate(parts + [p[-1:]])
    return fine, np.arange((p.shape[0] - 1) // 3 + 1) * _FINE
