#include "sphdem/triangle_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "sphdem/cell_grid.hpp"
#include "sphdem/errors.hpp"

namespace sphdem {

TriangleMesh::TriangleMesh(std::vector<double> vertices, std::vector<std::int32_t> triangles, double sheet_thickness)
    : vertices_(std::move(vertices)), triangles_(std::move(triangles)), half_thickness_(0.5 * sheet_thickness) {
  if (!(sheet_thickness >= 0.0) || !std::isfinite(sheet_thickness))
    throw_parameter("mesh sheet thickness", sheet_thickness, "must be >= 0 m (0: a one-sided surface)");
  if (vertices_.empty() || vertices_.size() % 3 != 0)
    throw_parameter("mesh vertices", double(vertices_.size()), "must be a non-empty list of 3-vectors");
  if (triangles_.empty() || triangles_.size() % 3 != 0)
    throw_parameter("mesh triangles", double(triangles_.size()), "must be a non-empty list of index triples");
  const auto n_vertices = std::int64_t(vertex_count());
  for (std::size_t k = 0; k < triangles_.size(); ++k)
    if (triangles_[k] < 0 || triangles_[k] >= n_vertices)
      throw_parameter("mesh triangle " + std::to_string(k / 3) + " vertex index", triangles_[k],
                      "must lie in [0, " + std::to_string(n_vertices) + ")");
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t v = 0; v < vertex_count(); ++v) {
    bounds_.extend(vertex(std::int32_t(v)));
    centroid += vertex(std::int32_t(v)) / double(vertex_count());
  }
  face_normal_.resize(triangle_count());
  for (std::size_t t = 0; t < triangle_count(); ++t) {
    const Eigen::Vector3d a = vertex(triangles_[3 * t]), b = vertex(triangles_[3 * t + 1]),
                          c = vertex(triangles_[3 * t + 2]);
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), (c - b).squaredNorm()});
    if (!(cross.norm() > 1e-12 * scale))  // also refuses NaN coordinates
      throw_parameter("mesh triangle " + std::to_string(t) + " area", 0.5 * cross.norm(),
                      "must be > 0 (three distinct, non-collinear vertices)");
    face_normal_[t] = cross.normalized();
    // Divergence theorem: exact (and independent of the origin) for a closed surface. Taken about the
    // vertices' centroid, so an open surface gets a volume of its own shape, not of where it stands: a
    // vessel without its lid faces inwards (< 0), a flat plate encloses nothing (0).
    volume_ += (a - centroid).dot((b - centroid).cross(c - centroid)) / 6.0;
  }
  const double size = bounds_.sizes().maxCoeff();
  if (std::abs(volume_) <= 1e-9 * size * size * size) volume_ = 0.0;  // flat (round-off): encloses nothing
  build_pseudo_normals();
  build_grid();
}

void TriangleMesh::build_pseudo_normals() {
  // Edges by their (lower, higher) vertex: the faces on each, so an edge's normal is the sum of its
  // faces' normals and the mesh is closed when every edge has two faces.
  std::map<std::pair<std::int32_t, std::int32_t>, Eigen::Vector3d> edge_sum;
  std::map<std::pair<std::int32_t, std::int32_t>, int> edge_faces;
  vertex_normal_.assign(vertex_count(), Eigen::Vector3d::Zero());
  for (std::size_t t = 0; t < triangle_count(); ++t)
    for (int e = 0; e < 3; ++e) {
      const std::int32_t v0 = triangles_[3 * t + e], v1 = triangles_[3 * t + (e + 1) % 3],
                         v2 = triangles_[3 * t + (e + 2) % 3];
      const auto key = std::minmax(v0, v1);
      edge_sum.try_emplace(key, Eigen::Vector3d::Zero()).first->second += face_normal_[t];
      ++edge_faces[key];
      // The angle at v0 between its two edges weights this face in v0's normal.
      const Eigen::Vector3d u = (vertex(v1) - vertex(v0)).normalized(), w = (vertex(v2) - vertex(v0)).normalized();
      vertex_normal_[v0] += std::acos(std::clamp(u.dot(w), -1.0, 1.0)) * face_normal_[t];
    }
  edge_normal_.resize(3 * triangle_count());
  edge_on_rim_.assign(3 * triangle_count(), 0);
  vertex_on_rim_.assign(vertex_count(), 0);
  for (std::size_t t = 0; t < triangle_count(); ++t)
    for (int e = 0; e < 3; ++e) {
      const std::int32_t v0 = triangles_[3 * t + e], v1 = triangles_[3 * t + (e + 1) % 3];
      edge_normal_[3 * t + e] = edge_sum.at(std::minmax(v0, v1));
      if (edge_faces.at(std::minmax(v0, v1)) == 1) edge_on_rim_[3 * t + e] = vertex_on_rim_[v0] = vertex_on_rim_[v1] = 1;
    }
  closed_ = std::all_of(edge_faces.begin(), edge_faces.end(), [](const auto& kv) { return kv.second == 2; });
}

