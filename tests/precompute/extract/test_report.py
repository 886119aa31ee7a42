"""`vsprite inspect` for sprites files: summary numbers and the contact sheet."""

from __future__ import annotations

import numpy as np


def test_summary_numbers(fishtank_sprites):
    from vsprite.precompute.extract.report import summarise

    sprites = fishtank_sprites[0]
    s = summarise(sprites)
    assert s["kind"] == "sprites"
    assert s["sprites"] == len(sprites)
    assert s["runs"] == np.unique(sprites.run).size
    assert s["tile"] == 64
    assert s["frames_read"] == 600
    assert s["frames_with_sprites"] == np.unique(sprites.frame).size
    assert s["depth"]["median"] == 1.0


def test_contact_sheet_draws_arrows_along_velocity(fishtank_sprites):
    """The red arrow in each cell points the way the sprite moves."""
    from vsprite.precompute.extract.report import contact_sheet, sample_indices

    sprites = fishtank_sprites[0]
    sheet = np.asarray(contact_sheet(sprites, count=16, columns=4)).astype(int)
    cell = 128
    red = (sheet[..., 0] > 200) & (sheet[..., 1] < 80) & (sheet[..., 2] < 80)
    for n, i in enumerate(sample_indices(sprites, 16)):
        r, c = divmod(n, 4)
        box = red[r * (cell + 12):r * (cell + 12) + cell, c * cell:(c + 1) * cell]
        ys, xs = np.nonzero(box)
        vx, vy = sprites.velocity[i]
        if np.hypot(vx, vy) < 0.5 or xs.size < 10:
            continue
        dx, dy = xs.mean() - cell / 2, -(ys.mean() - cell / 2)
        assert dx * vx + dy * vy > 0
