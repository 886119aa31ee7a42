"""Path curves: sampled evenly by arc length, through their on-curve points."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.precompute.animate import make_curve


@pytest.mark.parametrize("kind, points, on_curve", [
    ("polyline", [[0, 0], [10, 0], [10, 5]], [0, 1, 2]),
    ("catmull-rom", [[0, 0], [4, 3], [8, -1], [12, 2]], [0, 1, 2, 3]),
    ("bezier", [[0, 0], [2, 6], [8, 6], [10, 0], [12, -6], [18, -6], [20, 0]], [0, 3, 6]),
])
def test_curve_passes_through_its_keyframes_evenly_sampled(kind, points, on_curve):
    curve = make_curve(points, kind, spacing=0.05)
    step = np.hypot(*np.diff(curve.points, axis=0).T)
    assert step.max() == pytest.approx(step.mean(), rel=0.05)  # even by arc length
    assert curve.length == pytest.approx(step.sum(), rel=1e-3)
    pts = np.asarray(points, dtype=float)
    np.testing.assert_allclose(curve.at(curve.knots), pts[on_curve], atol=0.05)
    assert np.all(np.diff(curve.knots) > 0)
    assert curve.distance(pts[on_curve]).max() < 0.05


def test_polyline_geometry_is_exact():
    curve = make_curve([[0, 0], [10, 0], [10, 5]], "polyline", spacing=0.5)
    assert curve.length == pytest.approx(15.0)
    np.testing.assert_allclose(curve.at([5.0, 12.5]), [[5, 0], [10, 2.5]], atol=1e-9)
    np.testing.assert_allclose(curve.tangent_angle([5.0, 12.5]), [0, np.pi / 2], atol=1e-9)
    assert curve.distance([[5, 3], [13, 2]]) == pytest.approx([3, 3])
    assert curve.nearest_s([[5, 3], [13, 2]]) == pytest.approx([5, 12])


def test_bad_curves():
    with pytest.raises(ValueError, match="at least 2 points"):
        make_curve([[0, 0]], "polyline")
    with pytest.raises(ValueError, match="3m\\+1"):
        make_curve([[0, 0], [1, 1], [2, 0]], "bezier")
    with pytest.raises(ValueError, match="zero length"):
        make_curve([[1, 1], [1, 1]], "polyline")
