"""Every subcommand holds the README's conventions (section "Conventions").

The subcommand list comes from the parser itself, so a new subcommand is in every
test here without anyone adding it; one that has no entry in ``RUNS`` (its
smallest real run) fails ``test_every_subcommand_has_a_real_run``.
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

import pytest

from vsprite.cli.conventions import command_parsers, time_position
from vsprite.precompute.cli import main, make_parser

REPO = Path(__file__).resolve().parents[3]
PARSER = make_parser()
COMMANDS = dict(command_parsers(PARSER))
NAMES = sorted(COMMANDS)


def _positionals(parser):
    return [a for a in parser._actions if not a.option_strings
            and not isinstance(a, argparse._SubParsersAction)]


def _option(parser, flag):
    return parser._option_string_actions.get(flag)


def _one_error_line(err, name):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"vsprite {name}: error: "), lines[0]
    assert "Traceback" not in err
    return lines[0]


def test_the_list_is_the_whole_parser():
    top = {name.split()[0] for name in NAMES}
    assert top == {"synth", "extract", "build", "make", "inspect", "play", "render",
                   "texture", "animate"}


@pytest.mark.parametrize("name", NAMES)
def test_version(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        PARSER.parse_args([*name.split(), "--version"])
    assert exit_.value.code == 0
    assert re.fullmatch(r"vsprite \S+\n", capsys.readouterr().out)


def test_version_on_the_top_level(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("vsprite ")


@pytest.mark.parametrize("name", NAMES)
def test_quiet_flag(name):
    action = _option(COMMANDS[name], "-q")
    assert action is not None and action is _option(COMMANDS[name], "--quiet")
    assert PARSER.parse_args([*name.split(), *_fill(name), "-q"]).quiet is True


@pytest.mark.parametrize("name", NAMES)
def test_output_is_optional(name):
    """-o is never required: its default is derived from the input's name."""
    action = _option(COMMANDS[name], "-o")
    if action is None:  # inspect (only optional extras) and play (a window)
        assert name in ("inspect", "play")
        return
    assert not action.required and action.default is None
    assert "default" in action.help


@pytest.mark.parametrize("name", NAMES)
def test_every_bundle_argument_takes_default(name):
    for action in _positionals(COMMANDS[name]):
        if action.dest in ("bundle", "file"):
            assert "'default'" in action.help, (name, action.help)


@pytest.mark.parametrize("name", NAMES)
def test_an_unknown_option_is_one_line_in_the_one_format(name, capsys):
    assert main([*name.split(), *_fill(name), "--no-such-option"]) == 2
    _one_error_line(capsys.readouterr().err, name)


@pytest.mark.parametrize("name", [n for n in NAMES if _option(COMMANDS[n], "--temperature")
                                  or _option(COMMANDS[n], "--seed")])
def test_an_out_of_range_value_names_its_option(name, capsys):
    """``--temperature -1`` reads like every other option error."""
    flag = "--temperature" if _option(COMMANDS[name], "--temperature") else "--seed"
    assert main([*name.split(), *_fill(name), flag, "-1"]) == 2
    line = _one_error_line(capsys.readouterr().err, name)
    assert line.startswith(f"vsprite {name}: error: argument {flag}: "), line


