"""Whole-frame video textures: analyse a short clip into an endless one (SPEC sections 5-8).

>>> from vsprite.precompute.texture import TextureOptions, analyse, build_texture   # doctest: +SKIP
>>> analysis = analyse(frames, fps=15, mode="random")                       # doctest: +SKIP
>>> texture = build_texture(analysis)        # an vsprite.texture.VideoTexture
>>> texture.save("tree.vtx")                 # or play it: vsprite.texture.TexturePlayer

Analysis (:func:`analyse`, :class:`TextureAnalysis`) reuses the sprite pipeline's
distance (all pairs, and chosen pairs: :func:`vsprite.precompute.costs.pair_distances`,
re-exported here with :func:`successor_distances`), window, candidate, pruning,
component, dead-end and value-iteration code (:mod:`vsprite.precompute.costs`,
:mod:`vsprite.precompute.graph`). On top of it this package adds the video loop search
(:func:`primitive_loops`, :func:`compound_loop_table`, :func:`schedule_jumps`,
:func:`find_loop`) and the symmetry analysis (:func:`analyse_symmetry`,
:func:`mirrored_distances`). Playback itself is the engine's
(:class:`vsprite.texture.TexturePlayer`), so a rendered file shows exactly what
a game shows; :func:`output_sequence` and :func:`write_video` render it.

Choices where the method leaves one open:

- ``sigma`` is in units of the mean non-zero candidate cost ``C^p``. The pruning
  keeps jumps up to ``sigma ln(1/keep_ratio)``; with the thesis's keep ratio
  0.75 the default sigma = 4 keeps jumps up to about 1.15 units. On real footage
  such as a waving tree the best jumps cost 0.75 to 1.2 units, so a much smaller
  sigma would keep none (the synthetic pendulum tests use 1, which keeps only
  jumps at the noise level).
- Random play starts at the first frame of the closed component; all frames stay
  in the texture, and the component is made closed instead of cutting the clip.
- The video loop chosen is the compound loop with the least jump cost per frame
  among all lengths up to ``--max-length``.
- Hybrid playback is symmetric playback with the ordinary jumps of the graph
  added at the symmetry points, in the direction of play (backward jumps are the
  reversed in-edges).
- A cross-fade blends the frames the clip would have shown next into the ``K``
  frames after a jump (:mod:`vsprite.texture._compose`).
"""

from typing import TYPE_CHECKING

from vsprite.lazy import lazy_exports

_LAZY = {
    "._analysis": ("TextureAnalysis", "analyse", "chain_graph", "check_clip", "end_jump"),
    # Shared with the sprite pipeline; re-exported for the texture tools.
    "vsprite.precompute.costs": ("pair_distances", "successor_distances"),
    "._loops": ("PrimitiveLoops", "VideoLoop", "compound_loop_table", "find_loop",
                "loop_members", "loop_sequence", "primitive_loops", "schedule_jumps"),
    "._options": ("MODES", "TextureOptions"),
    "._symmetry": ("Symmetry", "analyse_symmetry", "mirrored_distances",
                   "reversal_probabilities", "symmetry_points", "symmetry_values",
                   "symmetry_weights"),
    "._synthesis": ("build_texture", "output_sequence", "play", "write_video"),
}

if TYPE_CHECKING:  # what static tools and IDEs follow; at run time each name
    # loads on first use (tests/test_packaging.py keeps the two in step)
    from ._analysis import TextureAnalysis, analyse, chain_graph, check_clip, end_jump
    from vsprite.precompute.costs import pair_distances, successor_distances
    from ._loops import (
        PrimitiveLoops, VideoLoop, compound_loop_table, find_loop, loop_members, loop_sequence,
        primitive_loops, schedule_jumps)
    from ._options import MODES, TextureOptions
    from ._symmetry import (
        Symmetry, analyse_symmetry, mirrored_distances, reversal_probabilities,
        symmetry_points, symmetry_values, symmetry_weights)
    from ._synthesis import build_texture, output_sequence, play, write_video
_WHERE = {name: module for module, names in _LAZY.items() for name in names}

__all__ = sorted(_WHERE)


# Importing the package stays cheap (``vsprite --help`` reads the option
# defaults from ``._options``); numba and the kernels load on first use.
__getattr__ = lazy_exports(__name__, _WHERE, globals())