void TriangleMesh::build_grid() {
  // Cells about one mean edge long, at most ~8 per triangle and 256 per axis.
  double edge_sum = 0.0;
  for (std::size_t t = 0; t < triangle_count(); ++t)
    for (int e = 0; e < 3; ++e)
      edge_sum += (vertex(triangles_[3 * t + (e + 1) % 3]) - vertex(triangles_[3 * t + e])).norm();
  const Eigen::Vector3d extent = bounds_.sizes();
  double width = std::max(edge_sum / double(3 * triangle_count()), extent.maxCoeff() / 256.0);
  auto count_cells = [&](double w) {
    double total = 1.0;
    for (int a = 0; a < 3; ++a) total *= std::max(1.0, std::ceil(extent[a] / w));
    return total;
  };
  while (count_cells(width) > 8.0 * double(triangle_count()) + 64.0) width *= 1.26;
  cell_width_ = width;
  for (int a = 0; a < 3; ++a) cells_[a] = std::max(1, int(std::ceil(extent[a] / width)));

  const std::int64_t total = std::int64_t(cells_[0]) * cells_[1] * cells_[2];
  std::vector<std::int64_t> lo(3 * triangle_count()), hi(3 * triangle_count());
  cell_start_.assign(total + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::int64_t> fill;
    if (pass == 1) {
      for (std::int64_t c = 0; c < total; ++c) cell_start_[c + 1] += cell_start_[c];
      cell_triangles_.resize(cell_start_[total]);
      fill.assign(cell_start_.begin(), cell_start_.end() - 1);
    }
    for (std::size_t t = 0; t < triangle_count(); ++t) {
      Eigen::AlignedBox3d box;
      for (int k = 0; k < 3; ++k) box.extend(vertex(triangles_[3 * t + k]));
      std::int64_t c0[3], c1[3];
      for (int a = 0; a < 3; ++a) {
        c0[a] = cell_of(box.min(), a);
        c1[a] = cell_of(box.max(), a);
      }
      for (std::int64_t cz = c0[2]; cz <= c1[2]; ++cz)
        for (std::int64_t cy = c0[1]; cy <= c1[1]; ++cy)
          for (std::int64_t cx = c0[0]; cx <= c1[0]; ++cx) {
            const std::int64_t c = cell_grid::flat_index(cx, cy, cz, cells_);
            if (pass == 0) ++cell_start_[c + 1];
            else cell_triangles_[fill[c]++] = std::int32_t(t);
          }
    }
  }
}

std::int64_t TriangleMesh::cell_of(const Eigen::Vector3d& x, int a) const {
  const double c = std::floor((x[a] - bounds_.min()[a]) / cell_width_);
  return std::int64_t(std::clamp(c, 0.0, double(cells_[a] - 1)));
}

