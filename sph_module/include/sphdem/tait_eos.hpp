// Tait equation of state, paper eq 5: P = c0^2 rho0 / gamma [ (rho/rho0)^gamma - 1 ], gamma = 7.
#pragma once
#include <algorithm>
#include <cmath>

namespace sphdem {

struct TaitEquationOfState {
  double rest_density;     // rho0 [kg/m^3]
  double sound_speed;      // c0 [m/s]
  double gamma = 7.0;
  // Free surfaces with density summation see a kernel deficit (rho < rho0) that would turn into
  // tension and clump surface particles; clamping P >= 0 is the usual cure for liquids.
  bool clamp_negative = true;

  double stiffness() const { return sound_speed * sound_speed * rest_density / gamma; }  // B [Pa]

  double pressure(double rho) const {
    const double ratio = rho / rest_density;
    // gamma = 7 is the common case: multiply instead of calling pow in the hot loop.
    const double r2 = ratio * ratio, r4 = r2 * r2;
    const double powered = (gamma == 7.0) ? r4 * r2 * ratio : std::pow(ratio, gamma);
    const double p = stiffness() * (powered - 1.0);
    return (clamp_negative && p < 0.0) ? 0.0 : p;
  }

  // Inverse of the unclamped law, used to give boundary particles and the coupling's spheres the density
  // of their pressure. Pressures are >= -B (the law's floor), so are their extrapolations and fits up to
  // round-off: the base is guarded so a fit a hair below -B gives a tiny density, not NaN.
  double density(double p) const {
    return rest_density * std::pow(std::max(p / stiffness() + 1.0, 1e-12), 1.0 / gamma);
  }
};

}  // namespace sphdem
