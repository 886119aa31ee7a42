"""The one exception type that means "the user gave us something we cannot use".

Command-line entry points catch :class:`VspriteError` and print its message as a
single line, with no traceback, and exit non-zero. Anything else that escapes is a
bug in vsprite and keeps its traceback.
"""


class VspriteError(Exception):
    """A problem with the user's input, described in one line.

    The message should name the file (or option) and the cause, for example
    ``"tank.mp4: not a video file (no video stream)"``.
    """


class BundleError(VspriteError):
    """A vsprite file is corrupt, truncated, hostile or of the wrong kind."""
