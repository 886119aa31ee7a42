"""Real footage: OpenCV's vtest.avi (pedestrians on a square, oblique view)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def pedestrians(opencv_sample):
    from vsprite.precompute.extract import extract_sprites

    return extract_sprites(opencv_sample("vtest.avi"), objects=8, plane="ground")


def _relative_slope(row, size):
    """Slope of size / mean(size) against image row, per 100 rows."""
    return 100 * np.polyfit(row, size / size.mean(), 1)[0]


def test_pedestrians_are_extracted_as_runs(pedestrians):
    s = pedestrians
    lengths = np.bincount(s.run)
    assert (lengths >= 20).sum() >= 20
    assert s.meta["frames_with_sprites"] >= 0.75 * s.meta["frames_read"]
    # People are taller than wide.
    height = s.bbox[:, 3] - s.bbox[:, 1]
    width = s.bbox[:, 2] - s.bbox[:, 0]
    assert np.median(height / width) > 1.5


def test_ground_plane_removes_the_height_trend(pedestrians):
    s = pedestrians
    row = s.bbox[:, 3].astype(float)
    raw = (s.bbox[:, 3] - s.bbox[:, 1]).astype(float)
    corrected = raw * s.scale
    raw_slope = _relative_slope(row, raw)
    assert raw_slope > 0.15  # nearer people (lower in the frame) look taller
    assert abs(_relative_slope(row, corrected)) <= 0.3 * raw_slope
    assert s.meta["plane"] == "ground"
    assert s.meta["horizon_row"] < row.min()


def test_ground_velocity_points_along_the_floor(pedestrians):
    s = pedestrians
    # A person walking down the frame comes towards the camera: forward speed < 0.
    for r in np.unique(s.run):
        sel = np.flatnonzero(s.run == r)
        if sel.size < 30:
            continue
        dv = s.centroid[sel[-1], 1] - s.centroid[sel[0], 1]
        if abs(dv) > 15:
            assert np.sign(np.median(s.velocity[sel, 1])) == -np.sign(dv)


def test_contact_sheet(pedestrians, tmp_path):
    from PIL import Image

    from vsprite.precompute.extract.report import write_sheet

    path = tmp_path / "vtest_sheet.png"
    write_sheet(pedestrians, path)
    with Image.open(path) as im:
        assert im.size[0] == 8 * 128


#: Share of opaque tile pixels that match the plate behind them, measured on the
#: code before issue 11 (commit 89ce2fb, same options): the grey pads of floor,
#: shadow and halo cut out with every pedestrian.
PLATE_SHARE_BEFORE = 0.0196


def _plate_share(s, tolerance=12):
    """Opaque tile pixels within ``tolerance`` (every channel) of the plate
    pixel behind them, mapped back through the centroid and the tile scale."""
    plate = s.background.astype(np.int16)
    H, W = plate.shape[:2]
    offsets = np.arange(s.tile_size) + 0.5 - s.tile_size / 2.0
    opaque = match = 0
    for i in range(len(s)):
        ys, xs = np.nonzero(s.tiles[i, ..., 3] == 255)
        if ys.size == 0:
            continue
        sx = np.rint(s.centroid[i, 0] + offsets[xs] / s.scale[i]).astype(int).clip(0, W - 1)
        sy = np.rint(s.centroid[i, 1] + offsets[ys] / s.scale[i]).astype(int).clip(0, H - 1)
        d = np.abs(s.tiles[i, ys, xs, :3].astype(np.int16) - plate[sy, sx]).max(axis=1)
        opaque += ys.size
        match += int((d <= tolerance).sum())
    return match / max(opaque, 1)


def test_tiles_carry_no_floor(pedestrians):
    share = _plate_share(pedestrians)
    assert share <= PLATE_SHARE_BEFORE / 3, share
    assert pedestrians.meta["shadows"] == "remove"
