"""Running a subcommand: user errors become one line on stderr and a non-zero exit."""

from __future__ import annotations

import sys

from ..errors import VspriteError

EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


def run_command(func, args, prog: str = "vsprite") -> int:
    """Call ``func(args)``; map user errors and Ctrl-C to exit codes.

    ``VspriteError`` prints ``prog: error: MESSAGE`` and returns 2. ``KeyboardInterrupt``
    prints one line and returns 130; outputs are written atomically, so nothing
    half-written is left behind, and the line names any output that was complete
    before the interrupt. Any other exception is a bug and propagates.
    """
    from ..io import finished_count

    mark = finished_count()
    try:
        return int(func(args) or 0)
    except VspriteError as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"{prog}: error: {message}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; {_what_was_written(mark)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `vsprite inspect x --json | head`
        return 0
    except Exception as exc:
        # Ctrl-C that lands inside a callback from C (numba loading or compiling a
        # kernel, say) surfaces as a SystemError chained to the KeyboardInterrupt.
        if _caused_by_interrupt(exc):
            print(f"{prog}: interrupted; {_what_was_written(mark)}", file=sys.stderr)
            return EXIT_INTERRUPTED
        raise


def _what_was_written(mark: int) -> str:
    """The truth after Ctrl-C: outputs already complete stay, nothing else changed."""
    from ..io import finished_outputs

    done = finished_outputs(mark)
    if not done:
        return "no output was written (existing files are unchanged)"
    names = ", ".join(str(p) for p in done)
    return f"wrote {names} before the interrupt; no other output was written"


def _caused_by_interrupt(exc: BaseException) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
