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
  double artificial_viscosity = 0.0;    // Monaghan alpha [-]; 0 = off (the paper uses none)
  bool clamp_negative_pressure = true;  // no tension at free surfaces

  TaitEquationOfState eos() const {
    TaitEquationOfState e{rest_density, sound_speed};
    e.clamp_negative = clamp_negative_pressure;
    return e;
  }
  CubicSplineKernel kernel() const { return CubicSplineKernel(smoothing_length); }
  void validate() const;
};

}  // namespace sphdem
