"""Open footage: any video FFmpeg reads (PyAV), an animated GIF, or a folder of images.

Every source streams: frames are decoded one at a time, so memory does not grow
with the length of the clip. Every pixel format becomes 8-bit RGB by its true
range, or is refused in one line, and every frame fits a pixel budget checked
before decoding (``_pixels``). Frames are numbered from 0 in presentation order;
``start``/``end`` (end exclusive) select a range, and the numbers a source yields
stay those of the whole clip. A variable-frame-rate video is numbered by the
ticks of a constant rate (``_timing``), and a file cut short yields its complete
frames; both are said in a note on stderr when the footage is opened.
"""

from __future__ import annotations

import os
import queue
import re
import threading
from pathlib import Path

import numpy as np

from vsprite.errors import VspriteError

from ._pixels import check_frame_size, image_rgb, open_image, over_budget, quiet_pillow
from ._pixels import video_rgb
from ._scan import mp4_index_missing, scan_video
from ._timing import constant_rate_for, judge, resample, resampled_note

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".pgm"}
DEFAULT_FPS = 30.0
#: FFmpeg threads beyond one per core when decoding every frame (see _use_threads).
_PASS_EXTRA_THREADS = 1


class Footage:
    """An opened clip.

    Attributes
    ----------
    path : Path
        The file or folder.
    fps : float
        Frame rate (frames per second).
    size : (int, int)
        Frame width and height in pixels.
    start : int
        First frame of the selected range.
    end : int or None
        One past the last frame of the range, if given.
    frame_count : int or None
        Number of frames in the range: exact for image folders and GIFs, the
        container's estimate for videos (exact for a file cut short and for a
        resampled variable-rate video), None when unknown.

    Iterating yields ``(index, frame)`` with ``frame`` an ``(H, W, 3)`` uint8 RGB
    array that the caller may keep. Each iteration decodes the clip afresh.
    """

    kind = "footage"
    #: One-line notes about the input (a file cut short, a variable frame rate),
    #: shown on stderr once when the footage is opened.
    notes: tuple = ()

    def __init__(self, path: Path, fps: float, size: tuple[int, int], total: int | None,
                 start: int, end: int | None):
        self.path = path
        self.fps = float(fps)
        self.size = (int(size[0]), int(size[1]))
        self.start = int(start)
        self.end = None if end is None else int(end)
        self._total = total
        stop = total if end is None else (end if total is None else min(end, total))
        self.frame_count = None if stop is None else max(0, stop - self.start)

    @property
    def width(self) -> int:
        return self.size[0]

    @property
    def height(self) -> int:
        return self.size[1]

    def _in_range(self, index: int) -> bool:
        return index >= self.start and (self.end is None or index < self.end)

    def frames(self, select=None, prefetch: int = 0):
        """Yield ``(index, frame)`` for the frames of the range.

        Parameters
        ----------
        select : callable, optional
            ``select(index) -> bool``; frames it rejects are decoded (videos
            cannot skip) but not converted to RGB, which is much cheaper.
        prefetch : int
            Decode this many frames ahead in a background thread (0: no thread).
        """
        if prefetch > 0:
            # FFmpeg's frame threads decode several frames at once, so decoding
            # also uses the time the caller's core is idle.
            return _prefetched(self._frames(select), prefetch)
        return self._frames(select)

    def __iter__(self):
        return self.frames()

    def sample(self, count: int):
        """Up to ``count`` frames spread evenly over the range, cheaply.

        Returns ``(indices, frames)``: an ``(n,)`` int64 array and an ``(n, H, W,
        3)`` uint8 array, filled as the frames decode (no list of frames held on
        the side). Videos decode only keyframes when there are enough of them,
        and otherwise skip the frames nothing else refers to (B-frames), taking
        the decoded frame nearest each target; so the indices are close to, not
        exactly, an even spread.
        """
        total = self.frame_count
        if total is None:  # unknown length: count first (decoding only)
            total = sum(1 for _ in self.frames(select=lambda i: False)) or 1
        n = max(1, min(count, total))
        picks = set((np.round(np.linspace(0, total - 1, n)).astype(np.int64)
                     + self.start).tolist())
        stack = np.empty((len(picks), self.height, self.width, 3), np.uint8)
        indices = []
        for index, rgb in self.frames(select=picks.__contains__):
            stack[len(indices)] = rgb
            indices.append(index)
        return np.array(indices, np.int64), stack[:len(indices)]

    def _frames(self, select, threads="AUTO"):  # pragma: no cover - abstract
        raise NotImplementedError

    def _check_frame(self, index, size, name=None):
        w, h = size
        if (w, h) != self.size:
            where = name or f"frame {index}"
            raise VspriteError(f"{self.path}: {where} is {w}x{h}, but the clip is "
                               f"{self.size[0]}x{self.size[1]}")

    def __repr__(self):
        return (f"<{type(self).__name__} {self.path} {self.size[0]}x{self.size[1]} "
                f"@{self.fps:g} fps, frames={self.frame_count}>")


