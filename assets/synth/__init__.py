"""Synthetic footage with known ground truth (``vsprite synth SCENE``).

Scenes are listed in :data:`SCENES` (see ``_scenes.py``). The fish tank:

>>> from vsprite.assets.synth import FishtankScene                    # doctest: +SKIP
>>> scene = FishtankScene(frames=300, seed=1, fish=2)         # doctest: +SKIP
>>> frame, truth = scene.render(0)   # (H, W, 3) uint8, masks and centroids

:func:`write_fishtank` writes a video plus ``NAME.truth.npz``
(:class:`FishtankTruth`, read back with :func:`load_truth`).

Importing this package is cheap; the numpy-based parts load on first use.
"""

from typing import TYPE_CHECKING

from vsprite.lazy import lazy_exports

from ._scenes import SCENES, Scene, scene_names

_LAZY = {
    "FishtankScene": "._fishtank",
    "Camera": "._fishtank",
    "simulate_paths": "._fishtank",
    "make_background": "._fishtank",
    "FrameTruth": "._fishtank",
    "FishtankTruth": "._truth",
    "load_truth": "._truth",
    "truth_path_for": "._truth",
    "write_fishtank": "._write",
    "FloorScene": "._floor",
    "FloorTruth": "._floor",
    "load_floor_truth": "._floor",
    "write_floor": "._floor",
}

if TYPE_CHECKING:  # what static tools and IDEs follow; at run time each name
    # loads on first use (tests/test_packaging.py keeps the two in step)
    from ._fishtank import Camera, FishtankScene, FrameTruth, make_background, simulate_paths
    from ._truth import FishtankTruth, load_truth, truth_path_for
    from ._write import write_fishtank
    from ._floor import FloorScene, FloorTruth, load_floor_truth, write_floor

__all__ = ["SCENES", "Scene", "scene_names", *sorted(_LAZY)]


__getattr__ = lazy_exports(__name__, _LAZY, globals())
