#include "sphdem/wall_contact.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

namespace sphdem {

double WallContactLaw::contact_time(double mass) const { return M_PI * std::sqrt(mass / stiffness); }

// Can any point of the box come closer than `reach` to the wall? Exact for planes and cylinders (their
// signed distance is linear or concave over the box, so its minimum sits at a corner); for box and mesh
// walls conservative (their bounding sphere).
bool wall_within_reach(const WallPrimitive& wall, const Eigen::AlignedBox3d& box, double reach) {
  if (box.isEmpty()) return false;
  if (wall.shape == WallPrimitive::Shape::box_outside)
    return box.exteriorDistance(wall.point) - wall.half_size.norm() < reach;
  if (wall.shape == WallPrimitive::Shape::mesh) {
    const Eigen::AlignedBox3d& own = wall.mesh->bounds();
    return box.exteriorDistance(Eigen::Vector3d(wall.point + wall.axes * own.center())) - 0.5 * own.diagonal().norm() < reach;
  }
  Eigen::Vector3d normal;
  for (int c = 0; c < 8; ++c)
    if (wall.signed_distance(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)), normal) < reach)
      return true;
  return false;
}

void add_wall_contact_forces(const ParticleArrays& p, const std::vector<WallPrimitive>& walls,
                             const WallContactLaw& law, const double* uvis, double* acc) {
  if (!law.enabled() || walls.empty()) return;
  const std::size_t n = p.count;
  // Walls out of reach of every liquid particle this step cost one box test each, not one per particle
  // (a mixer's lid, blades below the liquid). The liquid's box is one pass over the positions.
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = std::numeric_limits<double>::infinity(), hi[k] = -lo[k];
  for (std::size_t i = 0; i < n; ++i) {  // serial: a few ns per particle, less than a parallel region costs
    if (!p.is_fluid(i)) continue;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p.position[3 * i + k]);
      hi[k] = std::max(hi[k], p.position[3 * i + k]);
    }
  }
  const Eigen::AlignedBox3d liquid_box(Eigen::Vector3d(lo[0], lo[1], lo[2]), Eigen::Vector3d(hi[0], hi[1], hi[2]));
  std::vector<WallPrimitive> near;  // copies: the loop below ran 2x slower through pointers (measured)
  for (const WallPrimitive& wall : walls)
    if (wall_within_reach(wall, liquid_box, law.contact_radius)) near.push_back(wall);
  if (near.empty()) return;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    const Eigen::Vector3d xi(p.position[3 * i], p.position[3 * i + 1], p.position[3 * i + 2]);
    const Eigen::Vector3d ui(uvis[3 * i], uvis[3 * i + 1], uvis[3 * i + 2]);
    Eigen::Vector3d normal;
    auto push = [&](const WallPrimitive& wall, double gap) {
      const double overlap = law.contact_radius - gap;
      const double approach = (ui - wall.velocity_at(xi)).dot(normal);
      const double force = law.stiffness * overlap - law.damping * approach;
      if (force <= 0.0) return;  // a wall pushes, it never pulls
      const double a = force / p.mass[i];
      for (int k = 0; k < 3; ++k) acc[3 * i + k] += a * normal[k];
    };
    for (const WallPrimitive& wall : near) {
      if (wall.shape == WallPrimitive::Shape::mesh) {
        // A mesh touches a particle once per face it is near (TriangleMesh::contacts): in a corner,
        // like the planes it stands for, not once along the corner's diagonal.
        TriangleMesh::Contact touch[8];
        const int touches = wall.mesh->contacts(wall.axes.transpose() * (xi - wall.point), law.contact_radius, touch, 8);
        for (int c = 0; c < touches; ++c) {
          normal = wall.axes * touch[c].normal;
          push(wall, touch[c].gap);
        }
        continue;
      }
      const double gap = wall.signed_distance(xi, normal);
      if (gap < law.contact_radius) push(wall, gap);
    }
  }
}

}  // namespace sphdem
