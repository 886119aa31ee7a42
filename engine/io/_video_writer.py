"""Write frames to mp4 (PyAV), animated GIF (Pillow) or a folder of PNGs.

The format follows the output path: ``.mp4 .mov .mkv .avi .webm`` encode video,
``.gif`` writes an animated GIF, and a path with no suffix (or ending in ``/``)
becomes a folder of numbered PNGs. All three are written atomically; a PNG
folder carries a marker (``vsprite.io._atomic.MARKER``) so that a later run may
replace it, while a folder of the user's is refused rather than deleted.

``-`` (:data:`STDOUT`) streams a fragmented MP4 to standard output instead, for a
player reading a pipe (``vsprite render -o - | ffplay -``); nothing is written to
disk. A failure of standard output (a full disk, a reader that went away) is
raised as an ``OSError`` whose ``filename`` is ``"<stdout>"``.
"""

from __future__ import annotations

import contextlib
import os
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import VspriteError
from ._atomic import atomic_output, check_output_path

VIDEO_SUFFIXES = {".mp4", ".mov", ".mkv", ".avi", ".webm"}
#: The output name that means standard output (``-o -``).
STDOUT = "-"
#: How errors of standard output name it (``sys.stdout.name``).
STDOUT_NAME = "<stdout>"
#: MP4 that a pipe can carry: the header first and no index at the end (fragments).
_STREAM_OPTIONS = {"movflags": "frag_keyframe+empty_moov+default_base_moof"}


def is_stdout(path) -> bool:
    """Whether an output path is ``-``, standard output."""
    try:
        return os.fspath(path) == STDOUT
    except TypeError:
        return False


def check_stdout_output(what: str = "the video", hint: str = " into a player (| ffplay -)"
                        ) -> None:
    """Refuse, in one line, to write binary ``what`` to a terminal or a closed stdout."""
    out = sys.stdout
    if out is None:
        raise VspriteError(f"-o -: standard output is closed; give a file name for {what}")
    try:
        terminal = out.isatty()
    except (AttributeError, ValueError, OSError):
        terminal = False
    if terminal:
        raise VspriteError(f"-o -: standard output is a terminal, and {what} is binary; "
                           f"pipe it{hint}, redirect it (> FILE), or give a file name")


def stdout_error(exc: OSError) -> OSError:
    """``exc`` (a failed write to standard output), naming standard output."""
    if isinstance(exc, OSError) and not exc.filename:
        with contextlib.suppress(AttributeError, TypeError):
            exc.filename = STDOUT_NAME
    return exc


def output_kind(path: str | os.PathLike) -> str:
    """Return ``"video"``, ``"gif"`` or ``"png"`` for an output path (``-``: video)."""
    text = os.fspath(path)
    if text == STDOUT:
        return "video"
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

            target = self._tmp / f"frame_{self.frames_written:05d}.png"
            try:
                Image.fromarray(frame).save(target)
            except OSError as exc:  # a full disk: Pillow's error names no file
                raise _naming(exc, target)
        self.frames_written += 1

    def _write_video(self, frame):
        if self._encoder is None:
            suffix = ".mp4" if self._tmp is None else self.path.suffix.lower()  # None: stdout
            self._encoder = _EncoderThread(self._tmp, suffix, self.fps, self._quality)
        # The caller may reuse its buffer as soon as write() returns.
        self._encoder.put(frame.copy())

    def _finish(self):
        if self.kind == "video" and self._encoder is not None:
            self._encoder.finish()
        elif self.kind == "gif" and self._gif_frames:
            first, rest = self._gif_frames[0], self._gif_frames[1:]
            duration = max(20, int(round(1000.0 / self.fps)))
            try:
                first.save(self._tmp, format="GIF", save_all=True, append_images=rest,
                           duration=duration, loop=0, disposal=1)
            except OSError as exc:
                raise _naming(exc, self._tmp)
        if self.frames_written == 0:
            raise VspriteError(f"{self.path}: no frames to write")

    def _abort(self):
        if self._encoder is not None:
            with contextlib.suppress(Exception):
                self._encoder.finish(abort=True)


def _naming(exc: OSError, path) -> OSError:
    """``exc`` with ``path`` as its file name, if the system gave none."""
    if not exc.filename:
        with contextlib.suppress(AttributeError, TypeError):
            exc.filename = os.fspath(path)
    return exc


