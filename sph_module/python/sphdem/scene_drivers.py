"""The drivers a scene's coupled liquid needs (sphdem/coupling/drivers.py): its own turning walls, and for a
mixer scene the mixer's side (blades on the schedule, the /mixer frames). The backends' liquid sides call
this; the coupled liquid itself knows no experiment."""
from __future__ import annotations

from sphdem.coupling.drivers import Driver, SceneWallMotion


def scene_drivers(scene: dict) -> list[Driver]:
    drivers: list[Driver] = [SceneWallMotion(scene)]
    if scene.get("mixer") is not None:
        from sphdem.mixer.fluid_side import MixerFluidSide
        drivers.append(MixerFluidSide(scene))
    return drivers
