"""The settings of `vsprite build` (no heavy imports: the CLI reads the defaults)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from vsprite.errors import VspriteError
from vsprite.precompute.costs import CostWeights

#: Fewest sprites `vsprite build` accepts: below this no useful graph exists.
MIN_SPRITES = 16
#: Arrays deflated with ``compress=True`` (tiles are mostly transparent).
COMPRESSED_ARRAYS = ("tiles", "background")


@dataclass(frozen=True)
class BuildOptions:
    """Every setting of ``vsprite build`` (the CLI flags map one to one).

    Attributes
    ----------
    weights : CostWeights
        Image, alpha, velocity and area weights of the sprite distance.
    window : int
        Half-width ``m`` of the binomial dynamics window (1 = two-tap).
    top_k : int
        Candidate successors kept per sprite by the cost stage.
    local_window : int
        Candidates must be the best within +-local_window sprites of their run.
    keep_ratio : float
        Keep jump ``j`` if ``P[i->j] >= keep_ratio * P[original]``.
    sigma : float
        Temperature, in mean non-zero candidate costs.
    power : float
        ``p`` of ``C^p`` (>= 1).
    alpha : float
        Discount of the future cost.
    directions : int
        Number of compass directions.
    blend_frames : int
        Levels of blend-in tables.
    delta : float
        Direction cost per radian, in mean non-zero edge costs.
    still_speed : float
        Fraction of the median speed below which headings fade out.
    tolerance : float
        Bellman residual tolerance, in mean non-zero edge costs.
    seed : int
        Seed of the sampled rollouts reported in the statistics.
    compress : bool
        Deflate the tiles: about 8x smaller files, but loading takes about twice
        as long (0.55 s instead of 0.3 s for 10,000 64 px sprites), so tiles are
        stored by default.
    exact : bool
        Candidates from the all-pairs product (:func:`vsprite.precompute.costs.transition_topk`)
        instead of the default lower-bound pass with exact re-ranking
        (:func:`vsprite.precompute.costs.fast_transition_topk`, ~1/7 of the time at
        30,000 sprites, recall of the exact top-k >= 0.99).
    """

    weights: CostWeights = field(default_factory=CostWeights)
    window: int = 1
    top_k: int = 20
    local_window: int = 5
    keep_ratio: float = 0.75
    sigma: float = 2.5
    power: float = 1.0
    alpha: float = 0.99
    directions: int = 8
    blend_frames: int = 5
    delta: float = 2.0
    still_speed: float = 0.25
    tolerance: float = 1e-7
    seed: int = 0
    compress: bool = False
    exact: bool = False

    def check(self) -> None:
        """Raise :class:`VspriteError` naming the first invalid option."""
        problems = [
            (self.window >= 1, f"--window {self.window} must be >= 1"),
            (self.top_k >= 1, f"--top-k {self.top_k} must be >= 1"),
            (self.local_window >= 0, f"--local-window {self.local_window} must be >= 0"),
            (0.0 < self.keep_ratio <= 1.0, f"--keep-ratio {self.keep_ratio} must be in (0, 1]"),
            (self.sigma > 0, f"--sigma {self.sigma} must be > 0"),
            (self.power >= 1.0, f"--power {self.power} must be >= 1"),
            (0.0 < self.alpha < 1.0, f"--alpha {self.alpha} must be in (0, 1)"),
            (1 <= self.directions <= 64, f"--directions {self.directions} must be in 1..64"),
            (0 <= self.blend_frames <= 100,
             f"--blend-frames {self.blend_frames} must be in 0..100"),
            (self.delta >= 0, f"--delta {self.delta} must be >= 0"),
            (self.still_speed >= 0, f"--still-speed {self.still_speed} must be >= 0"),
            (self.tolerance > 0, f"--tolerance {self.tolerance} must be > 0"),
        ]
        for ok, message in problems:
            if not ok:
                raise VspriteError(message)

    def as_meta(self) -> dict:
        out = asdict(self)
        out["weights"] = asdict(self.weights)
        return out
