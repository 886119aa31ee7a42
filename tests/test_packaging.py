"""The installed distribution: one import name (`vsprite`), every package listed,
lazy re-exports that static tools can follow, and no reach into other packages'
private modules."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
#: folder -> the import name it installs as (pyproject.toml's package-dir)
FOLDERS = {"engine": "vsprite", "precompute": "vsprite.precompute", "assets": "vsprite.assets"}


def _library_files():
    for folder in FOLDERS:
        yield from sorted((ROOT / folder).rglob("*.py"))


def _dotted(path: Path) -> str:
    """The import name of a library file (package for an ``__init__``)."""
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([FOLDERS[parts[0]], *parts[1:]])


def _folder_of(name: str) -> str:
    """The top-level folder an import name lives in (``vsprite.precompute.x`` -> precompute)."""
    return max((folder for folder, dotted in FOLDERS.items()
                if name == dotted or name.startswith(dotted + ".")), key=lambda f: len(FOLDERS[f]))


def test_every_package_is_listed_and_mapped():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert config["package-dir"] == {name: folder for folder, name in FOLDERS.items()}
    on_disk = {_dotted(init) for folder in FOLDERS for init in (ROOT / folder).rglob("__init__.py")}
    assert set(config["packages"]) == on_disk


def test_one_import_name(tmp_path):
    """Outside the checkout, only `vsprite` imports; the folder names are not import names."""
    code = (
        "import importlib.util, vsprite, vsprite.precompute.cli, vsprite.assets.synth\n"
        "assert vsprite.World.__module__.startswith('vsprite.sim')\n"
        "print(*(importlib.util.find_spec(n) is None for n in ('engine', 'precompute', 'assets')))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["True", "True", "True"]


def _lazy_table(tree: ast.Module) -> dict[str, str] | None:
    """name -> module of an ``__init__``'s lazy table, or None when it has none."""
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name)
                and node.targets[0].id in ("_LAZY", "_WHERE") and isinstance(node.value, ast.Dict)):
            table = ast.literal_eval(node.value)
            names = {}
            for key, value in table.items():
                if isinstance(value, str):
                    names[key] = value
                else:
                    names.update({name: key for name in value})
            return names
    return None


def _type_checking_imports(tree: ast.Module) -> dict[str, str]:
    names = {}
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for statement in node.body:
                assert isinstance(statement, ast.ImportFrom)
                module = "." * statement.level + (statement.module or "")
                names.update({alias.name: module for alias in statement.names})
    return names


INITS = sorted(p for folder in FOLDERS for p in (ROOT / folder).rglob("__init__.py")
               if _lazy_table(ast.parse(p.read_text(encoding="utf-8"))) is not None)


@pytest.mark.parametrize("init", INITS, ids=lambda p: str(p.relative_to(ROOT)))
def test_lazy_exports_have_stubs(init):
    """Each lazily exported name is also imported under TYPE_CHECKING, from the same module."""
    tree = ast.parse(init.read_text(encoding="utf-8"))
    assert _type_checking_imports(tree) == _lazy_table(tree)


def test_lazy_packages_found():
    assert len(INITS) >= 5


def test_no_reach_into_other_packages_private_modules():
    """A library module imports another package's names only through its public modules."""
    offenders = []
    for path in _library_files():
        here = _dotted(path)
        package = here if path.name == "__init__.py" else here.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom) or not node.module:
                continue
            module = node.module
            if node.level:  # relative: resolved against the importing package
                base = package.split(".")
                module = ".".join(base[:len(base) - (node.level - 1)] + [module])
            if not module.startswith("vsprite"):
                continue
            parts = module.split(".")
            private = next((i for i, part in enumerate(parts)
                            if part.startswith("_") and not part.startswith("__")), None)
            if private is None:
                continue
            owner = ".".join(parts[:private])
            inside = package == owner or package.startswith(owner + ".")
            if not inside or _folder_of(package) != _folder_of(owner):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {module}")
    assert offenders == []