double TriangleMesh::closest_on_triangle(std::size_t t, const Eigen::Vector3d& p, Eigen::Vector3d& closest,
                                         Eigen::Vector3d& pseudo_normal, bool* on_rim) const {
  // The Voronoi regions of the triangle's vertices, edges and face, tested in turn (Ericson 2005, 5.1.5).
  const std::int32_t* v = &triangles_[3 * t];
  const Eigen::Vector3d a = vertex(v[0]), b = vertex(v[1]), c = vertex(v[2]);
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  auto at_vertex = [&](int k, const Eigen::Vector3d& q) {
    closest = q;
    pseudo_normal = vertex_normal_[v[k]];
    if (on_rim) *on_rim = vertex_on_rim_[v[k]];
    return (p - q).squaredNorm();
  };
  auto on_edge = [&](int e, const Eigen::Vector3d& q) {
    closest = q;
    pseudo_normal = edge_normal_[3 * t + e];
    if (on_rim) *on_rim = edge_on_rim_[3 * t + e];
    return (p - q).squaredNorm();
  };
  if (on_rim) *on_rim = false;
  if (d1 <= 0.0 && d2 <= 0.0) return at_vertex(0, a);
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return at_vertex(1, b);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return on_edge(0, a + (d1 / (d1 - d3)) * ab);
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return at_vertex(2, c);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return on_edge(2, a + (d2 / (d2 - d6)) * ac);
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0)
    return on_edge(1, b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b));
  // Inside the face: the foot of the perpendicular, projected directly (the barycentric sum loses digits on
  // a long, thin triangle: a 0.3 m x 0.3 mm facet tilted the normal there by 3e-9).
  closest = p - face_normal_[t] * face_normal_[t].dot(ap);
  pseudo_normal = face_normal_[t];
  return (p - closest).squaredNorm();
}

bool TriangleMesh::inside_closed_surface(const Eigen::Vector3d& x) const {
  // A ray along +x from x, moved off the lattice of the mesh's own coordinates by a few 1e-9 of its size
  // so it does not run through an edge or a vertex; its crossings are the triangles of one row of cells.
  const double jitter = 1e-9 * std::max(1.0, bounds_.sizes().maxCoeff());
  const Eigen::Vector3d o(x[0], x[1] + 0.7548776662 * jitter, x[2] + 0.5698402910 * jitter);
  if (o[1] < bounds_.min()[1] || o[1] > bounds_.max()[1] || o[2] < bounds_.min()[2] || o[2] > bounds_.max()[2] ||
      o[0] > bounds_.max()[0])
    return false;
  const std::int64_t cy = cell_of(o, 1), cz = cell_of(o, 2);
  std::vector<double> crossings;
  for (std::int64_t cx = cell_of(o, 0); cx < cells_[0]; ++cx) {
    const std::int64_t c = cell_grid::flat_index(cx, cy, cz, cells_);
    for (std::int64_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
      const std::size_t t = std::size_t(cell_triangles_[k]);
      // Where the line y = o.y, z = o.z meets the triangle's plane, and whether that point is inside it
      // (barycentric signs in the y-z projection).
      const Eigen::Vector3d a = vertex(triangles_[3 * t]), b = vertex(triangles_[3 * t + 1]),
                            cc = vertex(triangles_[3 * t + 2]);
      auto edge = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
        return (q[1] - p[1]) * (o[2] - p[2]) - (q[2] - p[2]) * (o[1] - p[1]);
      };
      const double w0 = edge(b, cc), w1 = edge(cc, a), w2 = edge(a, b);
      if (!((w0 >= 0 && w1 >= 0 && w2 >= 0) || (w0 <= 0 && w1 <= 0 && w2 <= 0))) continue;
      const double sum = w0 + w1 + w2;
      if (sum == 0.0) continue;  // the triangle is edge-on to the ray
      const double hit_x = (w0 * a[0] + w1 * b[0] + w2 * cc[0]) / sum;
      if (hit_x > o[0]) crossings.push_back(hit_x);
    }
  }
  // A triangle listed in several cells of the row counts once.
  std::sort(crossings.begin(), crossings.end());
  const auto end = std::unique(crossings.begin(), crossings.end(),
                               [&](double p, double q) { return std::abs(p - q) <= jitter; });
  return (end - crossings.begin()) % 2 == 1;
}

double TriangleMesh::signed_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal,
                                     double max_distance) const {
  if (half_thickness_ <= 0.0) return surface_signed_distance(x, inward_normal, max_distance);
  // A sheet: the mid-surface's exact distance is needed up to half the thickness beyond the cap.
  const double cap = max_distance + half_thickness_;
  const double d = surface_signed_distance(x, inward_normal, cap);
  if (std::abs(d) >= cap) {  // farther than the cap from the mid-surface: in the liquid, on either side
    inward_normal.setZero();
    return max_distance;
  }
  if (d < 0.0) inward_normal = -inward_normal;  // away from the mid-surface, on whichever side x is
  return std::abs(d) - half_thickness_;
}

