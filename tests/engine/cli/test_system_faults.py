"""Faults of the system are one line: a full disk or a file-size limit, a full or
closed standard output, a read-only or refusing folder.

Each exits 2 with one line on stderr, ``vsprite CMD: error: PATH: ... (REASON)``,
no traceback, and leaves nothing behind: no temporary, no partial output, and an
earlier output of the same name whole.

A full disk is simulated with a file-size limit (``RLIMIT_FSIZE``, with ``SIGXFSZ``
ignored so that writes fail with ``EFBIG``): no root, no mount, works in CI. Where
this process may mount a small tmpfs (root in a container), the real ``ENOSPC``
and ``EROFS`` are tested too; elsewhere those tests skip.
"""

from __future__ import annotations

import errno
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from vsprite.cli._run import EXIT_SYSTEM_ERROR, describe_fault, run_command

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]


def _file_size_limit(nbytes: int):
    def apply():  # in the child, before exec
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return apply


def vsprite(*args, limit=None, stdout=subprocess.PIPE, cwd=None, env=None, timeout=600):
    """Run ``vsprite ARGS`` (with ``-q``); ``limit``: the largest file it may write."""
    return subprocess.run([*VSPRITE, *map(str, args), "-q"], stdout=stdout,
                          stderr=subprocess.PIPE, cwd=cwd, env=env, timeout=timeout,
                          preexec_fn=None if limit is None else _file_size_limit(limit))


def one_error_line(result, *needles) -> str:
    """Exit 2 and one error line holding ``needles``; nothing else but vsprite's
    own warnings about the input (``vsprite: warning: ...``), which come before."""
    err = result.stderr.decode(errors="replace")
    assert result.returncode == EXIT_SYSTEM_ERROR, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    lines = [line for line in err.splitlines()
             if line.strip() and not line.startswith("vsprite: warning: ")]
    assert len(lines) == 1, err
    assert re.match(r"vsprite( [a-z]+)?: error: ", lines[0]), lines[0]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def listing(folder) -> list[str]:
    return sorted(os.listdir(folder))


# ----------------------------------------------------------------- inputs

# sprites_file and small_tank: tests/engine/cli/conftest.py


#: Each command, and how big its output is: the first run (unlimited) writes it
#: (and leaves numba's kernel cache warm, so that only the output is written by
#: the limited run), the second may write files of half that size.
COMMANDS = {
    "build": lambda inputs, out: ["build", inputs["sprites"], "-o", out],
    "extract": lambda inputs, out: ["extract", inputs["tank"], "-o", out, "--tile", "48",
                                    "--end", "#40"],
    "render mp4": lambda inputs, out: ["render", "--frames", "20", "--size", "96x64",
                                       "-o", out],
    "render gif": lambda inputs, out: ["render", "--frames", "6", "--size", "96x64",
                                       "-o", out],
    "render folder": lambda inputs, out: ["render", "--frames", "4", "--size", "96x64",
                                          "-o", out],
}
OUTPUT_NAMES = {"build": "out.vsb", "extract": "out.sprites", "render mp4": "out.mp4",
                "render gif": "out.gif", "render folder": "frames"}


@pytest.fixture(scope="module")
def inputs(sprites_file, small_tank):
    return {"sprites": sprites_file, "tank": small_tank}


def _smallest_file(path: Path) -> int:
    if path.is_dir():
        return min(p.stat().st_size for p in path.iterdir() if p.name.endswith(".png"))
    return path.stat().st_size


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_file_size_limit_mid_write_is_one_line_and_leaves_nothing(command, inputs,
                                                                     tmp_path):
    make_argv, name = COMMANDS[command], OUTPUT_NAMES[command]
    first = tmp_path / "first"
    first.mkdir()
    done = vsprite(*make_argv(inputs, name), cwd=first)
    assert done.returncode == 0, done.stderr.decode()
    limit = _smallest_file(first / name) // 2

    work = tmp_path / "work"
    work.mkdir()
    if not name.startswith("frames"):
        (work / name).write_bytes(b"an earlier output")  # must stay whole
    before = listing(work)
    result = vsprite(*make_argv(inputs, name), limit=limit, cwd=work)
    line = one_error_line(result, f"{name}: cannot write output", "File too large")
    assert str(tmp_path) not in line  # named as given (relative), not as the temporary
    assert listing(work) == before  # no temporary, no partial output
    if not name.startswith("frames"):
        assert (work / name).read_bytes() == b"an earlier output"


