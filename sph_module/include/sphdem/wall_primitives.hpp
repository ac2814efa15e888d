// Analytic wall surfaces shared by the liquid (and, through the scene description, by the DEM side).
// Each gives a signed distance (> 0 on the liquid side) and the unit normal pointing into the liquid.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>  // unitOrthogonal
#include <string>

namespace sphdem {

struct WallPrimitive {
  enum class Shape { plane, cylinder_inside };
  Shape shape = Shape::plane;
  Eigen::Vector3d point{0, 0, 0};   // plane: a point on it; cylinder: a point on the axis [m]
  Eigen::Vector3d normal{0, 0, 1};  // plane: unit normal into the liquid; cylinder: unit axis
  double radius = 0.0;              // cylinder radius [m]
  Eigen::Vector3d velocity{0, 0, 0};  // rigid translation velocity of the surface [m/s]
  std::string name;

  // Signed distance of x from the surface [m] and the unit normal into the liquid at the closest point.
  double signed_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal) const {
    if (shape == Shape::plane) {
      inward_normal = normal;
      return (x - point).dot(normal);
    }
    const Eigen::Vector3d rel = x - point;
    const Eigen::Vector3d radial = rel - rel.dot(normal) * normal;
    const double r = radial.norm();
    // On the axis any direction is "outward"; pick one so the normal stays finite.
    inward_normal = r > 0 ? Eigen::Vector3d(-radial / r) : Eigen::Vector3d(-normal.unitOrthogonal());
    return radius - r;
  }
};

}  // namespace sphdem
