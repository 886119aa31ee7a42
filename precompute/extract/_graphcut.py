"""``--matte graphcut``: refine each blob's threshold mask with a min cut (PyMaxflow).

The seed method's optional step (SPEC section 2), without user strokes: the
strokes come from the threshold matte. Pixels deep inside the mask are tied to
the creature, pixels well outside it to the background, and the band between
is decided by the cut (Boykov & Jolly, "Interactive graph cuts for optimal
boundary & region segmentation", ICCV 2001):

* **data term.** Creature: ``-log`` of the colour histogram (16 levels a
  channel, smoothed) of the mask's interior. Background: the plate is known per
  pixel, so the cost is the squared colour distance to it in units of the
  threshold; a pixel that passes the cast-shadow test costs nothing as
  background.
* **smoothness.** A contrast-sensitive Potts term between 4-neighbours,
  ``LAMBDA * exp(-|I_p - I_q|^2 / (2 beta))`` with ``beta`` the crop's mean
  squared neighbour difference, so the cut follows the frame's edges.

The soft alpha, the cut-out and the measurements then come from the same
kernel as the threshold matte (:func:`~._segment._make_blob`).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from vsprite.errors import VspriteError

MATTES = ("threshold", "graphcut")
#: Weight of the smoothness term against the data term.
LAMBDA = 8.0
#: Interior (tied to the creature): the mask eroded by this many px; tied to
#: the background: beyond the mask grown by BAND px.
CORE = 2
BAND = 4
_BINS = 16
#: Cost of calling creature a pixel that the threshold test calls background.
OUTSIDE_COST = 3.0


def require_maxflow():
    """The ``maxflow`` module, or a one-line error naming the package."""
    try:
        import maxflow
    except ImportError:
        raise VspriteError("--matte graphcut needs PyMaxflow: pip install PyMaxflow") from None
    return maxflow


def _cut_mask(rgb, distance, background, mask, threshold):
    """The min-cut mask of one crop (bool, same shape as ``mask``)."""
    maxflow = require_maxflow()
    core = ndimage.binary_erosion(mask, iterations=CORE)
    if core.sum() < 8:
        return mask
    outside = ~ndimage.binary_dilation(mask, iterations=BAND)
    q = (rgb // (256 // _BINS)).astype(np.int64)
    code = (q[..., 0] * _BINS + q[..., 1]) * _BINS + q[..., 2]
    hist = np.bincount(code[core], minlength=_BINS ** 3).astype(np.float64)
    hist = ndimage.uniform_filter(hist.reshape((_BINS,) * 3), 3, mode="constant").ravel()
    p_fg = (hist + 1e-3) / (hist.sum() + 1e-3 * hist.size)
    cost_fg = -np.log(p_fg[code] * _BINS ** 3)            # 0 for an even spread
    cost_bg = 0.5 * (distance / max(threshold / 2.0, 1e-3)) ** 2
    # What the threshold test calls background (cast shadow, codec blocks cut
    # off by the hysteresis) costs nothing as background and something as creature.
    cost_bg[background] = 0.0
    cost_fg = cost_fg + np.where(background, OUTSIDE_COST, 0.0)
    cost_fg = np.clip(cost_fg, 0.0, 20.0)
    cost_bg = np.clip(cost_bg, 0.0, 20.0)
    big = 1e6
    cost_bg[core] = big      # tied to the creature
    cost_fg[outside] = big   # tied to the background
    f = rgb.astype(np.float64)
    dx = ((f[:, 1:] - f[:, :-1]) ** 2).sum(-1)
    dy = ((f[1:] - f[:-1]) ** 2).sum(-1)
    beta = max(float(np.concatenate([dx.ravel(), dy.ravel()]).mean()), 1e-3)
    g = maxflow.Graph[float]()
    nodes = g.add_grid_nodes(mask.shape)
    right = np.zeros(mask.shape)
    right[:, :-1] = LAMBDA * np.exp(-dx / (2 * beta))
    down = np.zeros(mask.shape)
    down[:-1] = LAMBDA * np.exp(-dy / (2 * beta))
    g.add_grid_edges(nodes, weights=right, structure=np.array([[0, 0, 0], [0, 0, 1], [0, 0, 0]]),
                     symmetric=True)
    g.add_grid_edges(nodes, weights=down, structure=np.array([[0, 0, 0], [0, 0, 0], [0, 1, 0]]),
                     symmetric=True)
    # Source = creature: the source capacity is paid when a pixel is cut to the
    # background, the sink capacity when it is kept as creature.
    g.add_grid_tedges(nodes, cost_bg, cost_fg)
    g.maxflow()
    cut = ~g.get_grid_segments(nodes)
    # One component: the largest piece overlapping the core.
    labels, n = ndimage.label(cut)
    if n > 1:
        sizes = np.bincount(labels[core], minlength=n + 1)
        sizes[0] = 0
        cut = labels == int(np.argmax(sizes))
    return ndimage.binary_fill_holes(cut)


def refine_blob(blob, frame, plate, gain, threshold, feather, shadow_params, cd2, window):
    """The blob with its mask refined by the min cut (a new Blob; the old one if empty)."""
    from ._segment import _feather_weights, _make_blob

    h, w = blob.mask.shape
    x0, y0 = blob.x0, blob.y0
    rgb = frame[y0:y0 + h, x0:x0 + w]
    diff = rgb.astype(np.float32) - np.float32(gain) * plate[y0:y0 + h, x0:x0 + w]
    distance = np.sqrt((diff * diff).sum(-1))
    # ``window`` is the threshold test's full-resolution mask (shadows and
    # hysteresis included).
    background = ~window(x0, y0, x0 + w, y0 + h)
    cut = _cut_mask(rgb, distance, background, blob.mask, threshold)
    if cut.sum() < 4:
        return blob
    comp = cut.astype(np.int32)
    rows = np.flatnonzero(cut.any(axis=1))
    cols = np.flatnonzero(cut.any(axis=0))
    box = np.array([rows[0], cols[0], rows[-1] + 1, cols[-1] + 1], np.int64)
    pad = int(np.ceil(3 * feather)) + 2
    refined = _make_blob(frame, plate, gain, threshold, x0, y0, comp, 1, box, pad,
                         _feather_weights(float(feather)), cd2, shadow_params)
    refined.ghost = blob.ghost
    return refined
