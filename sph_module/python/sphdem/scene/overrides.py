"""Scene overrides: dotted keys ('liquid.particle_spacing') mapped to values. Command lines and study
tables give them as KEY=VALUE strings, parsed here once into a dict; only a launcher that starts another
program formats them back (format_overrides)."""
from __future__ import annotations

import json

from sphdem.scene.values import SceneError


def format_overrides(overrides: dict) -> list[str]:
    """The inverse of overrides_from: KEY=VALUE strings (values as JSON) for a launcher's --set arguments."""
    return [f"{key}={json.dumps(value)}" for key, value in overrides.items()]


def overrides_from(pairs: list[str]) -> dict:
    """--set KEY=VALUE pairs as a dict of scene overrides; values are JSON where they parse, else strings.
    (Here, not in the CLI, so the layers below the command line can take overrides without importing it.)"""
    out = {}
    for pair in pairs:
        if "=" not in pair:
            raise SceneError(f"--set expects KEY=VALUE (a dotted scene key), got {pair!r}")
        key, text = pair.split("=", 1)
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out


def set_dotted(raw: dict, dotted: str, value) -> None:
    keys = dotted.split(".")
    node = raw
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise SceneError(f"override '{dotted}': '{key}' is not a section")
    node[keys[-1]] = value