double TriangleMesh::surface_signed_distance(const Eigen::Vector3d& x, Eigen::Vector3d& inward_normal,
                                             double max_distance) const {
  std::int64_t c0[3];
  for (int a = 0; a < 3; ++a) c0[a] = cell_of(x, a);
  // Cells at Chebyshev ring r around x's (clamped) cell lie at least (r - 1) cell widths from x, so once
  // ring r is done the nearest triangle not yet seen is at least r widths away.
  const double outside = bounds_.exteriorDistance(x);
  const std::int64_t last_ring = std::max({cells_[0], cells_[1], cells_[2]});
  double best2 = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_point = x, best_normal = Eigen::Vector3d::Zero(), q, pn;
  const bool capped = std::isfinite(max_distance);
  bool best_on_rim = false, rim = false;
  std::size_t best_t = 0;
  for (std::int64_t r = 0; r <= last_ring; ++r) {
    std::int64_t lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::max<std::int64_t>(0, c0[a] - r);
      hi[a] = std::min<std::int64_t>(cells_[a] - 1, c0[a] + r);
    }
    for (std::int64_t cz = lo[2]; cz <= hi[2]; ++cz)
      for (std::int64_t cy = lo[1]; cy <= hi[1]; ++cy)
        for (std::int64_t cx = lo[0]; cx <= hi[0]; ++cx) {
          if (std::max({std::abs(cx - c0[0]), std::abs(cy - c0[1]), std::abs(cz - c0[2])}) != r) continue;
          const std::int64_t c = cell_grid::flat_index(cx, cy, cz, cells_);
          for (std::int64_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
            const std::size_t t = std::size_t(cell_triangles_[k]);
            const double d2 = closest_on_triangle(t, x, q, pn, &rim);
            if (d2 < best2) best2 = d2, best_point = q, best_normal = pn, best_on_rim = rim, best_t = t;
          }
        }
    const double reached = std::max(outside, double(r) * cell_width_);
    if (best2 <= reached * reached) break;           // nothing nearer is left
    if (capped && reached > max_distance) break;     // nothing within the cap
  }
  const double d = std::sqrt(best2);
  if (capped && !(d <= max_distance)) {
    inward_normal = Eigen::Vector3d::Zero();
    return liquid_side_far_away(x) ? max_distance : -max_distance;
  }
  const Eigen::Vector3d away = x - best_point;
  double side = away.dot(best_normal) >= 0.0 ? 1.0 : -1.0;
  if (best_on_rim && !straight_in_front(away, d, best_t)) {
    // Beyond the rim of an open mesh the pseudo-normal cannot tell the sides apart (both are in front);
    // the winding number can.
    side = liquid_side_by_winding(x) ? 1.0 : -1.0;
  }
  inward_normal = inward(away, d, side, best_normal);
  return side * d;
}

int TriangleMesh::contacts(const Eigen::Vector3d& x, double radius, Contact* out, int capacity) const {
  if (half_thickness_ <= 0.0) return surface_contacts(x, radius, out, capacity);
  // A sheet: the mid-surface's touches within radius + half the thickness, each seen from x's side.
  const int n = surface_contacts(x, radius + half_thickness_, out, capacity);
  int kept = 0;
  for (int k = 0; k < n; ++k) {
    const double gap = std::abs(out[k].gap) - half_thickness_;
    if (gap >= radius) continue;
    out[kept++] = Contact{gap, out[k].gap < 0.0 ? Eigen::Vector3d(-out[k].normal) : out[k].normal};
  }
  return kept;
}

