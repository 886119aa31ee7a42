"""Scene files: parsing, validation, and one-line errors that name the key and its line."""

from __future__ import annotations

from pathlib import Path

import pytest

from vsprite.errors import VspriteError
from vsprite.precompute.animate import load_scene
from vsprite.precompute.animate._toml_lines import key_lines

DEMOS = Path(__file__).resolve().parents[3] / "demos" / "scenes"

GOOD = """
units = "body"

[output]
duration = 4.0

[[sprites]]
id = "a"
start = [0, 0]

[[sprites]]
id = "b"
start = [3, 0]

[[constraints]]
type = "path"
sprite = "a"
points = [[0, 0], [2, 1], [4, 0]]
time = [0.0, 3.0]

[[constraints]]
type = "anti-collision"
min_distance = 1.0
"""


def _error(scene_file, text):
    path = scene_file(text)
    with pytest.raises(VspriteError) as info:
        load_scene(path)
    message = str(info.value)
    assert "\n" not in message
    return path, message


def test_good_scene_parses(scene_file):
    scene = load_scene(scene_file(GOOD))
    assert scene.units == "body"
    assert scene.output.duration == 4.0
    assert [s.id for s in scene.sprites] == ["a", "b"]
    path, collide = scene.constraints
    assert path.type == "path" and path.sprites == (0,) and path.time == (0.0, 3.0)
    assert path.options["points"] == [(0.0, 0.0), (2.0, 1.0), (4.0, 0.0)]
    assert path.options["timing"] == "none"
    assert collide.sprites == (0, 1) and collide.options["min_distance"] == 1.0


def test_unknown_constraint_type_names_key_and_line(scene_file):
    path, message = _error(scene_file, GOOD.replace('type = "anti-collision"',
                                                    'type = "teleport"'))
    assert message.startswith(f"{path}:21: constraints[1].type: unknown constraint type "
                              f"'teleport' (known: location, path, anti-collision")


def test_path_with_one_point(scene_file):
    path, message = _error(scene_file, GOOD.replace("points = [[0, 0], [2, 1], [4, 0]]",
                                                    "points = [[0, 0]]"))
    assert message == (f"{path}:17: constraints[0].points: a path needs at least 2 points, "
                       f"got 1")


def test_time_interval_outside_the_animation(scene_file):
    path, message = _error(scene_file, GOOD.replace("time = [0.0, 3.0]", "time = [1.0, 9.0]"))
    assert message == (f"{path}:18: constraints[0].time: time interval [1, 9] s is outside "
                       f"the animation (0 to 4 s)")


def test_missing_sprite_reference(scene_file):
    path, message = _error(scene_file, GOOD.replace('sprite = "a"', 'sprite = "nemo"'))
    assert message == (f"{path}:16: constraints[0].sprite: no sprite 'nemo' in the scene "
                       f"(sprites: a, b)")


def test_missing_sprite_as_location_target(scene_file):
    text = GOOD + '\n[[constraints]]\ntype = "location"\nsprite = "b"\ntarget = "dory"\n'
    path, message = _error(scene_file, text)
    assert message.startswith(f"{path}:27: constraints[2].target: no sprite 'dory'")


def test_toml_syntax_error_gives_its_line(scene_file):
    path, message = _error(scene_file, GOOD.replace("duration = 4.0", "duration = 4.0 s"))
    assert message.startswith(f"{path}:4: TOML syntax error: ")
    assert "(column 16)" in message


def test_misspelt_key_is_named(scene_file):
    path, message = _error(scene_file, GOOD.replace("min_distance = 1.0", "min_distnce = 1.0"))
    assert message.startswith(f"{path}:22: constraints[1].min_distnce: unknown key")


def test_other_bad_values(scene_file):
    cases = [
        (GOOD.replace("duration = 4.0", "duration = -1"), ":4: output.duration: must be > 0"),
        (GOOD.replace('points = [[0, 0], [2, 1], [4, 0]]',
                      'points = [[0, 0], [2, 1], [4, 0]]\ncurve = "bezier"'),
         ":17: constraints[0].points: a bezier path needs 3m+1 points"),
        (GOOD.replace("time = [0.0, 3.0]", "time = [0.0, 3.0]\ntimes = [0, 1]"),
         ":19: constraints[0].times: needs one time per keyframe point (3), got 2"),
        (GOOD.replace('id = "b"', 'id = "a"'), ":11: sprites[1].id: duplicate sprite id 'a'"),
        (GOOD.replace("min_distance = 1.0", 'sprites = ["a"]'),
         ":22: constraints[1].sprites: anti-collision needs at least 2 sprites"),
    ]
    for text, expected in cases:
        _, message = _error(scene_file, text)
        assert expected in message, message


def test_missing_file():
    with pytest.raises(VspriteError, match="no such scene file"):
        load_scene("/nonexistent/scene.toml")


def test_key_lines_follow_tables_inline_tables_and_strings():
    text = (
        '# comment with [brackets] = "x"\n'          # 1
        'title = "a [not] table # nor comment"\n'     # 2
        '[output]\n'                                  # 3
        'size = [\n'                                  # 4
        '  640,\n'                                    # 5
        '  480,  # trailing comment\n'                # 6
        ']\n'                                         # 7
        '[[constraints]]\n'                           # 8
        'type = "path"\n'                             # 9
        '[[constraints]]\n'                           # 10
        'opts = { a = 1, "b c" = [1, 2] }\n'          # 11
        'deep.er = """multi\n'                        # 12
        'line [x] = 1\n'                              # 13
        '"""\n'                                       # 14
        'after = 2\n'                                 # 15
        '[constraints.sub]\n'                         # 16
        'k = 1\n'                                     # 17
    )
    lines = key_lines(text)
    assert lines[("title",)] == 2
    assert lines[("output", "size")] == 4
    assert lines[("output", "size", 1)] == 6
    assert lines[("constraints", 0, "type")] == 9
    assert lines[("constraints", 1)] == 10
    assert lines[("constraints", 1, "opts", "b c", 1)] == 11
    assert lines[("constraints", 1, "deep", "er")] == 12
    assert lines[("constraints", 1, "after")] == 15
    assert lines[("constraints", 1, "sub", "k")] == 17
    assert not any(key[0] == "line" for key in lines)


@pytest.mark.parametrize("name", ["follow_curve.toml", "crossing.toml"])
def test_demo_scenes_are_valid(name):
    scene = load_scene(DEMOS / name)
    assert scene.sprites and scene.constraints
    assert scene.camera.mode == "box"
