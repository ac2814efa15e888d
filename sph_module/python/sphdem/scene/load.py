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
    _mesh_files_beside(raw, path.parent)
    return raw


def _mesh_files_beside(raw: dict, folder: Path) -> None:
    """A mesh wall's relative 'stl' path names a file beside the scene file when there is one there."""
    for wall in raw.get("walls") or []:
        spec = wall.get("mesh") if isinstance(wall, dict) else None
        if isinstance(spec, dict) and isinstance(spec.get("stl"), str) and not Path(spec["stl"]).is_absolute():
            beside = folder / spec["stl"]
            if beside.is_file():
                spec["stl"] = str(beside.resolve())


def load(path: str | Path, overrides: dict | None = None) -> dict:
    """Reads and validates a scene file; `overrides` maps dotted keys ('liquid.particle_spacing') to values."""
    raw = read_raw(path, overrides)
    if raw.get("mixer") is not None:
        raw = mixer_section.expand(raw)  # the mixer derives walls, liquid and solids
    return validate(raw)
