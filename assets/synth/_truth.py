"""Ground truth of synthetic footage: an ``.npz`` beside the video (no pickle).

For a video ``tank.mp4`` the truth is ``tank.truth.npz``. It holds, per frame and
per fish (arrays of shape ``(F, K, ...)``):

=================  ===========  ==========================================================
array              dtype        meaning
=================  ===========  ==========================================================
``centroid``       f8 (F,K,2)   centroid of the true visible mask, px (x right, y down;
                                pixel ``(0, 0)`` centred on ``(0, 0)``); NaN if hidden
``area``           f8 (F,K)     visible mask pixels (occlusion by nearer fish removed)
``depth``          f8 (F,K)     true depth ``Z`` of the body centre, metres
``position``       f8 (F,K,3)   world position of the body centre ``X`` right, ``Y`` up, ``Z``
``velocity_world`` f8 (F,K,3)   d(position)/dframe, metres per frame (central differences)
``velocity_image`` f8 (F,K,2)   d(projected body centre)/dframe, px per frame, x right, y down
``heading``        f8 (F,K)     direction of motion in the X-Y plane, radians (0 east, ccw)
``tail_phase``     f8 (F,K)     swim phase, radians
``facing``         i1 (F,K)     +1 head right, -1 mirrored
``touches_border`` ? (F,K)      the visible mask touches the image border
``mask_box``       i4 (F,K,4)   x0, y0, x1, y1 (exclusive) of the stored mask crop
``mask_offset``    i8 (F,K)     start of the crop's bits in ``mask_bits``
``mask_bits``      u1 (B,)      crops packed with ``numpy.packbits`` (row-major)
``length``         f8 (K,)      body length, metres
``meta``           str          JSON: scene, frames, fish, fps, seed, size, camera
=================  ===========  ==========================================================

The camera (``meta["camera"]``) is a pinhole with ``focal`` (px) and principal
point ``cx, cy``: ``u = cx + focal X / Z``, ``v = cy - focal Y / Z``.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

TRUTH_SUFFIX = ".truth.npz"


def truth_path_for(video_path) -> Path:
    """``tank.mp4`` -> ``tank.truth.npz`` (a folder ``tank/`` -> ``tank.truth.npz``)."""
    p = Path(os.fspath(video_path).rstrip("/" + os.sep))
    return p.with_name(p.stem + TRUTH_SUFFIX) if p.suffix else p.with_name(p.name + TRUTH_SUFFIX)


class FishtankTruth:
    """Per-frame, per-fish ground truth of a fish-tank clip.

    Build one with :meth:`from_scene` and :meth:`add` (what the generator does), or
    read one with :func:`load_truth`. Arrays are attributes (see the module docstring).
    """

    def __init__(self, meta: dict, arrays: dict):
        self.meta = dict(meta)
        for name, value in arrays.items():
            setattr(self, name, value)

    # -- building ---------------------------------------------------------------------
    @classmethod
    def from_scene(cls, scene) -> "FishtankTruth":
        cam, paths = scene.camera, scene.paths
        F, K = scene.frames, scene.fish
        pos = paths.position
        vel = np.gradient(pos, axis=0) if F > 1 else np.zeros_like(pos)
        uv = cam.project(pos)
        vel_img = np.gradient(uv, axis=0) if F > 1 else np.zeros_like(uv)
        meta = dict(scene="fishtank", frames=F, fish=K, fps=scene.fps, seed=scene.seed,
                    size=[scene.width, scene.height], noise=scene.noise,
                    camera=dict(focal=cam.focal, cx=cam.cx, cy=cam.cy))
        arrays = dict(
            centroid=np.full((F, K, 2), np.nan), area=np.zeros((F, K)),
            depth=pos[..., 2].copy(), position=pos.copy(), velocity_world=vel,
            velocity_image=vel_img, heading=paths.heading.copy(),
            tail_phase=paths.tail_phase.copy(), facing=paths.facing.astype(np.int8),
            touches_border=np.zeros((F, K), bool), mask_box=np.zeros((F, K, 4), np.int32),
            mask_offset=np.zeros((F, K), np.int64), length=paths.length.copy())
        truth = cls(meta, arrays)
        truth._bits = []
        truth._nbits = 0
        return truth

    def add(self, t: int, frame_truth) -> None:
        """Record the :class:`FrameTruth` of frame ``t`` (frames in any order)."""
        W, H = self.meta["size"]
        for k, entry in enumerate(frame_truth.masks):
            self.centroid[t, k] = frame_truth.centroid[k]
            self.area[t, k] = frame_truth.area[k]
            self.mask_offset[t, k] = self._nbits
            if entry is None:
                continue
            x0, y0, m = entry
            # Store the tight box of the mask.
            rows, cols = np.nonzero(m.any(axis=1))[0], np.nonzero(m.any(axis=0))[0]
            r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            m = m[r0:r1, c0:c1]
            box = (x0 + c0, y0 + r0, x0 + c1, y0 + r1)
            self.mask_box[t, k] = box
            self.touches_border[t, k] = box[0] == 0 or box[1] == 0 or box[2] == W or box[3] == H
            packed = np.packbits(m.ravel())
            self._bits.append(packed)
            self._nbits += packed.size

    def finish(self) -> "FishtankTruth":
        self.mask_bits = (np.concatenate(self._bits) if self._bits
                          else np.zeros(0, np.uint8))
        del self._bits, self._nbits
        return self

    # -- reading ----------------------------------------------------------------------
    @property
    def frames(self) -> int:
        return int(self.meta["frames"])

    @property
    def fish(self) -> int:
        return int(self.meta["fish"])

    @property
    def size(self) -> tuple[int, int]:
        w, h = self.meta["size"]
        return int(w), int(h)

    def mask_crop(self, t: int, k: int):
        """``(x0, y0, bool crop)`` of fish ``k``'s visible mask in frame ``t``, or None."""
        x0, y0, x1, y1 = (int(a) for a in self.mask_box[t, k])
        if x1 <= x0 or y1 <= y0:
            return None
        n = (x1 - x0) * (y1 - y0)
        off = int(self.mask_offset[t, k])
        bits = self.mask_bits[off:off + (n + 7) // 8]
        return x0, y0, np.unpackbits(bits, count=n).astype(bool).reshape(y1 - y0, x1 - x0)

    def mask(self, t: int, k: int) -> np.ndarray:
        """Full-frame ``(H, W)`` bool visible mask of fish ``k`` in frame ``t``."""
        W, H = self.size
        out = np.zeros((H, W), bool)
        crop = self.mask_crop(t, k)
        if crop is not None:
            x0, y0, m = crop
            out[y0:y0 + m.shape[0], x0:x0 + m.shape[1]] = m
        return out

    def world_to_relative(self):
        """The lead convention's relative quantities (reference depth = median depth).

        Returns ``(depth_rel, velocity_xy)``: ``depth / median(depth)`` and the world
        velocity in the X-Y plane (y up), both ``(F, K[, 2])``.
        """
        d = self.depth / np.nanmedian(self.depth)
        return d, self.velocity_world[..., :2]

    def save(self, path) -> Path:
        """Write atomically to ``path`` (compressed ``.npz``, no pickle)."""
        return write_truth_file(path, {name: getattr(self, name) for name in _ARRAYS},
                                self.meta)


_ARRAYS = ("centroid", "area", "depth", "position", "velocity_world", "velocity_image",
           "heading", "tail_phase", "facing", "touches_border", "mask_box", "mask_offset",
           "mask_bits", "length")


def load_truth(path) -> FishtankTruth:
    """Read a ``.truth.npz`` written by the generator."""
    meta, arrays = read_truth_file(path)
    return FishtankTruth(meta, {name: arrays[name] for name in _ARRAYS})


def write_truth_file(path, arrays: dict, meta: dict) -> Path:
    """Write ``arrays`` and ``meta`` atomically as a compressed ``.npz`` (no pickle).

    Fixed member timestamps: the same seed gives a byte-identical file.
    """
    from vsprite.io import atomic_output

    arrays = dict(arrays)
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_output(path) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for name in sorted(arrays):
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                with zf.open(info, "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.ascontiguousarray(arrays[name]),
                                              allow_pickle=False)
    return Path(path)


def read_truth_file(path) -> tuple[dict, dict]:
    """``(meta, arrays)`` of a file from :func:`write_truth_file`."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"].reshape(-1)[0]))
        arrays = {name: z[name] for name in z.files if name != "meta"}
    return meta, arrays
