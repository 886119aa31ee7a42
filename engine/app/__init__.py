"""Windows and the event loop: a glfw window with a GL 3.3 core context, keyboard and
mouse state, and a frame loop (see :class:`Window`); :class:`Player`, the demo tank
behind ``vsprite play`` and ``vsprite render``."""

from ._framing import WATER, background_for, camera_for, foreground_for
from ._player import CONTROLS, Player, school_scale, school_settings
from ._startup import build_while_drawing
from ._window import NoDisplayError, Window, display_available

__all__ = ["Window", "NoDisplayError", "display_available", "Player", "CONTROLS",
           "camera_for", "background_for", "foreground_for", "WATER",
           "school_scale", "school_settings", "build_while_drawing"]
