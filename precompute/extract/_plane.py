"""``--plane auto``: is the footage a floor seen at an angle, or a side view?

On a floor seen obliquely an upright creature's image size grows with the image
row of its lowest point (``size ~ v - v_horizon``, the pinhole law the ground
plane's depth cue reads); in a side view of a tank the two are unrelated. The
calibration blobs (their area and lowest row) decide, before any sprite is cut.
A third case is a floor seen from the side at the creatures' height (a person
walking across the picture): the lowest points all lie on one line in the lower
half of the picture. That is a floor too, seen by a level camera, so its horizon
is the image centre row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Size growth with the lowest row, as a fraction of the median size per 100
#: rows, above which the footage is a floor (vtest.avi: about 0.3).
GROWTH = 0.12
#: ... and the rank correlation of size with row that must come with it.
CORRELATION = 0.3
#: Lowest points whose interquartile range is below this share of the picture
#: height lie on one line (a floor seen from the side) ...
LINE_SPREAD = 0.04
#: ... if the creatures range across the picture meanwhile (interquartile range
#: of their centres above this share of its width): a creature resting in one
#: place also keeps its lowest row.
LINE_TRAVEL = 0.2
#: Calibration blobs below this count: too little evidence, a side view.
MIN_BLOBS = 8


@dataclass(frozen=True)
class PlaneChoice:
    """The plane ``--plane auto`` picked, and why (for the one line it prints)."""

    plane: str
    evidence: str
    level_horizon: bool = False  # a floor seen from the side: horizon = centre row

    def message(self) -> str:
        return f"--plane auto: {self.plane} ({self.evidence})"


def choose_plane(area: np.ndarray, bottom: np.ndarray, height: int, centre_x=None,
                 width: int | None = None) -> PlaneChoice:
    """Pick ``"ground"`` or ``"image"`` from calibration blobs' areas, lowest rows
    and (for the one-line case) horizontal centres in a ``width`` wide picture."""
    from scipy.stats import spearmanr, theilslopes

    area = np.asarray(area, np.float64)
    bottom = np.asarray(bottom, np.float64)
    if len(area) < MIN_BLOBS:
        return PlaneChoice("image", f"only {len(area)} calibration sprites; a side view "
                                    f"unless you say --plane ground")
    size = np.sqrt(np.maximum(area, 1.0))
    q1, q3 = np.percentile(bottom, [25, 75])
    travel = 0.0
    if centre_x is not None and width:
        x1, x3 = np.percentile(np.asarray(centre_x, np.float64), [25, 75])
        travel = (x3 - x1) / float(width)
    if q3 - q1 < LINE_SPREAD * height and np.median(bottom) > 0.5 * height \
            and travel > LINE_TRAVEL:
        return PlaneChoice("ground", f"the creatures' lowest points lie on one line, row "
                                     f"{np.median(bottom):.0f} of {height}: a floor seen "
                                     f"from the side", level_horizon=True)
    if np.ptp(bottom) < 4:
        return PlaneChoice("image", "the creatures' lowest points barely move")
    slope = theilslopes(size, bottom)[0]
    growth = 100.0 * slope / float(np.median(size))
    rho = float(spearmanr(size, bottom)[0])
    evidence = (f"size grows {growth:+.2f}x per 100 rows of the lowest point, rank "
                f"correlation {rho:+.2f}")
    if growth > GROWTH and rho > CORRELATION:
        return PlaneChoice("ground", evidence + ": a floor seen at an angle")
    return PlaneChoice("image", evidence + ": a side view")
