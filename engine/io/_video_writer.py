"""Write frames to mp4 (PyAV), animated GIF (Pillow) or a folder of PNGs.

The format follows the output path: ``.mp4 .mov .mkv .avi .webm`` encode video,
``.gif`` writes an animated GIF, and a path with no suffix (or ending in ``/``)
becomes a folder of numbered PNGs. All three are written atomically.
"""

from __future__ import annotations

import contextlib
import os
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import VspriteError
from ._atomic import atomic_output, check_output_path

VIDEO_SUFFIXES = {".mp4", ".mov", ".mkv", ".avi", ".webm"}


def output_kind(path: str | os.PathLike) -> str:
    """Return ``"video"``, ``"gif"`` or ``"png"`` for an output path."""
    text = os.fspath(path)
    suffix = Path(text).suffix.lower()
    if text.endswith(("/", os.sep)) or suffix == "":
        return "png"
    if suffix == ".gif":
        return "gif"
    if suffix in VIDEO_SUFFIXES:
        return "video"
    raise VspriteError(
        f"{text}: unknown output format {suffix!r}; use .mp4, .gif, or a folder name for PNGs"
    )


class VideoWriter:
    """Accepts ``(H, W, 3)`` uint8 RGB frames; see :func:`open_video_writer`."""

    def __init__(self, path, fps: float, kind: str, tmp: Path, quality: int = 18):
        self.path = Path(path)
        self.fps = float(fps)
        self.kind = kind
        self.frames_written = 0
        self._tmp = tmp
        self._quality = quality
        self._container = None
        self._stream = None
        self._gif_frames: list = []
        self._size = None

    def write(self, frame: np.ndarray) -> None:
        frame = np.ascontiguousarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"expected (H, W, 3) uint8 frames, got {frame.shape} {frame.dtype}")
        if self._size is None:
            self._size = frame.shape[:2]
        elif frame.shape[:2] != self._size:
            raise ValueError("all frames must have the same size")
        if self.kind == "video":
            self._write_video(frame)
        elif self.kind == "gif":
            from PIL import Image

            self._gif_frames.append(Image.fromarray(frame).quantize(colors=255, dither=0))
        else:
            from PIL import Image

            Image.fromarray(frame).save(self._tmp / f"frame_{self.frames_written:05d}.png")
        self.frames_written += 1

    def _write_video(self, frame):
        import av

        h, w = frame.shape[:2]
        # yuv420p needs even sizes; pad by edge replication rather than crop.
        if h % 2 or w % 2:
            frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        if self._container is None:
            fmt = {".mkv": "matroska", ".webm": "webm"}.get(self.path.suffix.lower())
            self._container = av.open(os.fspath(self._tmp), mode="w", format=fmt or None)
            rate = Fraction(self.fps).limit_denominator(1001)
            codec = "libvpx-vp9" if self.path.suffix.lower() == ".webm" else "libx264"
            if self.path.suffix.lower() == ".avi":
                codec = "mpeg4"
            self._stream = self._container.add_stream(codec, rate=rate)
            self._stream.width = frame.shape[1]
            self._stream.height = frame.shape[0]
            self._stream.pix_fmt = "yuv420p"
            if codec == "libx264":
                self._stream.options = {"crf": str(self._quality), "preset": "veryfast"}
        vf = av.VideoFrame.from_ndarray(frame, format="rgb24")
        for packet in self._stream.encode(vf):
            self._container.mux(packet)

    def _finish(self):
        if self.kind == "video" and self._container is not None:
            for packet in self._stream.encode():
                self._container.mux(packet)
            self._container.close()
        elif self.kind == "gif" and self._gif_frames:
            first, rest = self._gif_frames[0], self._gif_frames[1:]
            duration = max(20, int(round(1000.0 / self.fps)))
            first.save(self._tmp, format="GIF", save_all=True, append_images=rest,
                       duration=duration, loop=0, disposal=1)
        if self.frames_written == 0:
            raise VspriteError(f"{self.path}: no frames to write")

    def _abort(self):
        if self._container is not None:
            with contextlib.suppress(Exception):
                self._container.close()


@contextlib.contextmanager
def open_video_writer(path, fps: float, quality: int = 18):
    """Open an atomic frame writer for ``path``; the format follows the suffix.

    Examples
    --------
    >>> with open_video_writer("out.mp4", fps=30) as writer:   # doctest: +SKIP
    ...     for frame in frames:
    ...         writer.write(frame)
    """
    kind = output_kind(path)
    check_output_path(path, directory=(kind == "png"))
    target = os.fspath(path).rstrip("/" + os.sep) or os.fspath(path)
    with atomic_output(target, directory=(kind == "png")) as tmp:
        writer = VideoWriter(target, fps, kind, tmp, quality=quality)
        try:
            yield writer
        except BaseException:
            writer._abort()
            raise
        writer._finish()
