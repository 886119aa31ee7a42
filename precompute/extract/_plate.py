"""A plate without the creature: ghosts and the masked median (second calibration pass).

A per-pixel median over the calibration frames contains the creature wherever
it rests for more than half of them (and a creature that never leaves is always
partly in it). Two things then go wrong: the resting creature matches the plate
and is cut away, and where it has left, the *ghost* (the background the plate
lacks) is cut out as if it were a creature.

The second pass:

1. **Ghosts.** Every calibration blob is tested for being a ghost: a real
   creature's outline lies on edges of the frame, a ghost's on edges of the
   plate (the creature baked into it) while the frame shows smooth background
   there. This is the edge-matching test for ghosts of background subtraction
   (Cucchiara, Grana, Piccardi & Prati, "Detecting moving objects, ghosts and
   shadows in video streams", IEEE TPAMI 25(10), 2003, tell ghosts from moving
   objects by their lack of apparent motion; the boundary gradient says the same
   from one frame).
2. **Masked median.** Each pixel's plate value is the median over the frames in
   which it is not covered by a (real) first-pass blob; in a ghost region, over
   the frames in which the ghost showed, because those are the frames in which
   the creature was elsewhere. The noise level is re-measured on the same frames.

Pixels that no frame shows uncovered keep the first plate and are counted: the
caller warns that the plate still contains the creature and names the fix
(``--background FRAME.png``, a frame of the empty scene).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

#: A blob is a ghost when the frame's gradient along its outline is below this
#: share of the plate's.
GHOST_RATIO = 0.8
#: Real blobs are grown by this many px before they are masked out of the
#: median (their soft edge and the shadow next to them).
COVER_MARGIN = 4
#: Ghost regions are grown by this many px (the creature's soft edge in the plate).
GHOST_MARGIN = 2
#: Fewer uncovered frames than this leave the noise level as it was.
MIN_UNCOVERED = 3
#: Pixels covered in fewer than this share of the calibration frames keep the
#: plain median: it is robust to a minority of outliers, and a passing
#: creature covers most pixels in only a frame or two (so the second pass
#: costs little where nothing rests).
MIN_COVERED_SHARE = 0.2


@dataclass
class PlateRepair:
    """What the second pass did (for the summary, the metadata and the warnings)."""

    ghost_blobs: int = 0        # calibration blobs judged to be ghosts
    repaired_px: int = 0        # plate pixels whose value changed by more than 4 levels
    unresolved_px: int = 0      # ghost pixels that no calibration frame shows uncovered


def _luma(rgb) -> np.ndarray:
    return rgb[..., 0] * 0.299 + rgb[..., 1] * 0.587 + rgb[..., 2] * 0.114


def is_ghost(frame: np.ndarray, plate: np.ndarray, gain: float, blob) -> bool:
    """Whether ``blob`` is the background the plate lacks rather than a creature."""
    m = blob.mask
    h, w = m.shape
    y0, x0 = blob.y0, blob.x0
    if m.sum() < 4:
        return False
    ring = ndimage.binary_dilation(m) & ~ndimage.binary_erosion(m)
    fr = _luma(frame[y0:y0 + h, x0:x0 + w].astype(np.float32))
    pl = _luma(plate[y0:y0 + h, x0:x0 + w]) * np.float32(gain)

    def grad(a):
        gy, gx = np.gradient(a)
        return np.hypot(gx, gy)[ring].sum()

    return bool(grad(fr) < GHOST_RATIO * grad(pl))


def _paste(target, blob, margin):
    m = blob.mask
    if margin:
        m = np.pad(m, margin)
        m = ndimage.binary_dilation(m, iterations=margin)
        y0, x0 = blob.y0 - margin, blob.x0 - margin
    else:
        y0, x0 = blob.y0, blob.x0
    H, W = target.shape
    ya, xa = max(0, y0), max(0, x0)
    yb, xb = min(H, y0 + m.shape[0]), min(W, x0 + m.shape[1])
    target[ya:yb, xa:xb] |= m[ya - y0:yb - y0, xa - x0:xb - x0]


def _masked_median(values: np.ndarray, valid: np.ndarray):
    """Lower median along axis 0 of ``values`` (S, n[, 3]) over ``valid`` (S, n)."""
    big = np.array(np.iinfo(np.int16).max, np.int16)
    v = values.astype(np.int16) if values.dtype != np.float32 else values
    if v.ndim == 3:
        v = np.where(valid[..., None], v, big if v.dtype == np.int16 else np.inf)
    else:
        v = np.where(valid, v, big if v.dtype == np.int16 else np.inf)
    v = np.sort(v, axis=0)
    count = valid.sum(axis=0)
    idx = np.maximum(count - 1, 0) // 2
    if v.ndim == 3:
        out = np.take_along_axis(v, idx[None, :, None].repeat(v.shape[2], 2), 0)[0]
    else:
        out = np.take_along_axis(v, idx[None], 0)[0]
    return out, count


def rebuild_plate(stack, plate, gains, found, noise_map):
    """Second pass: the masked median plate and its noise level (see the module docstring).

    Parameters
    ----------
    stack : (S, H, W, 3) uint8
        The calibration frames.
    plate : (H, W, 3) float32
        The first plate (updated in place).
    gains : (S,) float32
    found : list of lists of Blob
        The first-pass blobs per calibration frame, each with ``ghost`` set.
    noise_map : (H, W) float32
        The noise level (updated in place where the plate is rebuilt).

    Returns
    -------
    PlateRepair
    """
    S, H, W, _ = stack.shape
    covered = np.zeros((S, H, W), bool)
    ghost = np.zeros((S, H, W), bool)
    repair = PlateRepair()
    for k, blobs in enumerate(found):
        for b in blobs:
            if b.ghost:
                repair.ghost_blobs += 1
                _paste(ghost[k], b, GHOST_MARGIN)
            else:
                _paste(covered[k], b, COVER_MARGIN)
    in_ghost = ghost.any(axis=0)
    region = in_ghost | (covered.sum(axis=0, dtype=np.int16) >= max(1.0, MIN_COVERED_SHARE * S))
    if not region.any():
        return repair
    ys, xs = np.nonzero(region)
    valid = ~covered[:, ys, xs]
    g = in_ghost[ys, xs]
    # In a ghost region the background shows in the frames where the ghost did.
    valid[:, g] &= ghost[:, ys[g], xs[g]]
    values = stack[:, ys, xs, :]
    median, count = _masked_median(values, valid)
    ok = count > 0
    old = plate[ys, xs]
    new = np.where(ok[:, None], median.astype(np.float32), old)
    repair.repaired_px = int((np.abs(new - old).max(axis=1) > 4).sum())
    repair.unresolved_px = int((g & ~ok).sum())
    plate[ys, xs] = new
    # The noise level on the same frames: the median distance to the new plate.
    diff = values.astype(np.float32) - gains[:, None, None] * new[None]
    distance = np.sqrt((diff * diff).sum(axis=2))
    level, n = _masked_median(distance.astype(np.float32), valid)
    enough = n >= MIN_UNCOVERED
    noise_map[ys[enough], xs[enough]] = level[enough]
    return repair
