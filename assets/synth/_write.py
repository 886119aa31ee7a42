"""Write synthetic scenes to disk: the video through ``vsprite.io`` plus the truth."""

from __future__ import annotations

from pathlib import Path

from ._truth import FishtankTruth, truth_path_for


def write_fishtank(path, frames: int = 1800, seed: int = 1, fish: int = 1, size=(480, 360),
                   fps: float = 30.0, progress: bool = False, quality: int = 14,
                   headings: int = 8):
    """Render the fish tank to ``path`` (mp4, gif or a PNG folder) and its truth.

    Parameters
    ----------
    path : path-like
        Output video; the truth goes to :func:`truth_path_for` ``(path)``.
    frames, seed, fish, size, fps, headings
        See :class:`FishtankScene`.
    progress : bool
        Show a progress bar (hidden when not on a terminal).
    quality : int
        x264 CRF; the default 14 keeps the fish edges crisp through compression.

    Returns
    -------
    (Path, Path)
        The video and the truth file.
    """
    from vsprite.io import progress as tqdm

    from vsprite.io import check_output_path, open_video_writer

    from ._fishtank import FishtankScene

    truth_path = truth_path_for(path)
    check_output_path(truth_path)
    scene = FishtankScene(frames, seed=seed, fish=fish, size=size, fps=fps, headings=headings)
    truth = FishtankTruth.from_scene(scene)
    with open_video_writer(path, fps=fps, quality=quality) as writer:
        for t in tqdm(range(frames), desc="rendering", unit="frame",
                      disable=None if progress else True, leave=False):
            frame, frame_truth = scene.render(t)
            writer.write(frame)
            truth.add(t, frame_truth)
        truth.finish().save(truth_path)
    return Path(path), truth_path


def write_fishtank_from_args(args):
    video, truth = write_fishtank(args.output, frames=args.frames, seed=args.seed,
                                  fish=args.fish, size=args.size, fps=args.fps, progress=True,
                                  headings=args.headings)
    return video, truth
