"""Fixtures for render tests: one headless GL context shared by the session."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def gl():
    """A headless EGL context shared by the render tests."""
    from engine.render import create_headless_context

    ctx = create_headless_context()
    yield ctx
    ctx.release()