class _VideoFootage(Footage):
    kind = "video"

    def __init__(self, path, start, end, fps):
        import av

        try:
            container = av.open(os.fspath(path))
        except av.error.EOFError:
            raise VspriteError(f"{path}: video has no frames (the file ends before the "
                               f"first one)") from None
        except av.error.FFmpegError as exc:
            if mp4_index_missing(path):
                raise VspriteError(f"{path}: the file ends early: its index (the MP4 'moov' "
                                   f"box, written after the frames) is missing, so no frame "
                                   f"can be read (a copy cut short, or a recording never "
                                   f"finished?)") from None
            raise VspriteError(f"{path}: not a video file (FFmpeg cannot read it: "
                               f"{_ffmpeg_reason(exc)})") from None
        try:
            if not container.streams.video:
                raise VspriteError(f"{path}: not a video file (no video stream)")
            stream = container.streams.video[0]
            rate = stream.average_rate or stream.guessed_rate or stream.base_rate
            video_fps = float(rate) if rate else DEFAULT_FPS
            total = int(stream.frames) if stream.frames else None
            if total is None and stream.duration and stream.time_base:
                total = int(round(float(stream.duration * stream.time_base) * video_fps)) or None
            if total is None and container.duration:
                total = int(round(container.duration / 1e6 * video_fps)) or None
            size = (stream.codec_context.width, stream.codec_context.height)
        finally:
            container.close()
        if size[0] <= 0 or size[1] <= 0:
            raise VspriteError(f"{path}: not a video file (video stream has no picture size)")
        check_frame_size(path, *size)
        self.notes = []
        scan = scan_video(path)
        # Cut short: the reader yields the complete frames and says so; the
        # declared count would promise frames that are not there.
        self._cut_short = scan.cut_short
        if scan.cut_short:
            if scan.readable < 2:  # one frame is a picture, not footage
                raise VspriteError(f"{path}: the file ends early: {scan.readable} of "
                                   f"{scan.declared} declared frames can be read, too few to "
                                   f"use (a copy cut short?)")
            total = scan.readable
            self.notes.append(f"{path}: the file ends early: {scan.readable} of "
                              f"{scan.declared} declared frames read; the rest is missing "
                              f"(a copy cut short?)")
        # Variable rate: frame numbers become ticks of a constant rate (_timing).
        self._resampling = None
        if scan.times is not None and len(scan.times) == scan.readable:
            verdict = judge(scan.times)
            if verdict.variable:
                plan = resample(scan.times, constant_rate_for(scan.times))
                self._resampling = plan
                self._times = scan.times
                video_fps, total = plan.fps, plan.frame_count
                self.notes.append(resampled_note(path, verdict, plan))
        self._damage_told = False
        self._video_fps = video_fps
        super().__init__(Path(path), fps or video_fps, size, total, start, end)

    def _in_range(self, index: int) -> bool:
        # Past the last complete frame of a file cut short there is no frame.
        return super()._in_range(index) and not (self._cut_short and index >= self._total)

    def _told_damage(self, index: int, exc) -> None:
        """Say once that decoding stopped early: never silently fewer frames."""
        if not self._damage_told:
            self._damage_told = True
            from vsprite.io import note

            note(f"{self.path}: the video is damaged after frame {index}; reading stopped "
                 f"there ({_ffmpeg_reason(exc)})")

    def _index_of(self, stream, pts) -> int:
        t0 = stream.start_time or 0
        return int(round(float((pts - t0) * stream.time_base) * self._video_fps))

    def sample(self, count: int):
        import av

        if self._resampling is not None:
            # Keyframes are source frames; the even spread is over output ticks.
            return super().sample(count)
        container = av.open(os.fspath(self.path))
        try:
            stream = container.streams.video[0]
            keys = sorted(self._index_of(stream, p.pts) for p in container.demux(stream)
                          if p.is_keyframe and p.pts is not None)
        except av.error.FFmpegError:
            keys = []
        finally:
            container.close()
        keys = [k for k in keys if self._in_range(k)]
        total = self.frame_count or (max(keys) + 1 - self.start if keys else None)
        if total is None:
            return super().sample(count)
        n = max(1, min(count, total))
        if len(keys) >= min(n, 20):
            mode = "NONKEY"
            chosen = [keys[i] for i in np.unique(np.round(
                np.linspace(0, len(keys) - 1, min(n, len(keys)))).astype(np.int64))]
        else:
            mode = "NONREF"
            chosen = (np.round(np.linspace(0, total - 1, n)).astype(np.int64)
                      + self.start).tolist()
        # Each decoded frame passes every target up to its index, so there are
        # at most len(chosen) of them.
        stack = np.empty((len(chosen), self.height, self.width, 3), np.uint8)
        indices = []
        container = av.open(os.fspath(self.path))
        try:
            stream = container.streams.video[0]
            _use_threads(stream, "AUTO", extra=0)
            stream.codec_context.skip_frame = mode
            target = 0
            for frame in _decoded(container, stream):
                if frame.pts is None:
                    continue
                index = self._index_of(stream, frame.pts)
                if not self._in_range(index) or index < chosen[target]:
                    continue
                stack[len(indices)] = self._rgb(frame)
                indices.append(index)
                while target < len(chosen) and chosen[target] <= index:
                    target += 1
                if target >= len(chosen):
                    break
        except av.error.FFmpegError:
            pass
        finally:
            container.close()
        if not indices:
            return super().sample(count)
        return np.array(indices, np.int64), stack[:len(indices)]

    def _rgb(self, frame) -> np.ndarray:
        """A decoded frame as ``(H, W, 3)`` uint8 RGB at the clip's size."""
        if (frame.width, frame.height) != self.size:
            # Mid-stream size change: scale to the first size (in the frame's own
            # pixel format, so its depth converts as any frame's does).
            frame = frame.reformat(width=self.size[0], height=self.size[1])
        return video_rgb(frame, self.path)

    def _frames(self, select, threads="AUTO"):
        import av

        container = av.open(os.fspath(self.path))
        try:
            stream = container.streams.video[0]
            _use_threads(stream, threads, extra=_PASS_EXTRA_THREADS)
            # The number of the last frame decoded, selected or not.
            reached = [-1]
            numbered = (self._resampled(stream, select, reached)
                        if self._resampling is not None else self._in_order(select, reached))
            try:
                yield from numbered(_decoded(container, stream))
            except av.error.FFmpegError as exc:
                if reached[0] < max(self.start, 0):
                    raise VspriteError(f"{self.path}: cannot decode video "
                                       f"({_ffmpeg_reason(exc)})") from None
                # A damaged tail: keep what decoded, like most players, and say so.
                self._told_damage(reached[0], exc)
                return
        finally:
            container.close()

    def _in_order(self, select, reached):
        """Number decoded frames 0, 1, 2... (a constant rate)."""
        def number(decoded):
            index = -1
            for frame in decoded:
                index += 1
                reached[0] = index
                if index < self.start:
                    continue
                if self.end is not None and index >= self.end:
                    break
                if select is not None and not select(index):
                    continue
                yield index, self._rgb(frame)
        return number

    def _resampled(self, stream, select, reached):
        """Number decoded frames by the constant-rate ticks that show them: a frame
        may give several numbers (repeated) or none (dropped)."""
        plan, times = self._resampling, self._times
        t0, base = stream.start_time or 0, float(stream.time_base)

        def number(decoded):
            source = -1
            for frame in decoded:
                source += 1
                if frame.pts is not None:  # by time: robust to a frame that failed
                    t = float(frame.pts - t0) * base
                    j = int(np.searchsorted(times, t))
                    source = min((k for k in (j - 1, j) if 0 <= k < len(times)),
                                 key=lambda k: abs(times[k] - t))
                shown = plan.outputs_of(source)
                if self.end is not None and shown.start >= self.end:
                    break
                reached[0] = max(reached[0], shown.stop - 1)
                ticks = [k for k in shown if self._in_range(k) and (select is None or select(k))]
                rgb = self._rgb(frame) if ticks else None
                for n, k in enumerate(ticks):
                    yield k, rgb if n == 0 else rgb.copy()  # the caller may keep each
        return number


