#include "sphdem/wall_contact.hpp"

#include <cmath>

namespace sphdem {

double WallContactLaw::contact_time(double mass) const { return M_PI * std::sqrt(mass / stiffness); }

void add_wall_contact_forces(const ParticleArrays& p, const std::vector<WallPrimitive>& walls,
                             const WallContactLaw& law, const double* uvis, double* acc) {
  if (!law.enabled() || walls.empty()) return;
  const std::size_t n = p.count;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    const Eigen::Vector3d xi(p.position[3 * i], p.position[3 * i + 1], p.position[3 * i + 2]);
    const Eigen::Vector3d ui(uvis[3 * i], uvis[3 * i + 1], uvis[3 * i + 2]);
    Eigen::Vector3d normal;
    for (const WallPrimitive& wall : walls) {
      const double gap = wall.signed_distance(xi, normal);
      if (gap >= law.contact_radius) continue;
      const double overlap = law.contact_radius - gap;
      const double approach = (ui - wall.velocity_at(xi)).dot(normal);
      const double force = law.stiffness * overlap - law.damping * approach;
      if (force <= 0.0) continue;  // a wall pushes, it never pulls
      const double a = force / p.mass[i];
      for (int k = 0; k < 3; ++k) acc[3 * i + k] += a * normal[k];
    }
  }
}

}  // namespace sphdem
