"""The scene layer: what a scene file may say and how it is read. The public names every other layer uses
are handed on here; the parts live in values.py (the rules a value is checked by), schema.py (the keys,
defaults, units and checks), overrides.py (dotted-key overrides), load.py (the one load step, which alone
knows the sections: the mixer's included), the mixer's section (mixer_section.py, mixer_contact.py,
mixer_geometry.py), the solids of a scene (solids.py, solids_check.py), turning-wall schedules and the
walls' signed distances."""
from sphdem.scene.values import REQUIRED, SceneError
from sphdem.scene.schema import SCHEMA, dem_steps, has_solids, validate
from sphdem.scene.overrides import format_overrides, overrides_from, set_dotted
from sphdem.scene.load import load, read_raw

__all__ = ["REQUIRED", "SceneError", "SCHEMA", "dem_steps", "has_solids", "validate", "format_overrides",
           "overrides_from", "set_dotted", "load", "read_raw"]
