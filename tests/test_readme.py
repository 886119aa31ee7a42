"""The README's commands and Python example are what the project really does."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_opens_with_the_install_and_test_commands():
    first, second = _blocks("bash")[:2]
    assert first.strip() == "pip install -e '.[dev]' && vsprite play"
    assert second.strip() == "pip install -e '.[dev]' && python -m pytest"
    ci = (README.parent / ".ci" / "run").read_text()
    assert second.strip() in ci  # CI runs the README's test command as written


def test_readme_python_example_runs_headless():
    (code,) = _blocks("python")
    assert len(code.strip().splitlines()) <= 14  # "a 10-line example", give or take
    code = code.replace("range(300)", "range(12)")
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    pixels = namespace["pixels"]
    assert pixels.shape == (720, 1280, 3) and pixels.dtype == np.uint8
    assert namespace["world"].steps >= 5  # 12 frames at 60 Hz display = 6 steps at 30 fps
