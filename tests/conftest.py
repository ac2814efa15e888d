"""Shared helpers: scene loading with overrides, and the repository layout."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "sph_module" / "python"))  # works even before the .pth file exists

from sphdem import scene as scene_mod  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line("markers", "full: long validation runs; CI runs the short versions (run with SPHDEM_FULL=1)")


def load_scene(name: str, **overrides):
    """Loads studies/<name>/scene.json; overrides use dotted keys with '__' for '.'."""
    return scene_mod.load(REPO / "studies" / name / "scene.json", {k.replace("__", "."): v for k, v in overrides.items()})


@pytest.fixture
def scene_loader():
    return load_scene


def pytest_sessionstart(session):
    session.config._sphdem_start = __import__("time").time()


def pytest_sessionfinish(session, exitstatus):
    # Tests that kill YADE on purpose (fault injection, timeouts) leave its empty temp dirs behind.
    import glob
    import os
    start = getattr(session.config, "_sphdem_start", None)
    for d in glob.glob(os.path.join(__import__("tempfile").gettempdir(), "yade-*")):
        try:
            if start and os.path.getmtime(d) >= start and not os.listdir(d):
                os.rmdir(d)
        except OSError:
            pass