def _decoded(container, stream):
    """Decoded frames of ``stream`` in presentation order, without the packets
    FFmpeg flags corrupt: the last frame of a file cut short is such a packet,
    and showing half a frame (or failing on it) would be worse than leaving it."""
    for packet in container.demux(stream):
        if packet.is_corrupt:
            continue
        yield from packet.decode()


class _GifFootage(Footage):
    kind = "gif"

    def __init__(self, path, start, end, fps):
        from PIL import Image, UnidentifiedImageError

        try:
            with quiet_pillow(), open_image(path) as im:
                n = getattr(im, "n_frames", 1)
                durations = []
                for i in range(min(n, 50)):
                    im.seek(i)
                    durations.append(im.info.get("duration", 0) or 0)
                size = im.size
        except Image.DecompressionBombError:  # a frame larger than the GIF's screen
            raise VspriteError(over_budget(path, None)) from None
        except (UnidentifiedImageError, OSError, EOFError) as exc:
            raise VspriteError(f"{path}: not a readable GIF ({exc})") from None
        ms = float(np.median([d for d in durations if d > 0])) if any(durations) else 0.0
        gif_fps = 1000.0 / ms if ms > 0 else DEFAULT_FPS
        super().__init__(Path(path), fps or gif_fps, size, n, start, end)

    def _frames(self, select, threads=None):
        with quiet_pillow():
            im = open_image(self.path)
        with im:
            stop = self._total if self.end is None else min(self.end, self._total)
            for index in range(self.start, stop):
                rgb = self._frame(im, index, select)
                if rgb is not None:
                    yield index, rgb

    def _frame(self, im, index, select):
        from PIL import Image

        with quiet_pillow():  # never across a yield (see quiet_pillow)
            try:
                im.seek(index)  # Pillow composites GIF frames (disposal) as it seeks
            except Image.DecompressionBombError:
                raise VspriteError(over_budget(self.path, None)) from None
            except (OSError, EOFError) as exc:
                raise VspriteError(f"{self.path}: not a readable GIF (frame {index}: "
                                   f"{exc})") from None
            if select is not None and not select(index):
                return None
            return image_rgb(im, self.path)


