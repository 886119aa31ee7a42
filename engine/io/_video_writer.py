"""Write frames to mp4 (PyAV), animated GIF (Pillow) or a folder of PNGs.

The format follows the output path: ``.mp4 .mov .mkv .avi .webm`` encode video,
``.gif`` writes an animated GIF, and a path with no suffix (or ending in ``/``)
becomes a folder of numbered PNGs. All three are written atomically; a PNG
folder carries a marker (``vsprite.io._atomic.MARKER``) so that a later run may
replace it, while a folder of the user's is refused rather than deleted.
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
        self._encoder = None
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
        if self._encoder is None:
            self._encoder = _EncoderThread(self._tmp, self.path.suffix.lower(), self.fps,
                                           self._quality)
        # The caller may reuse its buffer as soon as write() returns.
        self._encoder.put(frame.copy())

    def _finish(self):
        if self.kind == "video" and self._encoder is not None:
            self._encoder.finish()
        elif self.kind == "gif" and self._gif_frames:
            first, rest = self._gif_frames[0], self._gif_frames[1:]
            duration = max(20, int(round(1000.0 / self.fps)))
            first.save(self._tmp, format="GIF", save_all=True, append_images=rest,
                       duration=duration, loop=0, disposal=1)
        if self.frames_written == 0:
            raise VspriteError(f"{self.path}: no frames to write")

    def _abort(self):
        if self._encoder is not None:
            with contextlib.suppress(Exception):
                self._encoder.finish(abort=True)


class _EncoderThread:
    """Encodes video frames with PyAV on a thread of its own.

    Two reasons: encoding overlaps with whatever produces the frames (a second
    core at work), and libx264's output is only reproducible this way. Driven
    from the main thread between other heavy work, x264 produced slightly
    different bitstreams from run to run for identical frames; on its own thread
    it is byte-identical.
    """

    def __init__(self, tmp: Path, suffix: str, fps: float, quality: int, depth: int = 8):
        import queue
        import threading

        self._queue: "queue.Queue" = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self._abort = False
        self._args = (tmp, suffix, fps, quality)
        self._thread = threading.Thread(target=self._run, name="vsprite-encoder", daemon=True)
        self._thread.start()

    def put(self, frame: np.ndarray) -> None:
        if self._error is not None:
            raise self._error
        self._queue.put(frame)

    def finish(self, abort: bool = False) -> None:
        self._abort = abort
        self._queue.put(None)
        self._thread.join()
        if self._error is not None and not abort:
            raise self._error

    def _run(self) -> None:
        import av

        tmp, suffix, fps, quality = self._args
        container = stream = None
        try:
            while True:
                frame = self._queue.get()
                if frame is None:
                    break
                if self._abort:  # keep draining so the producer's final put returns
                    continue
                h, w = frame.shape[:2]
                # yuv420p needs even sizes; pad by edge replication rather than crop.
                if h % 2 or w % 2:
                    frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
                if container is None:
                    fmt = {".mkv": "matroska", ".webm": "webm"}.get(suffix)
                    container = av.open(os.fspath(tmp), mode="w", format=fmt)
                    codec = {".webm": "libvpx-vp9", ".avi": "mpeg4"}.get(suffix, "libx264")
                    stream = container.add_stream(codec, rate=Fraction(fps).limit_denominator(1001))
                    stream.width, stream.height = frame.shape[1], frame.shape[0]
                    stream.pix_fmt = "yuv420p"
                    if codec == "libx264":
                        stream.options = {"crf": str(quality), "preset": "veryfast"}
                vf = av.VideoFrame.from_ndarray(frame, format="rgb24")
                for packet in stream.encode(vf):
                    container.mux(packet)
            if container is not None and not self._abort:
                for packet in stream.encode():
                    container.mux(packet)
        except BaseException as exc:  # handed to the producer thread
            self._error = exc
            while self._queue.get() is not None:  # unblock a waiting producer
                pass
        finally:
            if container is not None:
                with contextlib.suppress(Exception):
                    container.close()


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
