"""Lazy re-exports for package ``__init__`` modules.

Importing a package stays cheap (``vsprite --help`` must not load numba or
moderngl); a name is imported from its private module on first use and then
cached in the package's namespace.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, where: dict[str, str], namespace: dict):
    """A module ``__getattr__`` that imports ``name`` from ``where[name]`` on demand.

    Parameters
    ----------
    package : str
        The package's ``__name__`` (relative module names resolve against it).
    where : dict
        Exported name -> module holding it (absolute, or relative such as ``"._open"``).
    namespace : dict
        The package's ``globals()``, where each imported value is cached.
    """

    def __getattr__(name):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    return __getattr__
