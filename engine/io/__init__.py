"""Writing files: atomic outputs, video/GIF/PNG-folder writers, progress on stderr."""

from ._atomic import atomic_output, check_output_path
from ._paths import check_inputs_and_outputs
from ._progress import compile_notice, note, progress, set_quiet
from ._video_writer import VideoWriter, open_video_writer

__all__ = ["atomic_output", "check_output_path", "check_inputs_and_outputs", "VideoWriter",
           "open_video_writer", "progress", "note", "set_quiet", "compile_notice"]
