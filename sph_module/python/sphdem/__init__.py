"""sphdem: virtual experiments of solid-liquid high-shear mixing (SPH liquid + DEM solids).

The liquid engine is C++ (``sphdem._core``); this package reads scene files, builds particles,
runs simulations with progress output and writes HDF5 results.
"""
__version__ = "0.1.0"

from sphdem._core import InstabilityError, ParameterError  # noqa: F401
