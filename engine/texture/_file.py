"""Video texture files (``.vtx``): load, validate, save (kind ``texture``, FORMAT.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..bundle import TEXTURE_SCHEMA, read_container, validate, write_container
from ..bundle import Extent, GraphFile, MetaValue
from ..bundle.schema import TEXTURE_MODES

#: Arrays deflated on save: frames compress well, graphs are small anyway.
COMPRESSED_ARRAYS = ("frames",)


class VideoTexture(GraphFile):
    """A loaded, validated whole-frame video texture.

    Attributes
    ----------
    frames : ndarray, uint8, shape (N, H, W, 3)
    edge_offsets, edge_target, edge_cost : ndarray
        The transition graph in CSR form (``edge_cost`` is ``C[i->j]^p``).
    value : ndarray, float32, shape (N,)
        Future cost ``V[j]``; random play draws edge ``i->j`` with probability
        ``∝ exp(-(edge_cost + alpha value[j]) / sigma)``.
    symmetry : ndarray or None
        Largest reversal probability of each frame (symmetric and hybrid play).
    loop_frames : ndarray or None
        One cycle of the scheduled video loop.
    loop_cost : ndarray or None
        Cost of the step out of each loop frame (0 where it is the original successor).
    meta : dict
        ``fps``, ``alpha``, ``sigma``, ``mode`` and the rest (see FORMAT.md).
    path : Path or None

    Constructing one validates the arrays against ``TEXTURE_SCHEMA`` (unless
    ``validated``: :func:`load_texture` has just done it).
    """

    def __init__(self, meta: dict, arrays: dict, path: Path | None = None,
                 validated: bool = False):
        if not validated:
            validate(path or "<video texture>", dict(meta, kind="texture"), arrays,
                     TEXTURE_SCHEMA)
        self.meta = dict(meta)
        self.path = path
        self.frames = arrays["frames"]
        self.edge_offsets = arrays["edge_offsets"]
        self.edge_target = arrays["edge_target"]
        self.edge_cost = arrays["edge_cost"]
        self.value = arrays["value"]
        self.symmetry = arrays.get("symmetry")
        self.loop_frames = arrays.get("loop_frames")
        self.loop_cost = arrays.get("loop_cost")

    n_frames = Extent("frames", 0)

    @property
    def size(self) -> tuple[int, int]:
        """Frame ``(width, height)`` in pixels."""
        return int(self.frames.shape[2]), int(self.frames.shape[1])

    @property
    def mode(self) -> str:
        """Default playback mode: ``random``, ``loop``, ``symmetric`` or ``hybrid``."""
        return str(self.meta.get("mode", "random"))

    @property
    def modes(self) -> tuple[str, ...]:
        """The modes this file can play (random always; the others need their data)."""
        out = ["random"]
        if self.loop_frames is not None:
            out.append("loop")
        if self.symmetry is not None:
            out += ["symmetric", "hybrid"]
        return tuple(m for m in TEXTURE_MODES if m in out)

    start = MetaValue(int, "Frame where playback starts (inside the graph's closed component).",
                      default=0)
    crossfade = MetaValue(int, "Frames blended after a weak jump (0: hard cuts).", default=0)
    fade_cost = MetaValue(float, "Jumps costlier than this (edge-cost units) are cross-faded.",
                          default=0.0)
    reversal_increment = MetaValue(float, default=0.1)

    def arrays(self) -> dict:
        """All arrays by name (shared, not copied)."""
        out = {"frames": self.frames, "edge_offsets": self.edge_offsets,
               "edge_target": self.edge_target, "edge_cost": self.edge_cost,
               "value": self.value}
        if self.symmetry is not None:
            out["symmetry"] = self.symmetry
        if self.loop_frames is not None:
            out["loop_frames"] = self.loop_frames
            out["loop_cost"] = self.loop_cost
        return out

    def successors(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Out-edges of frame ``i`` as ``(targets, costs)``."""
        a, b = self.edge_offsets[i], self.edge_offsets[i + 1]
        return self.edge_target[a:b], self.edge_cost[a:b]

    def save(self, path) -> Path:
        """Write this texture to ``path`` (atomic, validated)."""
        return save_texture(path, self.meta, self.arrays())

    def __repr__(self):
        name = self.path.name if self.path else "<memory>"
        w, h = self.size
        return (f"<VideoTexture {name}: {self.n_frames} frames {w}x{h} @{self.fps:g} fps, "
                f"{self.n_edges} edges, mode {self.mode}>")


def texture_from_arrays(meta: dict, arrays: dict) -> VideoTexture:
    """An in-memory :class:`VideoTexture`; arrays are converted to the schema's dtypes."""
    converted = {}
    for name, value in arrays.items():
        spec = TEXTURE_SCHEMA.arrays.get(name)
        converted[name] = (np.ascontiguousarray(value, dtype=np.dtype(spec.dtype))
                           if spec is not None else value)
    return VideoTexture(meta, converted)


def load_texture(path) -> VideoTexture:
    """Load and validate a ``.vtx`` file.

    Raises
    ------
    vsprite.BundleError
        One line naming the file: missing, corrupt, another kind, or any array
        of the wrong dtype, shape or range.
    """
    path = Path(path)
    meta, arrays = read_container(path, TEXTURE_SCHEMA)
    return VideoTexture(meta, arrays, path, validated=True)


def save_texture(path, meta: dict, arrays: dict, compress=COMPRESSED_ARRAYS) -> Path:
    """Validate and write a video texture atomically (deterministic bytes)."""
    return write_container(path, "texture", meta, arrays, compress=compress,
                           schema=TEXTURE_SCHEMA)
