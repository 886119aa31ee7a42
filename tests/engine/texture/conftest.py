"""Fixtures for texture tests: one headless GL context shared by this folder."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def gl():
    """A headless EGL context (skips where no EGL driver exists)."""
    from engine.errors import VspriteError
    from engine.render import create_headless_context

    try:
        ctx = create_headless_context()
    except VspriteError as exc:
        pytest.skip(str(exc))
    yield ctx
    ctx.release()
