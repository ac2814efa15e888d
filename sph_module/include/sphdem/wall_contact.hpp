// Liquid-wall contact as the paper treats it (section 2.4): the same linear spring-dashpot law as
// DEM-wall contacts, acting on a liquid particle whose centre comes closer than contact_radius.
#pragma once
#include <Eigen/Geometry>
#include <vector>

#include "sphdem/particle_arrays.hpp"
#include "sphdem/wall_primitives.hpp"

namespace sphdem {

struct WallContactLaw {
  double stiffness = 0.0;       // k_n [N/m]; 0 disables spring-dashpot walls
  double damping = 0.0;         // c_n [N s/m]
  double contact_radius = 0.0;  // [m], usually half the particle spacing

  bool enabled() const { return stiffness > 0.0; }
  // Undamped contact duration pi sqrt(m/k) [s] for the lightest particle of mass m.
  double contact_time(double mass) const;
};

// Whether any point of `box` can come closer than `reach` [m] to the wall (exact for planes and
// cylinders, conservative for box walls).
bool wall_within_reach(const WallPrimitive& wall, const Eigen::AlignedBox3d& box, double reach);

// Adds wall forces (divided by mass) to the acceleration of liquid particles. Velocities are those
// the particles show to velocity-dependent terms. Walls out of reach of the liquid's bounding box are
// skipped.
void add_wall_contact_forces(const ParticleArrays& particles, const std::vector<WallPrimitive>& walls,
                             const WallContactLaw& law, const double* viscous_velocity,
                             double* acceleration);

}  // namespace sphdem
