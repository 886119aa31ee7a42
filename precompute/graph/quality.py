"""``vsprite inspect BUNDLE --quality``: how well a bundle steers, for a user to
read before shipping a creature (the measurement is ``vsprite.sim.measure_quality``,
on the public World API)."""

from __future__ import annotations

import json


def describe(path, args) -> int:
    """Print the quality report of the bundle at ``path`` (text or ``--json``)."""
    from vsprite.bundle import load_bundle
    from vsprite.sim import format_quality, measure_quality

    report = measure_quality(load_bundle(path))
    if getattr(args, "json", False):
        print(json.dumps({"file": str(path), "quality": report.as_dict()}, indent=1))
    else:
        print(f"{path}: steering quality at the default settings")
        print(format_quality(report))
    return 0
