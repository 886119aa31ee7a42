"""run_command: user errors and interrupts become one line and an exit code."""

import pytest

from vsprite.cli._run import EXIT_INTERRUPTED, EXIT_USER_ERROR, run_command
from vsprite.errors import VspriteError


def _raise(exc):
    def func(args):
        raise exc
    return func


def test_user_error_is_one_line(capsys):
    assert run_command(_raise(VspriteError("x.mp4: not\na video")), None) == EXIT_USER_ERROR
    assert capsys.readouterr().err == "vsprite: error: x.mp4: not a video\n"


def test_interrupt_even_when_it_surfaces_through_c_code(capsys):
    def from_c_callback(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("<built-in function> returned a result with an exception set")

    assert run_command(_raise(KeyboardInterrupt()), None) == EXIT_INTERRUPTED
    assert run_command(from_c_callback, None) == EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert err.count("interrupted") == 2 and "Traceback" not in err


def test_bugs_keep_their_traceback():
    with pytest.raises(ZeroDivisionError):
        run_command(_raise(ZeroDivisionError()), None)
