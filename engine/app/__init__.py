"""Windows and the event loop: a glfw window with a GL 3.3 core context, keyboard and
mouse state, and a frame loop (see :class:`Window`)."""

from ._window import NoDisplayError, Window, display_available

__all__ = ["Window", "NoDisplayError", "display_available"]
