// Cheap invariants checked after every step. A violation names the particle, where it is and which
// limit it broke; the caller restores the last good state.
#pragma once
#include <string>

#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/particle_arrays.hpp"

namespace sphdem {

struct StabilityLimits {
  double max_density_ratio = 1.5;  // rho/rho0; Tait pressure there is ~2.4 rho0 c0^2: a blow-up
  double max_mach = 1.0;           // |v|/c0; weak compressibility is long gone beyond this
};

// Returns an empty string when every liquid particle is fine, else a diagnosis.
std::string check_stability(const ParticleArrays& particles, const Domain& domain,
                            const FluidModel& fluid, const StabilityLimits& limits);

}  // namespace sphdem
