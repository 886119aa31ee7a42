"""Writing files: atomic outputs, and video/GIF/PNG-folder writers."""

from ._atomic import atomic_output, check_output_path
from ._paths import check_inputs_and_outputs
from ._video_writer import VideoWriter, open_video_writer

__all__ = ["atomic_output", "check_output_path", "check_inputs_and_outputs", "VideoWriter",
           "open_video_writer"]
