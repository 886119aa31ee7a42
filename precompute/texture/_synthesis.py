"""From an analysis to a playable texture, and from a texture to a video file.

The texture is the same object the engine plays (:class:`vsprite.texture.VideoTexture`),
so ``vsprite texture -o out.mp4`` renders exactly what a game would show, through
the engine's :class:`~vsprite.texture.TexturePlayer` and cross-fades.
"""

from __future__ import annotations

import numpy as np

from vsprite.texture import (PlaySequence, TexturePlayer, VideoTexture, compose_sequence,
                            texture_from_arrays)

from ._analysis import TextureAnalysis


def build_texture(analysis: TextureAnalysis, source: str | None = None,
                  producer: str = "vsprite texture", frame_offset: int = 0) -> VideoTexture:
    """The in-memory video texture (``.vtx`` contents) of an analysis.

    Parameters
    ----------
    analysis : TextureAnalysis
    source : str, optional
        The footage, for the metadata.
    producer : str
        What made it (e.g. the command line).
    frame_offset : int
        Source frame number of the texture's frame 0 (``--start``).
    """
    opts = analysis.options
    g = analysis.graph
    arrays = {
        "frames": analysis.frames,
        "edge_offsets": g.offsets,
        "edge_target": g.target,
        "edge_cost": g.cost,
        "value": analysis.value.astype(np.float32),
    }
    if analysis.symmetry is not None:
        arrays["symmetry"] = analysis.symmetry.reversal
    if analysis.loop is not None:
        arrays["loop_frames"] = analysis.loop.frames.astype(np.int32)
        arrays["loop_cost"] = analysis.loop.step_cost.astype(np.float32)
    meta = {
        "fps": float(analysis.fps),
        "alpha": float(opts.alpha),
        "sigma": float(analysis.sigma),
        "p": float(opts.power),
        "mode": analysis.mode,
        "start": int(analysis.start),
        "future_cost": bool(opts.future_cost),
        "crossfade": int(opts.crossfade),
        "fade_cost": float(opts.fade_above * analysis.sigma),
        "reversal_increment": float(opts.reversal_increment),
        "frame_offset": int(frame_offset),
        "source": source,
        "producer": producer,
        "options": opts.as_meta(),
        "stats": analysis.statistics(),
    }
    return texture_from_arrays(meta, arrays)


def play(texture: VideoTexture, count: int, mode: str | None = None, seed: int = 0
         ) -> PlaySequence:
    """The first ``count`` output steps of playing ``texture`` (engine player)."""
    return TexturePlayer(texture, mode=mode, seed=seed).take(count)


def output_sequence(texture: VideoTexture, seconds: float | None, mode: str | None = None,
                    seed: int = 0) -> tuple[PlaySequence, bool]:
    """What ``vsprite texture`` writes: ``(sequence, cyclic)``.

    Loop mode writes whole cycles (one unless ``seconds`` asks for more), so the
    file loops seamlessly in any player; the other modes write ``seconds`` of play.
    """
    mode = texture.mode if mode is None else mode
    if mode == "loop":
        cycle = texture.loop_frames.shape[0]
        cycles = 1 if not seconds else max(1, int(np.ceil(seconds * texture.fps / cycle)))
        return play(texture, cycle * cycles, mode, seed), True
    count = max(1, int(round((10.0 if seconds is None else seconds) * texture.fps)))
    return play(texture, count, mode, seed), False


def write_video(texture: VideoTexture, path, seq: PlaySequence, cyclic: bool = False,
                progress: bool | None = None, quality: int = 18) -> int:
    """Write the pictures of ``seq`` (with the texture's cross-fades) to ``path``.

    ``path`` may be ``.mp4`` (or another video suffix), ``.gif`` or a folder for
    PNGs (:func:`vsprite.io.open_video_writer`); written atomically.

    Returns
    -------
    int
        Frames written.
    """
    from vsprite.io import progress as tqdm

    from vsprite.io import open_video_writer

    pictures = compose_sequence(texture.frames, seq, texture.crossfade, texture.fade_cost,
                                cyclic=cyclic)
    with open_video_writer(path, fps=texture.fps, quality=quality) as writer:
        for picture in tqdm(pictures, total=len(seq), desc="rendering", unit="frame",
                            disable=None if progress is None else not progress, leave=False):
            writer.write(picture)
    return len(seq)
