"""Frame timing: is a video's frame rate really constant, and if not, which frame
is shown at each tick of a constant rate.

Everything downstream (frame numbers, ``--start 12.5``, sprite velocities)
assumes frame ``i`` is shown at ``i / fps``. A variable-frame-rate video breaks
that, so it is resampled to a constant rate the way ``ffmpeg -vsync cfr`` does:
output frame ``k`` (time ``k / fps``) shows the last source frame whose time,
rounded to the output grid (halves up), is at most ``k`` - that is, the last
frame that starts before ``(k + 0.5) / fps``. Frames are repeated to fill long gaps and
dropped where several fall in one tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Rates a resampled clip snaps to when its typical frame rate is this close
#: (relative), so a phone's 29.7 fps clip becomes 30 rather than 29.7.
STANDARD_RATES = (10.0, 12.0, 15.0, 24000 / 1001, 24.0, 25.0, 30000 / 1001, 30.0, 48.0, 50.0,
                  60000 / 1001, 60.0, 90.0, 100.0, 120.0, 240.0)
SNAP_TOLERANCE = 0.02
#: How far (in frame periods) a frame may sit from the slot that numbering the
#: frames in order gives it, on the clip's own best-fit constant rate, before
#: the rate counts as variable. A single dropped frame moves frames by up to one
#: period; rounding pts to a 1/1000 time base by well under a quarter (at 120
#: fps); so 1.5 ignores both, and two frames lost in a row already exceed it.
DRIFT_TOLERANCE = 1.5
#: Regular stalls (every tenth frame held three times as long) do not drift:
#: the best-fit rate absorbs them. So a frame duration more than half the
#: typical one away from it is irregular, and the rate is variable when at
#: least IRREGULAR_MIN and IRREGULAR_SHARE of the durations are: a dropped
#: frame or two stay below, timestamp jitter (33 +- 10 ms) never counts.
IRREGULAR_DEVIATION = 0.5
IRREGULAR_MIN = 3
IRREGULAR_SHARE = 0.02


@dataclass(frozen=True)
class ConstantRate:
    """Source frame shown at each tick of a constant rate.

    Attributes
    ----------
    fps : float
        The constant rate.
    source_of : ndarray
        ``(n,)`` int64, non-decreasing: output frame ``k`` shows source frame
        ``source_of[k]`` (source frames in presentation order).
    repeated : int
        Output frames that show the same source frame as the one before.
    dropped : int
        Source frames no output frame shows.
    """

    fps: float
    source_of: np.ndarray
    repeated: int
    dropped: int

    @property
    def frame_count(self) -> int:
        return len(self.source_of)

    def outputs_of(self, source: int) -> range:
        """The output frames that show source frame ``source`` (empty if dropped)."""
        lo = int(np.searchsorted(self.source_of, source, side="left"))
        hi = int(np.searchsorted(self.source_of, source, side="right"))
        return range(lo, hi)


@dataclass(frozen=True)
class TimingVerdict:
    """What the timestamps of a video say about its frame rate."""

    variable: bool
    #: Shortest and longest frame duration, seconds.
    shortest: float
    longest: float
    #: The largest distance, in frame periods, between a frame's time and the
    #: slot of its number on the best-fit constant rate.
    drift: float
    #: Frame durations more than IRREGULAR_DEVIATION off the median one.
    irregular: int = 0


def _durations(times: np.ndarray) -> np.ndarray:
    return np.diff(times)


def resample(times, fps: float, last_duration: float | None = None) -> ConstantRate:
    """Lay frames shown at ``times`` (seconds, sorted) on a constant ``fps``.

    The clip lasts from its first frame to the end of its last, which lasts
    ``last_duration`` (default: the median frame duration).
    """
    times = np.asarray(times, np.float64)
    times = times - times[0]
    n_source = len(times)
    if last_duration is None:
        d = _durations(times)
        last_duration = float(np.median(d)) if len(d) else 1.0 / fps
    span = float(times[-1]) + last_duration
    n_out = max(1, int(round(span * fps)))
    # Each frame's tick: its time rounded to the grid, halves up (as FFmpeg's
    # fps filter rounds); the margin keeps a time exactly halfway (50 ms at 30
    # fps) from falling either way by float error.
    slots = np.floor(times * fps + 0.5 + 1e-6)
    source_of = np.clip(np.searchsorted(slots, np.arange(n_out), side="right") - 1,
                        0, n_source - 1)
    shown = len(np.unique(source_of))
    return ConstantRate(float(fps), source_of.astype(np.int64), repeated=n_out - shown,
                        dropped=n_source - shown)


def judge(times) -> TimingVerdict:
    """Is the frame rate behind these presentation times (seconds) variable?

    A reader that numbers frames in order puts frame ``i`` at ``i / fps``. Fit
    that line (least squares) and measure how far the frames sit from it: more
    than :data:`DRIFT_TOLERANCE` periods somewhere, and the numbering misplaces
    frames in time - the rate varies. Regular stalls do not drift, so a share
    of irregular durations (:data:`IRREGULAR_SHARE`) counts too. The plain
    spread of durations is not the test: timestamp jitter of a few ms (webcams)
    spreads them widely but moves no frame off its slot.
    """
    times = np.sort(np.asarray(times, np.float64))
    if len(times) < 3 or not times[-1] > times[0]:
        return TimingVerdict(False, 0.0, 0.0, 0.0, 0)
    d = _durations(times)
    slope, offset = np.polyfit(np.arange(len(times), dtype=np.float64), times, 1)
    drift = float(np.abs(times - (offset + slope * np.arange(len(times)))).max() / slope)
    typical = float(np.median(d))
    irregular = int(np.count_nonzero(np.abs(d - typical) > IRREGULAR_DEVIATION * typical))
    variable = drift > DRIFT_TOLERANCE or (irregular >= IRREGULAR_MIN
                                           and irregular > IRREGULAR_SHARE * len(d))
    return TimingVerdict(variable, float(d.min()), float(d.max()), drift, irregular)


def constant_rate_for(times) -> float:
    """The rate to resample a variable-rate clip to: that of its typical (median)
    frame, snapped to a standard rate when within :data:`SNAP_TOLERANCE`.

    The median, not the mean: a screen recording that pauses for seconds keeps
    its 30 fps motion (pauses become repeats) instead of dropping to the mean.
    """
    d = _durations(np.sort(np.asarray(times, np.float64)))
    d = d[d > 0]
    rate = 1.0 / float(np.median(d))
    nearest = min(STANDARD_RATES, key=lambda r: abs(r - rate) / r)
    if abs(nearest - rate) / nearest <= SNAP_TOLERANCE:
        return float(nearest)
    return float(f"{rate:.3g}")


def _ms(seconds: float) -> str:
    return f"{seconds * 1000:.3g}"


def resampled_note(path, verdict: TimingVerdict, plan: ConstantRate) -> str:
    return (f"{path}: variable frame rate (frame durations {_ms(verdict.shortest)}-"
            f"{_ms(verdict.longest)} ms); resampled to a constant {plan.fps:g} fps, "
            f"{plan.repeated} frames repeated and {plan.dropped} dropped")
