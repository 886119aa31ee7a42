"""What a video file holds, read from its packets without decoding them.

One demux pass (it reads the bytes but decodes nothing: vtest.avi's 795 frames
take about 10 ms) gives the presentation time of every frame that is present
and complete, and how many the container declares, so a variable frame rate
and a file cut short are known before any long work starts. The result is
kept per file (path, size, modification time): commands open the same footage
more than once (``--start 12.5`` needs the rate first).
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class VideoScan:
    """The packets of a file's first video stream.

    Attributes
    ----------
    declared : int or None
        Frames the container declares (AVI header, MP4 sample table); None when
        it declares none (Matroska, fragmented MP4).
    present : int
        Frame packets found, complete or not (an AVI's empty "drop" chunks too).
    readable : int
        Complete frame packets: the frames that can be decoded. A file cut in
        the middle of a frame leaves that frame's packet short; FFmpeg flags it
        corrupt and the reader skips it.
    times : ndarray or None
        ``(readable,)`` presentation times of the readable frames, seconds,
        sorted; None when some packet has no timestamp (nothing to judge by).
    stopped : str or None
        Why demuxing stopped before the end of the file, if it did.
    """

    declared: int | None
    present: int
    readable: int
    times: np.ndarray | None
    stopped: str | None = None

    @property
    def cut_short(self) -> bool:
        return self.declared is not None and self.present < self.declared


_cache: dict = {}


def scan_video(path) -> VideoScan:
    """Scan ``path``'s first video stream (cached per file version)."""
    st = os.stat(path)
    key = (os.fspath(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    if key not in _cache:
        _cache.clear()  # one file at a time is all a command needs
        _cache[key] = _scan(path)
    return _cache[key]


def _scan(path) -> VideoScan:
    import av

    container = av.open(os.fspath(path))
    try:
        stream = container.streams.video[0]
        declared = int(stream.frames) if stream.frames else None
        present = readable = 0
        pts = []
        timed = True
        stopped = None
        try:
            for packet in container.demux(stream):
                if packet.size == 0 and packet.dts is None:
                    continue  # PyAV's end-of-stream (flush) packet
                present += 1
                if packet.size == 0 or packet.is_corrupt:
                    continue
                readable += 1
                if packet.pts is None:
                    timed = False
                else:
                    pts.append(packet.pts)
        except av.error.FFmpegError as exc:
            stopped = str(exc)
        times = None
        if timed and pts:
            t0 = stream.start_time or 0
            times = np.sort((np.asarray(pts, np.float64) - t0) * float(stream.time_base))
        return VideoScan(declared, present, readable, times, stopped)
    finally:
        container.close()


def mp4_index_missing(path) -> bool:
    """True for an MP4/MOV whose top-level boxes end before its index ('moov').

    Writers put the index after the frames unless asked otherwise, so an MP4
    cut short (a copy interrupted, a camera that lost power) has frames and no
    index, and FFmpeg can only say "invalid data".
    """
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            pos, kinds, cut = 0, [], False
            while pos + 8 <= size:
                f.seek(pos)
                head = f.read(16)
                box, kind = struct.unpack(">I", head[:4])[0], head[4:8]
                if box == 1 and len(head) >= 16:
                    box = struct.unpack(">Q", head[8:16])[0]
                elif box == 0:  # "to the end of the file"
                    box = size - pos
                if box < 8:
                    return False  # not a box structure: not ours to explain
                kinds.append(kind)
                if pos + box > size:
                    cut = True
                    break
                pos += box
    except OSError:
        return False
    return bool(kinds) and kinds[0] == b"ftyp" and b"moov" not in kinds and (
        cut or b"mdat" in kinds)
