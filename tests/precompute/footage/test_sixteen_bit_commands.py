"""16-bit grey footage through the commands: `extract` finds the creature over the
right plate and `texture` finds the loop, exactly as from the same frames in 8 bits.

Each 16-bit frame is the 8-bit frame in the high byte with noise in the low byte,
so the high-byte rule gives back the 8-bit frames exactly. These folders used to
read as solid white (`extract` found nothing; `texture` wrote a 2-frame loop of
cost 0).
"""

from __future__ import annotations

import numpy as np
from PIL import Image

from vsprite.precompute.cli import main


def _write_pair(root, frames8, seed):
    """The frames as an 8-bit and as a 16-bit grey PNG folder, both named ``clip``."""
    rng = np.random.default_rng(seed)
    for kind in ("8", "16"):
        (root / kind / "clip").mkdir(parents=True)
    for t, grey in enumerate(frames8):
        Image.fromarray(grey).save(root / "8" / "clip" / f"{t:03d}.png")
        low = rng.integers(0, 256, grey.shape).astype(np.uint16)
        wide = Image.fromarray(grey.astype(np.uint16) * 256 + low)
        assert wide.mode.startswith("I;16")
        wide.save(root / "16" / "clip" / f"{t:03d}.png")
    with Image.open(root / "16" / "clip" / "000.png") as im:
        assert im.mode.startswith("I;16")  # really a 16-bit grey PNG on disk


def test_extract_reads_the_plate_of_16_bit_grey_frames(tmp_path, capsys):
    from vsprite.precompute.extract import load_sprites

    w, h = 160, 120
    yy, xx = np.mgrid[0:h, 0:w]
    plate = np.clip(110 + 50 * np.sin(xx / 7.0) * np.cos(yy / 9.0) + 0.3 * (xx - w / 2), 0, 255)
    rng = np.random.default_rng(1)
    frames = []
    for t in range(40):  # a dark disc crossing the plate
        image = plate.copy()
        image[np.hypot(xx - 25 - 2.8 * t, yy - 60 - 12 * np.sin(t / 6)) <= 11] = 25
        frames.append(np.clip(np.round(image + rng.normal(0, 2, image.shape)), 0, 255)
                      .astype(np.uint8))
    _write_pair(tmp_path, frames, seed=2)
    sprites = {}
    for kind in ("8", "16"):
        out = tmp_path / f"{kind}.sprites"
        assert main(["extract", str(tmp_path / kind / "clip"), "-o", str(out)]) == 0, \
            capsys.readouterr().err
        sprites[kind] = load_sprites(out)
    wide, narrow = sprites["16"], sprites["8"]
    truth = np.repeat(np.round(plate).astype(np.uint8)[..., None], 3, axis=2)
    assert np.abs(wide.background.astype(int) - truth).mean() < 1.0
    np.testing.assert_array_equal(wide.background, narrow.background)
    assert len(wide) == len(narrow) >= 30
    np.testing.assert_array_equal(wide.centroid, narrow.centroid)


def test_texture_of_16_bit_grey_frames_is_the_8_bit_texture(tmp_path, capsys, monkeypatch):
    from vsprite.assets.synth._periodic import periodic_clip

    clip = periodic_clip(frames=64, size=(48, 36), period=16)
    grey = np.round(clip.frames.astype(np.float64).mean(-1)).astype(np.uint8)
    _write_pair(tmp_path, grey, seed=3)
    outputs = {}
    for kind in ("8", "16"):
        monkeypatch.chdir(tmp_path / kind)  # the same relative input name for both
        code = main(["texture", "clip", "-o", "out.vtx", "--mode", "loop", "--max-length", "40"])
        out, err = capsys.readouterr()
        assert code == 0, err
        outputs[kind] = (out.strip(), (tmp_path / kind / "out.vtx").read_bytes())
    assert "loop of 32 frames" in outputs["16"][0], outputs["16"][0]
    assert outputs["16"] == outputs["8"]
