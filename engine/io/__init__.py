"""Files in and out: inputs read only from regular files, a user's images read by
their true range within a pixel budget, atomic outputs, video/GIF/PNG-folder
writers, progress on stderr."""

from ._atomic import atomic_output, check_output_path, finished_count, finished_outputs
from ._images import (IMAGE_PIXEL_BUDGET, IMAGE_WORDS, ImageWords, check_image_size, image_alpha,
                      image_grey, image_over_budget, image_rgb, open_image, quiet_pillow,
                      read_image)
from ._inputs import check_input_file, open_input, read_input
from ._paths import check_inputs_and_outputs
from ._progress import compile_notice, note, progress, set_quiet
from ._video_writer import (STDOUT, STDOUT_NAME, VideoWriter, check_stdout_output, is_stdout,
                            open_video_writer, output_kind)

__all__ = ["atomic_output", "check_output_path", "check_inputs_and_outputs", "check_input_file",
           "open_input", "read_input", "IMAGE_PIXEL_BUDGET", "IMAGE_WORDS", "ImageWords",
           "check_image_size", "image_alpha", "image_grey", "image_over_budget", "image_rgb",
           "open_image", "quiet_pillow", "read_image", "VideoWriter",
           "open_video_writer", "output_kind", "STDOUT", "STDOUT_NAME", "is_stdout", "check_stdout_output",
           "progress", "note", "set_quiet", "compile_notice",
           "finished_count", "finished_outputs"]
