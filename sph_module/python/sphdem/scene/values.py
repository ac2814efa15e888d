"""The rules every scene value is checked by, shared by the scene schema (schema.py) and the sections
that extend it (the mixer's, mixer_section.py), so neither imports the other for them:
a section filled from its schema (unknown keys refused, required keys demanded, defaults copied), finite
numbers with their limits and unit, and 3-vectors. Each error names the key path and the rule."""
from __future__ import annotations

import copy
import math

from sphdem._core import ParameterError


class SceneError(ParameterError):
    """A scene file that cannot be run: the message names the key and the rule it broke."""


# Schemas map key -> (default, description); a dict value is a nested section; REQUIRED marks a key
# without default.
REQUIRED = object()


def fill_section(section: dict, schema: dict, path: str) -> dict:
    if not isinstance(section, dict):
        raise SceneError(f"scene key '{path}' must be an object, got {type(section).__name__}")
    unknown = sorted(set(section) - set(schema))
    if unknown:
        where = f"'{path}'" if path else "the top level"
        raise SceneError(f"unknown scene key(s) {unknown} in {where}; allowed: {sorted(schema)}")
    out = {}
    for key, spec in schema.items():
        full = f"{path}.{key}" if path else key
        if isinstance(spec, dict):
            out[key] = fill_section(section.get(key, {}), spec, full)
            continue
        default, _ = spec
        if key in section:
            out[key] = section[key]
        elif default is REQUIRED:
            raise SceneError(f"scene key '{full}' is required ({spec[1]})")
        else:
            out[key] = copy.deepcopy(default)
    return out


def vector3(value, path: str) -> list[float]:
    if not (isinstance(value, (list, tuple)) and len(value) == 3):
        raise SceneError(f"scene key '{path}' must be a list of 3 numbers, got {value!r}")
    try:
        vec = [float(v) for v in value]
    except (TypeError, ValueError):
        raise SceneError(f"scene key '{path}' must be a list of 3 numbers, got {value!r}") from None
    if not all(math.isfinite(v) for v in vec):
        raise SceneError(f"scene key '{path}' must be finite, got {value!r}")
    return vec


def number(value, path: str, *, positive=False, nonnegative=False, minimum=None, unit="") -> float:
    """A finite number; `positive`: > 0, `nonnegative`: >= 0, `minimum`: >= minimum. `unit` is named in the
    error ('-' for a dimensionless value names none)."""
    unit = "" if unit == "-" else unit
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(f"scene key '{path}' must be a finite number {unit}, got {value!r}")
    if positive and not value > 0:
        raise SceneError(f"scene key '{path}' = {value}: must be > 0 {unit}")
    if nonnegative and not value >= 0:
        raise SceneError(f"scene key '{path}' = {value}: must be >= 0 {unit}")
    if minimum is not None and not value >= minimum:
        raise SceneError(f"scene key '{path}' = {value}: must be >= {minimum:g} {unit}")
    return float(value)
