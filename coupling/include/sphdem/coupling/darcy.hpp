// Small pure functions of the SPH-DEM coupling (Zhu, Wu & Yin 2021, sec 2.3), kept apart so they can be
// unit-tested by hand values: the solid fraction of eq 20, the paper's Darcy multiplier of eq 19, the
// scale-free drag law that replaces it by default, the DEM-step relaxation factor and the liquid mass
// that a sphere stands for in eq 15.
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

// The default drag law ("kozeny_carman"), per sphere: F = K (u - U) with the drag coefficient [kg/s]
//   K = 6 pi rho_l nu R (1 - Phi) F_hat(Phi),
//   F_hat(Phi) = k_visc (1 - Phi)^2 (1 + 1.5 sqrt(Phi)) + c_KC 10 Phi / (1 - Phi)^2,
// u the liquid's interstitial velocity around the sphere, so that (1 - Phi)(u - U) is the superficial
// slip. The second term is Kozeny-Carman exactly: a bed of spheres with this drag and no other has the
// permeability k = d^2 (1 - Phi)^3 / (180 Phi^2) = R^2 (1 - Phi)^3 / (45 Phi^2) when c_KC = 1. The first is
// the isolated sphere's Stokes drag (F_hat -> k_visc at Phi -> 0), fading with (1 - Phi)^2 as in the
// Stokes-flow fits of van der Hoef, Beetstra & Kuipers (2005), so that it adds <= 10 % to KC for
// Phi >= 0.35. Written per liquid particle of a uniform bed (liquid fraction 1 - Phi), the drag rate is
// beta = 4.5 nu Phi F_hat / R^2; h appears nowhere. Phi is clamped to [0, max_solid_fraction].
inline double drag_correction(double phi, double viscous_multiplier, double kozeny_carman_multiplier) {
  const double p = std::min(std::max(phi, 0.0), max_solid_fraction);
  const double q = 1.0 - p;
  return viscous_multiplier * q * q * (1.0 + 1.5 * std::sqrt(p)) + kozeny_carman_multiplier * 10.0 * p / (q * q);
}

// K [kg/s] of the default law for a sphere of radius R [m] at solid fraction Phi, liquid rho_l [kg/m^3] and
// nu [m^2/s].
inline double sphere_drag_coefficient(double rho_l, double nu, double radius, double phi, double viscous_multiplier,
                                      double kozeny_carman_multiplier) {
  const double p = std::min(std::max(phi, 0.0), max_solid_fraction);
  return 6.0 * M_PI * rho_l * nu * radius * (1.0 - p) * drag_correction(p, viscous_multiplier, kozeny_carman_multiplier);
}

// The DEM integrates a sphere's drag K (u - U) over its step dt explicitly: U' - u = (U - u)(1 - x),
// x = K dt / M, which overshoots for x > 1 and grows for x > 2. Handing it K phi(x) instead, with
// phi(x) = (1 - exp(-x)) / x, makes the explicit step the exact exponential relaxation
// U' - u = (U - u) exp(-x) for any x (the liquid then books the same K phi). phi -> 1 - x/2 as x -> 0.
inline double relaxation_factor(double x) {
  if (!(x > 0.0)) return 1.0;
  if (x < 1e-6) return 1.0 - 0.5 * x;
  return -std::expm1(-x) / x;
}

// The mass a sphere contributes to the liquid density in eq 15: the LIQUID mass of its volume,
// rho_l0 (4/3) pi R^3 [kg] (not the solid's own mass).
inline double liquid_equivalent_mass(double liquid_rest_density, double radius) {
  return liquid_rest_density * (4.0 / 3.0) * M_PI * radius * radius * radius;
}

}  // namespace sphdem::coupling
