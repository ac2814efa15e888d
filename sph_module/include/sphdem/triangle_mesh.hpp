// A triangle mesh as a wall surface (a mixer vessel or impeller from an STL file, a DEM's facets): the
// signed distance of a point from it and the unit normal into the liquid, in the mesh's own frame.
//
// The liquid side is the side the triangles face: their vertices run counter-clockwise seen from the
// liquid (the order an STL file gives for the outside of a closed body; flip it for a liquid inside).
// The mesh need not be closed. The sign of a distance comes from the angle-weighted pseudo-normal of the
// closest feature (face, edge or vertex; Baerentzen & Aanaes 2005), which is exact for a closed,
// consistently oriented mesh. For an open one the side of a point whose closest point lies on the rim
// (an edge of one triangle) comes from the generalised winding number instead (Jacobson et al. 2013),
// which a hole or a loose cap does not upset. A uniform cell grid over the triangles keeps a query to
// the triangles near the point.
//
// A query may be capped: `max_distance` is how far the exact distance is needed (a contact radius, a
// few dummy layers). Farther from the surface it answers +-max_distance with a zero normal and the side
// found by the parity of a ray's crossings (closed) or the winding number (open: the pseudo-normal of a
// loose part, say an end cap standing out beyond a drum, would put the space beside it in front).
//
// A sheet (sheet_thickness > 0) is a plate of that thickness whose mid-surface the triangles are: the
// liquid is on both sides, the distance is the unsigned distance from the triangles less half the
// thickness, and its normal points from the nearest point of the mid-surface to x (a mixer blade that
// the DEM sees as its mid-plane; its rims are rounded, reaching half the thickness past the mid-surface's
// edge, where a box of the plate's size would end at it).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <vector>

namespace sphdem {

class TriangleMesh {
 public:
  // vertices: 3 per vertex [m]; triangles: 3 vertex indices per triangle; sheet_thickness [m]: 0 for a
  // one-sided surface, > 0 for a two-sided sheet. Refuses (ParameterError) an empty mesh, an index out of
  // range, degenerate (zero-area) triangles and a negative thickness.
  TriangleMesh(std::vector<double> vertices, std::vector<std::int32_t> triangles, double sheet_thickness = 0.0);

  // Signed distance of x [m] (> 0 on the liquid side) and the unit normal into the liquid there (the
  // distance's gradient: from the closest point towards x on the liquid side).
  double signed_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal,
                         double max_distance = std::numeric_limits<double>::infinity()) const;

  // Every separate touch of the surface within `radius` of x, each a signed gap [m] and a unit normal into
  // the liquid: one per face x stands in front of (feet whose normals agree within 18 degrees are one, the
  // deepest: the triangles of one face, a gently curved wall), or, in front of none, its nearest point
  // (beyond a convex edge or corner). A particle in a concave corner touches each face once, as it would
  // a set of planes; outside a convex body it touches it once, as an analytic box. Writes at most
  // `capacity` and returns how many.
  struct Contact {
    double gap;
    Eigen::Vector3d normal;
  };
  int contacts(const Eigen::Vector3d& x, double radius, Contact* out, int capacity) const;

  // Whether every edge has exactly two triangles (a closed surface), and its enclosed volume [m^3]
  // (> 0 when the triangles face outwards: the liquid is outside).
  bool closed() const { return closed_; }
  double enclosed_volume() const { return volume_; }
  double sheet_thickness() const { return 2.0 * half_thickness_; }

  std::size_t triangle_count() const { return triangles_.size() / 3; }
  std::size_t vertex_count() const { return vertices_.size() / 3; }
  const Eigen::AlignedBox3d& bounds() const { return bounds_; }
  const std::vector<double>& vertices() const { return vertices_; }
  const std::vector<std::int32_t>& triangles() const { return triangles_; }
  double cell_width() const { return cell_width_; }

 private:
  Eigen::Vector3d vertex(std::int32_t v) const {
    return Eigen::Vector3d(vertices_[3 * v], vertices_[3 * v + 1], vertices_[3 * v + 2]);
  }
  // The one-sided surface's signed distance and touches (a sheet's are taken from them).
  double surface_signed_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal, double max_distance) const;
  int surface_contacts(const Eigen::Vector3d& x, double radius, Contact* out, int capacity) const;
  void build_pseudo_normals();
  void build_grid();
  std::int64_t cell_of(const Eigen::Vector3d& x, int axis) const;
  // Whether x lies inside the closed surface: the parity of a ray's crossings along +x.
  bool inside_closed_surface(const Eigen::Vector3d& x) const;
  // Closest point of triangle t to x, its squared distance, the pseudo-normal of the feature it lies on,
  // and whether that feature is on the rim of an open mesh (an edge of one triangle, or a vertex of one).
  double closest_on_triangle(std::size_t t, const Eigen::Vector3d& x, Eigen::Vector3d& closest,
                             Eigen::Vector3d& pseudo_normal, bool* on_rim = nullptr) const;
  // The generalised winding number of the triangles about x: the sum of their signed solid angles / 4 pi.
  double winding_number(const Eigen::Vector3d& x) const;
  bool liquid_side_by_winding(const Eigen::Vector3d& x) const;
  // x stands at `away` = x - q, |away| = d, from its closest point q on triangle t: on the surface; straight
  // in front of (or behind) the triangle (away along its normal: the foot of the perpendicular); and the
  // unit normal into the liquid there.
  bool on_surface(double d) const;
  bool straight_in_front(const Eigen::Vector3d& away, double d, std::size_t t) const;
  Eigen::Vector3d inward(const Eigen::Vector3d& away, double d, double side, const Eigen::Vector3d& pseudo_normal) const;
  // The side of a point farther than a query's cap: a closed mesh's ray parity, an open one's winding number.
  bool liquid_side_far_away(const Eigen::Vector3d& x) const;

  std::vector<double> vertices_;
  std::vector<std::int32_t> triangles_;
  std::vector<Eigen::Vector3d> face_normal_;    // unit, towards the liquid
  std::vector<Eigen::Vector3d> edge_normal_;    // 3 per triangle (edges 01, 12, 20): sum of the faces' normals
  std::vector<Eigen::Vector3d> vertex_normal_;  // angle-weighted sum of the incident faces' normals
  std::vector<char> edge_on_rim_;                // 3 per triangle: the edge has this triangle only
  std::vector<char> vertex_on_rim_;              // the vertex ends a rim edge
  Eigen::AlignedBox3d bounds_;
  bool closed_ = false;
  double volume_ = 0.0;
  double half_thickness_ = 0.0;  // > 0: a two-sided sheet
  // Cell grid over the bounds: each cell lists the triangles whose bounding box overlaps it.
  double cell_width_ = 1.0;
  int cells_[3] = {1, 1, 1};
  std::vector<std::int64_t> cell_start_;
  std::vector<std::int32_t> cell_triangles_;
};

}  // namespace sphdem