@pytest.mark.parametrize("name", NAMES)
def test_a_bad_input_is_one_line_in_the_one_format(name, capsys, tmp_path, monkeypatch):
    """A missing input file (or an output folder that does not exist): the same
    ``vsprite CMD: error:`` line as argparse's, exit 2, nothing written."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    argv = [*name.split(), *_fill(name)]
    if not _positionals(COMMANDS[name]):
        argv += ["-o", "no/such/folder/out.mp4"]
    assert main(argv) == 2
    line = _one_error_line(capsys.readouterr().err, name)
    assert "missing" in line or "no/such/folder" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", [n for n in NAMES if _option(COMMANDS[n], "--start")])
def test_footage_times_take_seconds_timecodes_and_frames(name):
    parser = COMMANDS[name]
    for flag in ("--start", "--end"):
        assert _option(parser, flag).type is time_position
    assert time_position("12.5").to_frame(30) == 375
    assert time_position("1:02.5").to_frame(10) == 625
    assert time_position("00:01:02.5").to_frame(10) == 625
    assert time_position("#300").to_frame(25) == 300
    for bad in ("-1", "1:75", "#-3", "soon", "nan"):
        with pytest.raises(argparse.ArgumentTypeError):
            time_position(bad)


def test_commands_that_read_footage_take_times():
    """Every command with a footage input has --start/--end."""
    for name in NAMES:
        dests = {a.dest for a in _positionals(COMMANDS[name])}
        if dests & {"video", "input"}:
            assert _option(COMMANDS[name], "--start") is not None, name


def test_make_help_names_every_kind_of_input(capsys):
    assert main(["make", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "video file" in text and "GIF" in text and "folder of numbered images" in text


@pytest.mark.parametrize("name", [n for n in NAMES if _option(COMMANDS[n], "-o")
                                  and _positionals(COMMANDS[n])])
def test_an_output_onto_its_input_is_refused(name, capsys, tmp_path):
    first = _positionals(COMMANDS[name])[0]
    source = tmp_path / {"bundle": "b.vsb", "sprites": "s.sprites"}.get(first.dest, "in.mp4")
    source.write_bytes(b"precious")
    argv = [*name.split(), str(source), *_fill(name)[1:], "-o", str(source)]
    assert main(argv) == 2
    line = _one_error_line(capsys.readouterr().err, name)
    # refused as the input, or (a bundle named as a video output) as no video format
    assert "choose another output path" in line or "unknown output format" in line
    assert source.read_bytes() == b"precious"


# -- the smallest real run of each subcommand ---------------------------------------
# argv (inputs by placeholder), the output its -o default names (relative to the
# input's folder, or to the current folder for `default` and scene names).

RUNS = {
    "synth backforth": (["--frames", "8", "--size", "64x64"], "./backforth.mp4"),
    "synth fishtank": (["--frames", "8", "--size", "64x64"], "./fishtank.mp4"),
    "synth floor": (["--frames", "8", "--size", "96x64"], "./floor.mp4"),
    "synth pendulum": (["--frames", "8", "--size", "64x64"], "./pendulum.mp4"),
    "synth periodic": (["--frames", "8", "--size", "64x64"], "./periodic.mp4"),
    "extract": (["{video}", "--tile", "32"], "{dir}/tank.sprites"),
    "build": (["{sprites}"], "{dir}/swim.vsb"),
    "make": (["{video}", "--tile", "32", "--mirror"], "{dir}/tank.vsb"),
    "inspect": (["default"], None),
    "play": (["--frames", "2", "--size", "64x48"], "{out}/vsprite-play.mp4"),
    "render": (["--frames", "2", "--size", "64x48", "--count", "3"], "./fish.mp4"),
    "texture": (["{video}", "--seconds", "1"], "{dir}/tank-random.mp4"),
    "animate": (["default", str(REPO / "demos/scenes/follow_curve.toml"), "--size", "64x48",
                 "--iterations", "0", "--beam-width", "2"], "./follow_curve.mp4"),
}


def _fill(name):
    """Placeholder inputs for parsing alone (files that do not exist)."""
    return ["missing.in"] * len(_positionals(COMMANDS[name]))


def test_every_subcommand_has_a_real_run():
    assert sorted(RUNS) == NAMES


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    from vsprite.assets.synth import write_fishtank
    from vsprite.precompute.extract import save_sprites
    from vsprite.precompute.graph.synthetic import swimming_sprites

    folder = tmp_path_factory.mktemp("conventions")
    write_fishtank(folder / "tank.mp4", frames=240, seed=4, size=(200, 150))
    sprites = swimming_sprites(400, tile=24, seed=5)
    save_sprites(folder / "swim.sprites", sprites.meta, sprites.arrays())
    return folder


@pytest.mark.parametrize("name", NAMES)
def test_a_real_run_names_its_result_on_stdout_and_is_quiet_with_q(name, inputs, tmp_path,
                                                                   monkeypatch, capsys):
    """No -o: the output lands where the convention says, the result line (on stdout)
    names it, and with -q stderr holds nothing but warnings."""
    work = tmp_path / "work"
    work.mkdir()
    src = tmp_path / "inputs"
    shutil.copytree(inputs, src)
    monkeypatch.chdir(work)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("VSPRITE_OUTPUT_DIR", str(tmp_path / "out"))
    (tmp_path / "out").mkdir()
    words, expected = RUNS[name]
    fill = {"video": src / "tank.mp4", "sprites": src / "swim.sprites"}
    argv = [*name.split(), *(w.format(**fill) for w in words), "-q"]
    assert main(argv) == 0, capsys.readouterr().err
    out, err = capsys.readouterr()
    noise = [line for line in err.splitlines()
             if line.strip() and "warning:" not in line and "no display" not in line]
    assert noise == [], err
    assert out.strip(), "a result line on stdout"
    if expected is None:
        return
    path = Path(expected.format(dir=src, out=tmp_path / "out"))
    assert path.exists(), (path, out)
    assert path.name in out
    if expected.startswith("./"):
        assert sorted(p.name for p in work.iterdir()) == [path.name] + (
            [path.stem + ".truth.npz"] if name.startswith("synth") else [])
    else:
        assert list(work.iterdir()) == []  # nothing strays into the current folder
