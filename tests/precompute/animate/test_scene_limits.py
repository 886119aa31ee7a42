"""Hostile scenes are bounded: nesting and size before the TOML parser, and every
``[search]`` number inside the limits the command line enforces (declared once)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vsprite.errors import VspriteError
from vsprite.limits import MAX_SEED, SEARCH_LIMITS
from vsprite.precompute.animate import load_scene, parse_scene
from vsprite.precompute.animate._scene import MAX_SCENE_NESTING

SCENE = """
[output]
duration = 1.0

[[sprites]]
id = "a"
start = [0, 0]
"""


def _refused(text: str) -> str:
    with pytest.raises(VspriteError) as info:
        parse_scene(text, "deep.toml")
    message = str(info.value)
    assert "\n" not in message and len(message) < 300
    return message


@pytest.mark.parametrize("opening, closing", [("[", "]"), ("{a = ", "}")])
def test_a_scene_nested_a_thousand_deep_is_one_line(opening, closing):
    deep = f"x = {opening * 1000}1{closing * 1000}\n"
    message = _refused(SCENE + deep)
    assert message.startswith("deep.toml:8: ") and "nested more than" in message


def test_nesting_a_scene_uses_and_brackets_in_strings_and_comments_pass():
    text = SCENE + ('label = "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["  # {{{{{{{{{{{{{{{{{{{{{{\n'
                    "note = '''\n" + "[" * 40 + "\n'''\n")
    with pytest.raises(VspriteError, match="unknown key|label|note"):
        parse_scene(text, "ok.toml")  # refused for its unknown keys, not its brackets
    points = "[" + ", ".join(f"[{k}, {k % 2}]" for k in range(5)) + "]"
    assert MAX_SCENE_NESTING >= 4
    parse_scene(SCENE + f'\n[[constraints]]\ntype = "path"\nsprite = "a"\npoints = {points}\n',
                "ok.toml")


def test_a_scene_file_over_the_size_limit_is_refused_before_parsing(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(SCENE + "# " + "x" * (2 << 20) + "\n", encoding="utf-8")
    with pytest.raises(VspriteError, match="big.toml: .*bytes"):
        load_scene(path)


@pytest.mark.parametrize("key, value", [
    ("iterations", "9223372036854775807"),   # 2^63 - 1
    ("seed", "1e19"),
    ("seed", str(MAX_SEED + 1)),
    ("beam_width", "5000"),
    ("time_budget", "1e12"),
])
def test_search_numbers_beyond_the_command_lines_limits_are_refused(key, value):
    message = _refused(SCENE + f"\n[search]\n{key} = {value}\n")
    assert f"search.{key}" in message


def test_the_scene_and_the_command_line_share_their_search_limits():
    """One declaration: `vsprite animate --iterations/--beam-width/--time-budget/--seed`
    enforce exactly the limits of the scene's [search] keys."""
    from vsprite.precompute.cli import animate

    parser = _animate_parser(animate)
    actions = {a.dest: a for a in parser._actions}
    for key in ("iterations", "beam_width", "time_budget", "seed"):
        kind = actions[key].type
        limit = SEARCH_LIMITS[key]
        assert (kind.low, kind.high, kind.integer, kind.low_open) == (
            limit.low, limit.high, limit.integer, limit.low_open), key


def _animate_parser(module):
    import argparse

    top = argparse.ArgumentParser()
    module.register(top.add_subparsers())
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["animate"]


def test_a_deep_scene_through_the_command_is_one_line(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text(SCENE + "x = " + "[" * 1000 + "]" * 1000 + "\n", encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "vsprite.precompute", "animate", "default",
                           str(path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "nested more than" in done.stderr