def _natural_key(name: str):
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", name)]


class _FolderFootage(Footage):
    kind = "images"

    def __init__(self, path, start, end, fps):
        files = sorted((p for p in Path(path).iterdir()
                        if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                       key=lambda p: _natural_key(p.name))
        if not files:
            raise VspriteError(f"{path}: folder holds no images "
                               f"({', '.join(sorted(IMAGE_SUFFIXES))})")
        self._files = files
        with quiet_pillow(), open_image(files[0]) as im:  # the header only
            size = im.size
        super().__init__(Path(path), fps or DEFAULT_FPS, size, len(files), start, end)

    def _frames(self, select, threads=None):
        stop = len(self._files) if self.end is None else min(self.end, len(self._files))
        for index in range(self.start, stop):
            if select is not None and not select(index):
                continue
            f = self._files[index]
            with quiet_pillow():  # never across the yield (see quiet_pillow)
                with open_image(f) as im:
                    # From the header: a frame of another size is not decoded.
                    self._check_frame(index, im.size, name=f.name)
                    rgb = image_rgb(im, f)
            yield index, rgb


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _use_threads(stream, thread_type, extra: int = 1) -> None:
    """Decode with FFmpeg threads: one per usable core plus ``extra``.

    FFmpeg's own default is cores + 1. When the caller only collects frames
    (sampling), one per core is faster: on two cores, 2 frame threads decode
    the reference frames of a clip in about 15 % less wall time than 3. When
    the caller works on each frame, the extra thread keeps both cores busy
    while frames wait on each other (the per-frame pass ran about 10 % faster).
    """
    stream.thread_type = thread_type
    if thread_type != "NONE":
        stream.codec_context.thread_count = _cpu_count() + extra


def _ffmpeg_reason(exc) -> str:
    text = getattr(exc, "strerror", None) or str(exc)
    return " ".join(str(text).split()) or type(exc).__name__


def open_footage(path, start: int | None = None, end: int | None = None,
                 fps: float | None = None) -> Footage:
    """Open a video, an animated GIF or a folder of numbered images.

    Parameters
    ----------
    path : path-like
        A video file (any container and codec FFmpeg reads), a ``.gif``, or a
        folder of images (sorted by the numbers in their names).
    start, end : int, optional
        Frame range ``[start, end)``; frame numbers count from 0.
    fps : float, optional
        Override the frame rate (image folders default to 30).

    Returns
    -------
    Footage

    Raises
    ------
    VspriteError
        One line naming the file: missing, not a video, no frames (in the range),
        a bad range.
    """
    path = Path(os.fspath(path))
    if start is not None and start < 0:
        raise VspriteError(f"--start {start}: must be >= 0")
    if end is not None and end < 0:
        raise VspriteError(f"--end {end}: must be >= 0")
    start = start or 0
    if end is not None and end <= start:
        raise VspriteError(f"--start {start} --end {end}: empty frame range")
    if fps is not None and not (fps > 0):
        raise VspriteError(f"--fps {fps}: must be positive")
    if not path.exists():
        raise VspriteError(f"{path}: no such file or folder")
    from vsprite.io import check_input_file  # a FIFO would block, /dev/zero never end
    check_input_file(path, "a video file, a GIF or a folder of images", folders=True)
    if path.is_dir():
        footage = _FolderFootage(path, start, end, fps)
    elif path.suffix.lower() == ".gif":
        footage = _GifFootage(path, start, end, fps)
    elif path.suffix.lower() in IMAGE_SUFFIXES:
        raise VspriteError(f"{path}: a single image is not footage; give a video, a GIF "
                           f"or a folder of numbered images")
    else:
        if not os.access(path, os.R_OK):
            raise VspriteError(f"{path}: cannot read (permission denied)")
        if path.stat().st_size == 0:
            raise VspriteError(f"{path}: not a video file (empty file)")
        footage = _VideoFootage(path, start, end, fps)
    # Peek at the first frame of the range: catches streams with zero frames and
    # ranges past the end before any long work starts.
    first = next(iter(footage.frames()), None)
    if first is None:
        if footage.start > 0 and (footage._total is None or footage._total > 0):
            raise VspriteError(f"{path}: no frames in the range --start {footage.start}"
                               + (f" (the clip has {footage._total} frames)"
                                  if footage._total else ""))
        raise VspriteError(f"{path}: video has no frames")
    _tell(getattr(footage, "notes", ()))
    return footage


#: Notes already shown: a command opens its footage more than once
#: (``--start 12.5`` reads the rate first), and each note is said once.
_told: set = set()


def _tell(notes) -> None:
    from vsprite.io import note

    for line in notes:
        if line not in _told:
            _told.add(line)
            note(line)


class _Stop:
    pass


class _prefetched:
    """Run ``iterator`` in a daemon thread, ``depth`` items ahead.

    The thread starts at once, so decoding begins while the caller still
    prepares (extraction builds its thresholds meanwhile). Decoding releases
    the GIL inside FFmpeg, so it overlaps the caller's work on another core.
    Exceptions re-raise in the caller; ``close()`` (also on leaving early:
    break, Ctrl-C, garbage collection) stops the thread.
    """

    def __init__(self, iterator, depth: int):
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._done = _Stop()
        self._finished = False
        # The thread must not refer to this object, so that dropping the
        # iterator lets __del__ stop the thread.
        self._thread = threading.Thread(
            target=_prefetched._work, args=(self._queue, self._stop, iterator, self._done),
            name="footage-decoder", daemon=True)
        self._thread.start()

    @staticmethod
    def _work(q, stop, iterator, done):
        def put(item) -> bool:
            while not stop.is_set():
                try:
                    q.put(item, timeout=0.1)
                    return True
                except queue.Full:
                    continue
            return False

        try:
            for item in iterator:
                if not put(item):
                    return
            put(done)
        except BaseException as exc:  # handed to the consumer
            put(exc)
        finally:
            close = getattr(iterator, "close", None)
            if close is not None and stop.is_set():
                try:
                    close()
                except Exception:
                    pass

    def __iter__(self):
        return self

    def __next__(self):
        if self._finished:
            raise StopIteration
        item = self._queue.get()
        if item is self._done:
            self.close()
            raise StopIteration
        if isinstance(item, BaseException):
            self.close()
            raise item
        return item

    def close(self) -> None:
        """Stop the decoding thread (idempotent)."""
        self._finished = True
        self._stop.set()
        # Unblock a producer waiting on a full queue, then wait for it to stop.
        try:
            while True:
                self._queue.get_nowait()
        except queue.Empty:
            pass
        self._thread.join(timeout=2.0)

    def __del__(self):
        if not self._finished:
            self._stop.set()
