#include "sphdem/stability_check.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace sphdem {

namespace {
enum Violation { none = 0, not_finite, too_dense, too_fast, left_domain };
}

std::string check_stability(const ParticleArrays& p, const Domain& domain, const FluidModel& fluid,
                            const StabilityLimits& limits) {
  const std::size_t n = p.count;
  const double rho_max = limits.max_density_ratio * fluid.rest_density;
  const double v_max2 = std::pow(limits.max_mach * fluid.sound_speed, 2);
  // First offending particle (lowest index) so the report is deterministic across thread counts.
  std::size_t first = std::numeric_limits<std::size_t>::max();
#pragma omp parallel for schedule(static) reduction(min : first)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    const double* x = &p.position[3 * i];
    const double* v = &p.velocity[3 * i];
    const double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    const bool finite = std::isfinite(x[0] + x[1] + x[2]) && std::isfinite(v2) && std::isfinite(p.density[i]);
    if (!finite || p.density[i] > rho_max || v2 > v_max2 || !domain.contains(x)) first = std::min(first, i);
  }
  if (first == std::numeric_limits<std::size_t>::max()) return {};

  const std::size_t i = first;
  const double* x = &p.position[3 * i];
  const double* v = &p.velocity[3 * i];
  const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  std::ostringstream os;
  os << "particle id " << p.id[i] << " at (" << x[0] << ", " << x[1] << ", " << x[2] << ") m: ";
  if (!(std::isfinite(x[0] + x[1] + x[2]) && std::isfinite(speed) && std::isfinite(p.density[i])))
    os << "non-finite position, velocity or density";
  else if (p.density[i] > rho_max)
    os << "density " << p.density[i] << " kg/m^3 exceeds max_density_ratio " << limits.max_density_ratio
       << " x rest_density";
  else if (speed * speed > v_max2)
    os << "speed " << speed << " m/s exceeds max_mach " << limits.max_mach << " x sound_speed "
       << fluid.sound_speed << " m/s";
  else
    os << "left the domain box";
  return os.str();
}

}  // namespace sphdem