class _EncoderThread:
    """Encodes video frames with PyAV on a thread of its own.

    Two reasons: encoding overlaps with whatever produces the frames (a second
    core at work), and libx264's output is only reproducible this way. Driven
    from the main thread between other heavy work, x264 produced slightly
    different bitstreams from run to run for identical frames; on its own thread
    it is byte-identical.

    Any error of the thread (a full disk while muxing or writing the trailer, a
    closed standard output) is handed to the producer: the next :meth:`put` or
    :meth:`finish` raises it, so it surfaces where the frames come from, never as
    a traceback of the thread. ``tmp`` None streams a fragmented MP4 to standard
    output.
    """

    def __init__(self, tmp: Path | None, suffix: str, fps: float, quality: int,
                 depth: int = 8):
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

    def _open(self, frame_shape):
        import av

        tmp, suffix, fps, quality = self._args
        if tmp is None:  # standard output: MP4 in fragments, which a pipe can carry
            container = av.open(sys.stdout.buffer, mode="w", format="mp4",
                                options=dict(_STREAM_OPTIONS))
        else:
            fmt = {".mkv": "matroska", ".webm": "webm"}.get(suffix)
            container = av.open(os.fspath(tmp), mode="w", format=fmt)
        try:
            codec = {".webm": "libvpx-vp9", ".avi": "mpeg4"}.get(suffix, "libx264")
            stream = container.add_stream(codec, rate=Fraction(fps).limit_denominator(1001))
            stream.width, stream.height = frame_shape[1], frame_shape[0]
            stream.pix_fmt = "yuv420p"
            if codec == "libx264":
                stream.options = {"crf": str(quality), "preset": "veryfast"}
        except BaseException:
            with contextlib.suppress(Exception):
                container.close()
            raise
        return container, stream

    def _run(self) -> None:
        streaming = self._args[0] is None
        container = stream = None
        ended = False  # the producer's final None was taken
        try:
            while True:
                frame = self._queue.get()
                if frame is None:
                    ended = True
                    break
                if self._abort:  # keep draining so the producer's final put returns
                    continue
                h, w = frame.shape[:2]
                # yuv420p needs even sizes; pad by edge replication rather than crop.
                if h % 2 or w % 2:
                    frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
                if container is None:
                    container, stream = self._open(frame.shape)
                import av

                vf = av.VideoFrame.from_ndarray(frame, format="rgb24")
                for packet in stream.encode(vf):
                    container.mux(packet)
            if container is not None and not self._abort:
                for packet in stream.encode():
                    container.mux(packet)
                # Closing writes the trailer (and, to a file, the rest of the buffer):
                # a full disk often shows only here, and must not pass for success.
                done, container = container, None
                done.close()
                if streaming:
                    sys.stdout.buffer.flush()
        except BaseException as exc:  # handed to the producer thread
            self._error = stdout_error(exc) if streaming else exc
            while not ended and self._queue.get() is not None:  # unblock the producer
                pass
        finally:
            if container is not None:  # after an error or an abort: the output is dropped
                with contextlib.suppress(Exception):
                    container.close()


@contextlib.contextmanager
def open_video_writer(path, fps: float, quality: int = 18):
    """Open an atomic frame writer for ``path``; the format follows the suffix.

    ``path`` ``"-"`` streams a fragmented MP4 to standard output (refused in one
    line when standard output is a terminal).

    Examples
    --------
    >>> with open_video_writer("out.mp4", fps=30) as writer:   # doctest: +SKIP
    ...     for frame in frames:
    ...         writer.write(frame)
    """
    kind = output_kind(path)
    if is_stdout(path):
        yield from _stdout_writer(fps, quality)
        return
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


def _stdout_writer(fps: float, quality: int):
    """The body of :func:`open_video_writer` for ``-``: a fragmented MP4 on stdout."""
    check_stdout_output()
    try:
        sys.stdout.flush()  # whatever text went before stays before the video
    except OSError as exc:
        raise stdout_error(exc)
    writer = VideoWriter(STDOUT, fps, "video", None, quality=quality)
    try:
        yield writer
    except BaseException:
        writer._abort()
        raise
    writer._finish()
