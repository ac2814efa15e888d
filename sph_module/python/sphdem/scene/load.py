"""Loading a scene: the one step that knows which sections a scene file may hold. The liquid, walls,
domain, solids and run sections are the schema's (schema.py); a `mixer` section is expanded first into
them (mixer_section.py). A new experiment section is one more expansion here."""
from __future__ import annotations

import json
from pathlib import Path

from sphdem.scene import mixer_section
from sphdem.scene.overrides import set_dotted
from sphdem.scene.schema import validate
from sphdem.scene.values import SceneError


def read_raw(path: str | Path, overrides: dict | None = None) -> dict:
    """A scene file as written, with `overrides` (dotted keys, 'liquid.particle_spacing') applied; not
    validated (see load)."""
    path = Path(path)
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"scene file not found: {path}") from None
    except json.JSONDecodeError as err:
        raise SceneError(f"scene file {path} is not valid JSON: {err}") from None
    for dotted, value in (overrides or {}).items():
        set_dotted(raw, dotted, value)
    return raw


def load(path: str | Path, overrides: dict | None = None) -> dict:
    """Reads and validates a scene file; `overrides` maps dotted keys ('liquid.particle_spacing') to values."""
    raw = read_raw(path, overrides)
    if raw.get("mixer") is not None:
        raw = mixer_section.expand(raw)  # the mixer derives walls, liquid and solids
    return validate(raw)