@pytest.mark.parametrize("args", [("inspect", "default", "--json"), ("--version",)])
def test_a_full_standard_output_is_one_line(args):
    """Also while the options are parsed: --version prints before any command runs."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "wb") as full:
        result = vsprite(*args, stdout=full)
    one_error_line(result, "standard output", "No space left on device")


@pytest.mark.parametrize("json", [True, False])
def test_a_closed_pipe_on_standard_output_is_one_line(json):
    # `inspect --json | head -c1` closes the pipe when head has its byte: whether
    # vsprite writes before or after that is a race. A pipe whose reader is gone
    # before vsprite starts makes it certain.
    read, write = os.pipe()
    os.close(read)
    try:
        result = vsprite("inspect", "default", *(["--json"] if json else []), stdout=write)
    finally:
        os.close(write)
    one_error_line(result, "standard output", "Broken pipe")


def test_inspect_into_head_exits_cleanly_either_way():
    """The real pipeline: either all fitted in the pipe (exit 0) or one line (exit 2)."""
    shell = f"{' '.join(map(str, VSPRITE))} inspect default --json -q | head -c1 >/dev/null"
    result = subprocess.run(["bash", "-o", "pipefail", "-c", shell], capture_output=True,
                            timeout=300)
    err = result.stderr.decode()
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert result.returncode in (0, 2), err
    if result.returncode:
        one_error_line(result, "standard output", "Broken pipe")


# ----------------------------------------------------------------- permission, read-only

def _refusing_folder() -> Path | None:
    """A folder this process may not create files in, even as root: sysfs."""
    folder = Path("/sys")
    if not folder.is_dir():
        return None
    try:
        fd, name = __import__("tempfile").mkstemp(dir=folder)
    except OSError:
        return folder
    os.close(fd)  # a writable /sys: not a refusing folder here
    os.unlink(name)
    return None


@pytest.mark.parametrize("command", ["render mp4", "build"])
def test_a_folder_that_refuses_files_is_one_line(command, inputs, tmp_path):
    folder = _refusing_folder()
    if folder is None:
        pytest.skip("no folder refuses file creation here")
    out = folder / f"vsprite-test-{OUTPUT_NAMES[command]}"
    result = vsprite(*COMMANDS[command](inputs, out), cwd=tmp_path)
    line = one_error_line(result, str(out))
    assert any(reason in line for reason in ("Permission denied", "not writable",
                                              "Read-only file system")), line
    assert not out.exists()


@pytest.mark.skipif(os.getuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_one_line(inputs, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    out = locked / "out.mp4"
    result = vsprite(*COMMANDS["render mp4"](inputs, out), cwd=tmp_path)
    one_error_line(result, str(out), "not writable")
    assert listing(locked) == []


# ----------------------------------------------------------------- a real small disk

def _mount_tmpfs(where: Path, options: str) -> bool:
    if os.getuid() != 0 or shutil.which("mount") is None:
        return False
    where.mkdir(exist_ok=True)
    result = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)],
                            capture_output=True, timeout=30)
    return result.returncode == 0


def _unmount(where: Path) -> None:
    subprocess.run(["umount", "-l", str(where)], capture_output=True, timeout=30)


@pytest.fixture
def full_disk(tmp_path):
    """A 1 MB tmpfs filled up to the last byte, with its one file ``filler``."""
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "size=1m,mode=0777"):
        pytest.skip("cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN)")
    try:
        with open(disk / "filler", "wb", buffering=0) as f:
            try:
                while True:
                    f.write(b"\0" * 65536)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
        yield disk
    finally:
        _unmount(disk)


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_full_disk_is_one_line_and_leaves_nothing(command, inputs, full_disk, tmp_path):
    # Warm numba's kernel cache first: the limited run must write only its output.
    warm = vsprite(*COMMANDS[command](inputs, tmp_path / OUTPUT_NAMES[command]), cwd=tmp_path)
    assert warm.returncode == 0, warm.stderr.decode()
    out = full_disk / OUTPUT_NAMES[command]
    result = vsprite(*COMMANDS[command](inputs, out), cwd=tmp_path)
    one_error_line(result, f"{out}: cannot write output", "No space left on device")
    assert listing(full_disk) == ["filler"]


def test_a_read_only_filesystem_is_one_line(inputs, tmp_path):
    disk = tmp_path / "ro"
    if not _mount_tmpfs(disk, "size=1m,ro"):
        pytest.skip("cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN)")
    try:
        out = disk / "out.mp4"
        result = vsprite(*COMMANDS["render mp4"](inputs, out), cwd=tmp_path)
        line = one_error_line(result, str(out))
        assert "not writable" in line or "Read-only file system" in line, line
        assert listing(disk) == []
    finally:
        _unmount(disk)


# ----------------------------------------------------------------- run_command itself

def _raising(exc):
    def func(args):
        raise exc
    return func


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS])
def test_a_write_fault_on_a_temporary_names_its_output(code, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    tmp = tmp_path / ".out.vsb.vsprite-123-ab_c9.tmp.vsb"
    exc = OSError(code, os.strerror(code), str(tmp))
    for argv, shown in ((["vsprite", "build", "in.sprites", "-o", "out.vsb"], "out.vsb"),
                        (["vsprite", "build", "in.sprites"], str(tmp_path / "out.vsb"))):
        monkeypatch.setattr(sys, "argv", argv)  # named as the command line gave it
        assert run_command(_raising(exc), None, prog="vsprite build") == EXIT_SYSTEM_ERROR
        assert capsys.readouterr().err == (f"vsprite build: error: {shown}: cannot write "
                                           f"output ({os.strerror(code)})\n")


def test_a_nameless_write_fault_names_the_file_being_written(tmp_path, capsys):
    target = tmp_path / "notes.txt"

    def func(args):
        with open(target, "w") as f:  # noqa: F841 (the frame holds the file)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    assert run_command(func, None) == EXIT_SYSTEM_ERROR
    err = capsys.readouterr().err
    assert err == f"vsprite: error: {target}: cannot write (No space left on device)\n"


def test_a_permission_error_names_the_file(capsys):
    exc = PermissionError(errno.EACCES, "Permission denied", "/data/in.mp4")
    assert run_command(_raising(exc), None) == EXIT_SYSTEM_ERROR
    assert capsys.readouterr().err == "vsprite: error: /data/in.mp4: Permission denied\n"


def test_a_print_to_a_full_standard_output_is_one_line(monkeypatch, capsys):
    class Full:
        def write(self, text):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def flush(self):
            pass

    monkeypatch.setattr(sys, "stdout", Full())
    assert run_command(lambda args: print("x" * 10), None) == EXIT_SYSTEM_ERROR
    assert capsys.readouterr().err == ("vsprite: error: standard output: cannot write "
                                       "(No space left on device)\n")


def test_standard_output_is_flushed_before_the_command_returns(monkeypatch, capsys):
    class FullOnFlush:
        def write(self, text):
            return len(text)

        def flush(self):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(sys, "stdout", FullOnFlush())
    assert run_command(lambda args: 0, None) == EXIT_SYSTEM_ERROR
    assert "standard output: cannot write" in capsys.readouterr().err


def test_an_oserror_raised_by_python_code_is_a_bug():
    with pytest.raises(OSError):
        run_command(_raising(OSError("cannot identify image file")), None)


def test_describe_fault_without_any_file():
    line = describe_fault(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
    assert line == "cannot write (No space left on device)"
