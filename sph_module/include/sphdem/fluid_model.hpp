// Material and discretisation parameters of the liquid. SI units throughout.
#pragma once
#include "sphdem/cubic_spline_kernel.hpp"
#include "sphdem/tait_eos.hpp"

namespace sphdem {

struct FluidModel {
  double rest_density = 1000.0;         // rho0 [kg/m^3]
  double sound_speed = 30.0;            // c0 [m/s], numerical; keep >= 10 x the fastest flow speed
  double kinematic_viscosity = 1e-6;    // nu [m^2/s] (dynamic viscosity mu = rho0 nu [Pa s])
  double smoothing_length = 0.01;       // h [m]; kernel support is 2h
  bool clamp_negative_pressure = true;  // no tension at free surfaces
  // The optional pair terms' parameters: each one is described in kPairTermParameters below.
  double artificial_viscosity = 0.0;  // Monaghan alpha [-]

  TaitEquationOfState eos() const {
    TaitEquationOfState e{rest_density, sound_speed};
    e.clamp_negative = clamp_negative_pressure;
    return e;
  }
  CubicSplineKernel kernel() const { return CubicSplineKernel(smoothing_length); }
  void validate() const;
};

// The optional pair terms' parameters, one row each: the scene key (liquid.<name>), the member, its unit,
// its lower limit and what it does. FluidModel::validate, the Python binding (FluidModel.<name> and
// FluidModel.pair_term_parameters()) and the scene schema (its liquid section, its checks and the engine
// configuration) all read this table, so an optional term's parameter is one member above and one row
// here: no binding, schema or build line of its own. Its default is the member's initialiser.
struct PairTermParameter {
  const char* name;
  double FluidModel::*member;
  const char* unit;
  double minimum;  // valid values are >= minimum
  const char* description;
};

inline constexpr PairTermParameter kPairTermParameters[] = {
    {"artificial_viscosity", &FluidModel::artificial_viscosity, "-", 0.0,
     "Monaghan alpha (artificial viscosity, pair_terms::artificial_viscosity); 0 = off (the paper uses none)"},
};

}  // namespace sphdem
