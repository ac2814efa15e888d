// Analytic wall surfaces shared by the liquid (and, through the scene description, by the DEM side).
// Each gives a signed distance (> 0 on the liquid side) and the unit normal pointing into the liquid.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>  // unitOrthogonal
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "sphdem/triangle_mesh.hpp"

namespace sphdem {

struct WallPrimitive {
  // box_outside: a solid box (obstacle, e.g. a mixer blade plate); the liquid stays outside it.
  // mesh: a triangle mesh (triangle_mesh.hpp), placed by `point` (its origin) and `axes` (its rotation).
  enum class Shape { plane, cylinder_inside, box_outside, mesh };
  Shape shape = Shape::plane;
  Eigen::Vector3d point{0, 0, 0};   // plane: a point on it; cylinder: a point on the axis; box: its centre;
                                    // mesh: where its own origin is [m]
  Eigen::Vector3d normal{0, 0, 1};  // plane: unit normal into the liquid; cylinder: unit axis
  double radius = 0.0;              // cylinder radius [m]
  Eigen::Vector3d half_size{0, 0, 0};  // box: half extents along its own axes [m]
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  // box, mesh: its axes as columns (orthonormal)
  // mesh: shared, so the copies a step makes of its walls do not copy the triangles.
  std::shared_ptr<TriangleMesh> mesh;  // (not const: pybind11 holds it as shared_ptr<TriangleMesh>; it has no mutators)
  // Rigid motion of the surface: velocity at x = velocity + angular_velocity x (x - rotation_centre).
  // The pose itself is moved by whoever drives the wall (Simulation::set_wall); this is what the
  // contact law sees as the wall's velocity.
  Eigen::Vector3d velocity{0, 0, 0};          // [m/s]
  Eigen::Vector3d angular_velocity{0, 0, 0};  // [rad/s]
  Eigen::Vector3d rotation_centre{0, 0, 0};   // [m]
  std::string name;

  Eigen::Vector3d velocity_at(const Eigen::Vector3d& x) const {
    return velocity + angular_velocity.cross(x - rotation_centre);
  }

  // Signed distance of x from the surface [m] and the unit normal into the liquid at the closest point.
  // max_distance: how far the distance must be exact (only a mesh uses it: farther, it gives the side;
  // triangle_mesh.hpp).
  double signed_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal,
                         double max_distance = std::numeric_limits<double>::infinity()) const {
    if (shape == Shape::plane) {
      inward_normal = normal;
      return (x - point).dot(normal);
    }
    if (shape == Shape::box_outside) return box_outside_distance(x, inward_normal);
    if (shape == Shape::mesh) {
      Eigen::Vector3d local_normal;
      const double d = mesh->signed_distance(axes.transpose() * (x - point), local_normal, max_distance);
      inward_normal = axes * local_normal;
      return d;
    }
    const Eigen::Vector3d rel = x - point;
    const Eigen::Vector3d radial = rel - rel.dot(normal) * normal;
    const double r = radial.norm();
    // On the axis any direction is "outward"; pick one so the normal stays finite.
    inward_normal = r > 0 ? Eigen::Vector3d(-radial / r) : Eigen::Vector3d(-normal.unitOrthogonal());
    return radius - r;
  }

  // Exact signed distance of the box (> 0 outside, in the liquid) and its gradient, which points out of
  // the box: outside, from the closest point of the box to x; inside, along the axis of the nearest face
  // (ties go to the lowest axis; at the centre of a face-symmetric box, to +axis). Computed in the box's
  // own frame and rotated back.
  double box_outside_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal) const {
    Eigen::Vector3d local_normal;
    const double d = local_box_distance(axes.transpose() * (x - point), local_normal);
    inward_normal = axes * local_normal;
    return d;
  }

  double local_box_distance(const Eigen::Vector3d& rel, Eigen::Vector3d& inward_normal) const {
    Eigen::Vector3d q, sign;
    for (int a = 0; a < 3; ++a) {
      q[a] = std::abs(rel[a]) - half_size[a];
      sign[a] = rel[a] < 0.0 ? -1.0 : 1.0;
    }
    const Eigen::Vector3d out = q.cwiseMax(0.0);
    const double outside = out.norm();
    if (outside > 0.0) {
      inward_normal = out.cwiseProduct(sign) / outside;
      return outside;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (q[a] > q[axis]) axis = a;
    inward_normal = Eigen::Vector3d::Zero();
    inward_normal[axis] = sign[axis];
    return q[axis];  // <= 0 inside (0 on the surface)
  }
};

}  // namespace sphdem
