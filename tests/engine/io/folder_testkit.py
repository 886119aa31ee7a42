"""Helpers of the folder-output tests: a PNG-frames output, and a folder's contents."""

from __future__ import annotations

import numpy as np

from vsprite.io import open_video_writer


def write_frames(path, n, value=0):
    """``n`` 16x16 frames of grey ``value``, ``value + 1`` ... through the video writer."""
    with open_video_writer(path, fps=10) as writer:
        for i in range(n):
            writer.write(np.full((16, 16, 3), (value + i) % 256, np.uint8))


def snapshot(folder):
    """Every file under ``folder`` (relative path -> bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}
