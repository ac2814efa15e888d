"""Builds the SPH-DEM coupling term of a scene (shared by every DEM backend)."""
from __future__ import annotations

from sphdem import _core
from sphdem.scene.solids import coupling_values


def make_coupling(scene: dict, sim) -> tuple:
    """(SphDemCoupling attached to `sim`, the resolved coupling values with their sources)."""
    values = coupling_values(scene)
    params = _core.CouplingParameters.from_fluid(sim.config.fluid)
    params.drag_law = getattr(_core.DragLaw, values["drag_law"])
    params.sphere_model = getattr(_core.SphereModel, values["sphere_model"])
    params.darcy_constant = values["darcy_constant"]
    params.viscous_multiplier = values["viscous_multiplier"]
    params.kozeny_carman_multiplier = values["kozeny_carman_multiplier"]
    params.validate()
    coupling = _core.SphDemCoupling(params)
    coupling.attach(sim)
    return coupling, values