int TriangleMesh::surface_contacts(const Eigen::Vector3d& x, double radius, Contact* out, int capacity) const {
  // Touches come in two kinds: a perpendicular foot on a triangle (x - q along its normal: the point
  // faces it) and the closest point on a triangle's rim (an edge or a vertex). Rim points only count when
  // no foot does, and then only the nearest: around a concave surface the neighbouring triangles' rims are
  // within reach too but are not touches (the wall there is the foot's), while beyond a convex edge or
  // corner seen from outside the nearest rim point is the touch. Feet whose normals agree within 18
  // degrees are one, the deepest (the triangles of one face; a gently curved wall).
  constexpr double same_direction = 0.95;  // cos 18 deg
  if (bounds_.exteriorDistance(x) >= radius) return 0;
  std::int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = cell_of(x - Eigen::Vector3d::Constant(radius), a);
    hi[a] = cell_of(x + Eigen::Vector3d::Constant(radius), a);
  }
  Contact rim[8];
  int feet = 0, rims = 0;
  auto add = [&](Contact* list, int& count, int room, const Contact& touch) {
    for (int j = 0; j < count; ++j)
      if (list[j].normal.dot(touch.normal) > same_direction) {
        if (touch.gap < list[j].gap) list[j] = touch;
        return;
      }
    if (count < room) list[count++] = touch;
  };
  Eigen::Vector3d q, pn;
  for (std::int64_t cz = lo[2]; cz <= hi[2]; ++cz)
    for (std::int64_t cy = lo[1]; cy <= hi[1]; ++cy)
      for (std::int64_t cx = lo[0]; cx <= hi[0]; ++cx) {
        const std::int64_t c = cell_grid::flat_index(cx, cy, cz, cells_);
        for (std::int64_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
          const std::size_t t = std::size_t(cell_triangles_[k]);
          // Its plane is no nearer than the triangle: one dot product rejects most triangles of a cell.
          if (std::abs((x - vertex(triangles_[3 * t])).dot(face_normal_[t])) >= radius) continue;
          const double d2 = closest_on_triangle(t, x, q, pn);
          if (!(d2 < radius * radius)) continue;
          const double d = std::sqrt(d2);
          const Eigen::Vector3d away = x - q;
          const double side = away.dot(pn) >= 0.0 ? 1.0 : -1.0;
          const Contact touch{side * d, inward(away, d, side, pn)};
          // A foot includes one on the triangle's edge.
          const bool foot = straight_in_front(away, d, t);
          if (foot) add(out, feet, capacity, touch);
          else add(rim, rims, 8, touch);
        }
      }
  if (feet > 0 || rims == 0 || capacity < 1) return feet;
  // No foot: x is off the faces, beyond a convex edge or corner, and touches its nearest point only (the
  // exact distance, as of an analytic box from outside): a farther rim point of a triangle beside it is
  // no separate touch.
  out[0] = *std::min_element(rim, rim + rims, [](const Contact& a, const Contact& b) { return a.gap < b.gap; });
  return 1;
}

bool TriangleMesh::on_surface(double d) const { return d <= 1e-14 * std::max(1.0, cell_width_); }

bool TriangleMesh::straight_in_front(const Eigen::Vector3d& away, double d, std::size_t t) const {
  return on_surface(d) || away.cross(face_normal_[t]).norm() <= 1e-6 * d;  // along the normal within 1e-6 rad
}

Eigen::Vector3d TriangleMesh::inward(const Eigen::Vector3d& away, double d, double side,
                                     const Eigen::Vector3d& pseudo_normal) const {
  return on_surface(d) ? Eigen::Vector3d(pseudo_normal.normalized()) : Eigen::Vector3d(side * away / d);
}

bool TriangleMesh::liquid_side_by_winding(const Eigen::Vector3d& x) const {
  // About 0 and -1 on the side the triangles face (outside a body facing out, inside a shell facing in),
  // +1 and 0 on the other; the enclosed volume's sign says which pair applies.
  const double w = winding_number(x);
  // A flat open surface (a lone plate) encloses nothing: the liquid is everywhere but behind it.
  return volume_ >= 0.0 ? w < 0.5 : w < -0.5;
}

bool TriangleMesh::liquid_side_far_away(const Eigen::Vector3d& x) const {
  if (!closed_) return liquid_side_by_winding(x);  // a ray's parity needs a closed surface
  const bool liquid_inside = volume_ < 0.0;        // the triangles face inwards
  return inside_closed_surface(x) == liquid_inside;
}

double TriangleMesh::winding_number(const Eigen::Vector3d& x) const {
  // Each triangle's signed solid angle seen from x (Van Oosterom & Strackee 1983): positive from behind
  // it (the side it does not face).
  double total = 0.0;
  for (std::size_t t = 0; t < triangle_count(); ++t) {
    const Eigen::Vector3d a = vertex(triangles_[3 * t]) - x, b = vertex(triangles_[3 * t + 1]) - x,
                          c = vertex(triangles_[3 * t + 2]) - x;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    total += 2.0 * std::atan2(numerator, denominator);
  }
  return total / (4.0 * M_PI);
}

}  // namespace sphdem
