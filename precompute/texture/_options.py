"""Every setting of ``vsprite texture`` (the command-line flags map one to one)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from vsprite.errors import VspriteError

MODES = ("random", "loop", "symmetric", "hybrid")


@dataclass(frozen=True)
class TextureOptions:
    """Analysis and playback settings of a whole-frame video texture.

    Attributes
    ----------
    window : int
        Half-width ``m`` of the binomial dynamics window: ``C[i->j] = sum_k w_k
        D[i+1+k, j+k]`` over ``k = -m .. m-1`` (1: the two-tap ``D[i, j-1]/2 +
        D[i+1, j]/2``; larger preserves the dynamics better and finds fewer jumps).
    top_k : int
        Candidate successors kept per frame before pruning.
    local_window : int
        A jump must be the best within ``+-local_window`` frames of its target.
    keep_ratio : float
        Keep jump ``j`` of frame ``i`` if ``P[i->j] >= keep_ratio * P[original]``
        (the relative pruning threshold; 0.75 in the thesis).
    sigma : float
        Temperature of ``exp(-F / sigma)``, in units of the mean non-zero
        candidate cost (``C^p``).
    power : float
        ``p``: edge costs are ``C^p`` (larger penalises one bad jump more).
    alpha : float
        Discount of the future cost ``F = C^p + alpha min_k F[j->k]``.
    future_cost : bool
        Draw jumps by ``F`` (True) or by ``C^p`` alone (False: dead ends are not
        anticipated).
    restrict_scc : bool
        Keep random play inside the largest strongly connected component.
    symmetry_filter : int
        ``n``: mirrored pairs ``D[i-r, i+r]``, ``r = 1 .. n``, in the symmetry value.
    symmetry_threshold : float
        Keep symmetry points whose value in [0, 1] is at least this.
    symmetry_window : int
        ... and that are the largest within ``+-symmetry_window`` frames.
    reversal_increment : float
        How much a visit lowers (reversed) or raises (passed) a point's reversal
        probability.
    crossfade : int
        Frames blended after a weak jump (0: hard cuts).
    fade_above : float
        A jump is weak, and is cross-faded, when its cost exceeds ``fade_above``
        times sigma (0: every jump).
    max_length : int
        Longest video loop, frames.
    loop_candidates : int
        Primitive loops (backward jumps, the cheapest first) the loop search uses.
    seed : int
        Seed of random, symmetric and hybrid playback.
    """

    window: int = 2
    top_k: int = 20
    local_window: int = 5
    keep_ratio: float = 0.75
    sigma: float = 4.0
    power: float = 1.0
    alpha: float = 0.99
    future_cost: bool = True
    restrict_scc: bool = True
    symmetry_filter: int = 5
    symmetry_threshold: float = 0.3
    symmetry_window: int = 5
    reversal_increment: float = 0.1
    crossfade: int = 0
    fade_above: float = 0.0
    max_length: int = 300
    loop_candidates: int = 300
    seed: int = 0

    def check(self) -> None:
        """Raise :class:`VspriteError` naming the first invalid option."""
        problems = [
            (1 <= self.window <= 16, f"--window {self.window} must be in 1..16"),
            (self.top_k >= 1, f"--top-k {self.top_k} must be >= 1"),
            (self.local_window >= 0, f"--local-window {self.local_window} must be >= 0"),
            (0.0 < self.keep_ratio <= 1.0, f"--keep-ratio {self.keep_ratio} must be in (0, 1]"),
            (self.sigma > 0, f"--sigma {self.sigma} must be > 0"),
            (self.power >= 1.0, f"--power {self.power} must be >= 1"),
            (0.0 < self.alpha < 1.0, f"--alpha {self.alpha} must be in (0, 1)"),
            (1 <= self.symmetry_filter <= 64,
             f"--symmetry-filter {self.symmetry_filter} must be in 1..64"),
            (0.0 <= self.symmetry_threshold <= 1.0,
             f"--symmetry-threshold {self.symmetry_threshold} must be in [0, 1]"),
            (self.symmetry_window >= 0,
             f"--symmetry-window {self.symmetry_window} must be >= 0"),
            (0.0 <= self.reversal_increment <= 1.0,
             f"--reversal-increment {self.reversal_increment} must be in [0, 1]"),
            (0 <= self.crossfade <= 100, f"--crossfade {self.crossfade} must be in 0..100"),
            (self.fade_above >= 0, f"--fade-above {self.fade_above} must be >= 0"),
            (2 <= self.max_length <= 5000,
             f"--max-length {self.max_length} must be in 2..5000"),
            (self.loop_candidates >= 1,
             f"--loop-candidates {self.loop_candidates} must be >= 1"),
        ]
        for ok, message in problems:
            if not ok:
                raise VspriteError(message)

    def min_frames(self, mode: str = "random") -> int:
        """Fewest frames a clip needs for these settings in ``mode``."""
        need = max(10, 2 * self.window + 2)
        if mode in ("symmetric", "hybrid"):
            need = max(need, 2 * self.symmetry_filter + 3)
        return need

    def as_meta(self) -> dict:
        return asdict(self)
