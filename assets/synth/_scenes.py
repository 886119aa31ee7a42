"""The registry behind ``vsprite synth SCENE``: one entry per synthetic scene.

Each scene adds its own options to its sub-parser and writes its footage (plus a
ground-truth file beside it). Importing this module is cheap: scene code, numpy
included, loads only when a scene runs. A later scene (a pendulum, a periodic
clip) adds one :class:`Scene` to :data:`SCENES`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Scene:
    """One synthetic scene.

    Attributes
    ----------
    name : str
        The ``SCENE`` word on the command line.
    help : str
        One line for ``vsprite synth --help``.
    add_arguments : callable
        ``add_arguments(parser)`` adds the scene's options (``-o`` is added for it).
    write : str
        ``"module:function"``; the function takes the parsed ``args`` and writes
        ``args.output`` plus its ground truth, returning the written paths.
    """

    name: str
    help: str
    add_arguments: object
    write: str

    def run(self, args):
        module, func = self.write.split(":")
        return getattr(importlib.import_module(module), func)(args)


def _fishtank_arguments(p) -> None:
    from vsprite.cli.option_types import bounded, footage_size, frame_count, output_fps, seed

    p.add_argument("--frames", type=frame_count, default=1800,
                   help="number of frames (default 1800: 60 s at 30 fps)")
    p.add_argument("--seed", type=seed, default=1, help="random seed (default 1)")
    p.add_argument("--fish", type=bounded(1, 100, integer=True), default=1,
                   help="number of fish (default 1)")
    p.add_argument("--size", type=footage_size, default=(480, 360), metavar="WxH",
                   help="frame size (default 480x360)")
    p.add_argument("--fps", type=output_fps, default=30.0, help="frame rate (default 30)")
    p.add_argument("--headings", type=bounded(4, 72, integer=True), default=8,
                   help="how many directions the fish swim along, equal parts of the circle "
                        "(default 8, the compass; 16 adds the half-way ones, as in the "
                        "default fish)")


SCENES = {
    "fishtank": Scene(
        name="fishtank",
        help="fish swimming in a tank in all directions at varying depth "
             "(video + .truth.npz with masks, centroids, depths, velocities)",
        add_arguments=_fishtank_arguments,
        write="vsprite.assets.synth._write:write_fishtank_from_args",
    ),
}


def _floor_arguments(p) -> None:
    from ._floor import floor_arguments

    floor_arguments(p)


# The hard cases of real footage: a cast shadow, H.264 blocks, a beetle that
# rests for most of the clip and never leaves.
SCENES["floor"] = Scene(
    name="floor",
    help="a beetle on a wooden floor with a cast shadow, low-bitrate H.264, a long rest "
         "(video + .truth.npz with beetle and shadow masks and the true background)",
    add_arguments=_floor_arguments,
    write="vsprite.assets.synth._floor:write_floor_from_args",
)

# Clips with known structure for video textures (vsprite texture).
from . import _texture_scenes as _tex  # noqa: E402  (cheap: no numpy at import)

SCENES.update({
    "pendulum": Scene("pendulum", "a pendulum that swings, slows and comes to rest while the "
                      "light dims (video + .truth.npz)", _tex.pendulum_arguments,
                      "vsprite.assets.synth._texture_scenes:write_pendulum"),
    "periodic": Scene("periodic", "a strictly periodic motion plus noise (video + "
                      ".truth.npz with the period)", _tex.periodic_arguments,
                      "vsprite.assets.synth._texture_scenes:write_periodic"),
    "backforth": Scene("backforth", "a block sliding forward and back with pauses (video + "
                       ".truth.npz with the turning frames)", _tex.backforth_arguments,
                       "vsprite.assets.synth._texture_scenes:write_backforth"),
})


def scene_names() -> list[str]:
    return sorted(SCENES)
