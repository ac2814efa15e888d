// Small pure functions of the SPH-DEM coupling (Zhu, Wu & Yin 2021, sec 2.3), kept apart so they can be
// unit-tested by hand values: the solid fraction of eq 20, the Darcy multiplier of eq 19 and the liquid
// mass that a sphere stands for in eq 15.
#pragma once
#include <algorithm>
#include <cmath>

namespace sphdem::coupling {

// eq 19 diverges as Phi -> 1; the multiplier is evaluated at min(Phi, this) so it stays finite (1e18 C/R^2
// at the clamp). A liquid particle that reaches it is practically inside a solid; the drag bound
// stable_time_step() then makes the step tiny rather than letting the run blow up.
inline constexpr double max_solid_fraction = 1.0 - 1e-6;

// eq 20: Phi = solid part / (liquid part + solid part), both kernel sums sum m_j W_ij [kg/m^3].
// 0 when there is no solid part (also when both parts are 0).
inline double solid_fraction(double liquid_part, double solid_part) {
  if (!(solid_part > 0.0)) return 0.0;
  return solid_part / (liquid_part + solid_part);
}

// eq 19: lambda = 1 + C Phi^2 / ((1 - Phi)^3 R^2), with C [m^2] (the paper's fitted 8.07e-7 for R = 0.5 m)
// and R the sphere radius [m]. Phi is clamped to [0, max_solid_fraction]; C = 0 gives exactly 1.
inline double darcy_lambda(double phi, double darcy_constant, double radius) {
  const double p = std::min(std::max(phi, 0.0), max_solid_fraction);
  const double q = 1.0 - p;
  return 1.0 + darcy_constant * p * p / (q * q * q * radius * radius);
}

// The mass a sphere contributes to the liquid density in eq 15: the LIQUID mass of its volume,
// rho_l0 (4/3) pi R^3 [kg] (not the solid's own mass).
inline double liquid_equivalent_mass(double liquid_rest_density, double radius) {
  return liquid_rest_density * (4.0 / 3.0) * M_PI * radius * radius * radius;
}

}  // namespace sphdem::coupling
