#include "mesh_walls.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <Eigen/Dense>

#include "abstract_mesh.h"
#include "fix_mesh_surface.h"
#include "lammps.h"
#include "modify.h"
#include "tri_mesh.h"

namespace sphdem::liggghts {
namespace {

constexpr int kMoments = 18;  // n, sum p (3), sum q (3), sum p q^T (9), sum |p|^2, sum |q|^2

// The mesh of a fix mesh/surface (or mesh/surface/stress, .../planar: all derive from FixMeshSurface).
LAMMPS_NS::AbstractMesh* surface_mesh(LAMMPS_NS::Fix* fix) {
  if (std::strncmp(fix->style, "mesh/surface", 12) != 0) return nullptr;
  return static_cast<LAMMPS_NS::FixMesh*>(fix)->mesh();
}

// Every rank's owned triangles (ID and 9 coordinates) on every rank.
std::vector<double> all_triangles(LAMMPS_NS::AbstractMesh* mesh, MPI_Comm world) {
  std::vector<double> mine;
  const int owned = mesh->sizeLocal();
  mine.reserve(std::size_t(owned) * 10);
  for (int i = 0; i < owned; ++i) {
    mine.push_back(double(mesh->id_slow(i)));
    for (int j = 0; j < 3; ++j) {
      double node[3];
      mesh->node_slow(i, j, node);
      mine.insert(mine.end(), node, node + 3);
    }
  }
  int ranks = 1;
  MPI_Comm_size(world, &ranks);
  int count = int(mine.size());
  std::vector<int> counts(ranks), displs(ranks, 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  for (int r = 1; r < ranks; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<double> all(std::size_t(displs.back() + counts.back()));
  MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, world);
  return all;
}

}  // namespace

std::vector<DemMesh> MeshWalls::capture(MPI_Comm world) {
  int rank = 0;
  MPI_Comm_rank(world, &rank);
  meshes_.clear();
  std::vector<DemMesh> out;
  auto* modify = lmp_->modify;
  for (int k = 0; k < modify->nfix; ++k) {
    LAMMPS_NS::AbstractMesh* mesh = surface_mesh(modify->fix[k]);
    if (!mesh) continue;
    const std::vector<double> rows = all_triangles(mesh, world);
    const std::size_t n = rows.size() / 10;
    Reference ref;
    ref.fix_id = modify->fix[k]->id;
    int min_id = 0, max_id = -1;
    for (std::size_t e = 0; e < n; ++e) {
      const int id = int(rows[e * 10]);
      min_id = e == 0 ? id : std::min(min_id, id);
      max_id = std::max(max_id, id);
    }
    // Element IDs are the mesh's global indices (0 .. n-1 in LIGGGHTS 3.8): a dense table by ID.
    if (n > 0 && std::size_t(max_id - min_id + 1) != n)
      throw std::runtime_error("fix " + ref.fix_id + " mesh/surface: its element IDs are not consecutive");
    ref.min_id = min_id;
    ref.corners.resize(n * 9);
    for (std::size_t e = 0; e < n; ++e)
      std::copy_n(&rows[e * 10 + 1], 9, &ref.corners[std::size_t(int(rows[e * 10]) - min_id) * 9]);
    for (std::size_t v = 0; v < n * 3; ++v)
      for (int c = 0; c < 3; ++c) ref.centroid[c] += ref.corners[v * 3 + c] / double(n * 3);
    DemMesh item{ref.fix_id, mesh->isMoving(), {}};
    if (rank == 0) item.corners = ref.corners;
    out.push_back(std::move(item));
    meshes_.push_back(std::move(ref));
  }
  return out;
}

std::vector<MeshPose> MeshWalls::poses(MPI_Comm world) {
  int rank = 0;
  MPI_Comm_rank(world, &rank);
  auto* modify = lmp_->modify;
  std::vector<double> sums(meshes_.size() * kMoments, 0.0);
  for (std::size_t m = 0; m < meshes_.size(); ++m) {
    const Reference& ref = meshes_[m];
    const int index = modify->find_fix(ref.fix_id.c_str());
    LAMMPS_NS::AbstractMesh* mesh = index < 0 ? nullptr : surface_mesh(modify->fix[index]);
    if (!mesh)
      throw std::runtime_error("fix " + ref.fix_id + " mesh/surface was removed, but the liquid has it as a wall");
    double* s = &sums[m * kMoments];
    const int owned = mesh->sizeLocal();
    // Every mesh/surface style holds a TriMesh, whose inline accessors avoid a virtual call per node.
    LAMMPS_NS::TriMesh* tri = static_cast<LAMMPS_NS::FixMeshSurface*>(modify->fix[index])->triMesh();
    for (int i = 0; i < owned; ++i) {
      const double* p_nodes = &ref.corners[std::size_t(tri->id(i) - ref.min_id) * 9];
      for (int j = 0; j < 3; ++j) {
        double q[3], p[3];
        // About the captured centroid: moments of O(size), not of O(distance from the origin).
        tri->node(i, j, q);
        for (int c = 0; c < 3; ++c) p[c] = p_nodes[j * 3 + c] - ref.centroid[c], q[c] -= ref.centroid[c];
        s[0] += 1.0;
        for (int c = 0; c < 3; ++c) s[1 + c] += p[c], s[4 + c] += q[c];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) s[7 + 3 * a + b] += p[a] * q[b];
        s[16] += p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        s[17] += q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
      }
    }
  }
  std::vector<double> total(sums.size(), 0.0);
  MPI_Reduce(sums.data(), total.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, 0, world);
  std::vector<MeshPose> out;
  if (rank != 0) return out;
  for (std::size_t m = 0; m < meshes_.size(); ++m) {
    const double* s = &total[m * kMoments];
    const double n = std::max(s[0], 1.0);
    const Eigen::Vector3d p_mean = Eigen::Vector3d(s[1], s[2], s[3]) / n, q_mean = Eigen::Vector3d(s[4], s[5], s[6]) / n;
    Eigen::Matrix3d covariance;  // sum (p - p_mean)(q - q_mean)^T
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) covariance(a, b) = s[7 + 3 * a + b] - n * p_mean[a] * q_mean[b];
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d flip = Eigen::Matrix3d::Identity();
    flip(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d rotation = svd.matrixV() * flip * svd.matrixU().transpose();
    const double spread_p = s[16] - n * p_mean.squaredNorm(), spread_q = s[17] - n * q_mean.squaredNorm();
    const double misfit2 = spread_p + spread_q - 2.0 * (rotation * covariance).trace();
    // q - c = R (p - c) + (q_mean - R p_mean) in centroid coordinates, so in the world's:
    const Eigen::Vector3d c(meshes_[m].centroid[0], meshes_[m].centroid[1], meshes_[m].centroid[2]);
    const Eigen::Vector3d translation = c + q_mean - rotation * (p_mean + c);
    MeshPose pose{};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) pose.rotation[3 * a + b] = rotation(a, b);
    for (int a = 0; a < 3; ++a) pose.translation[a] = translation[a];
    pose.rms_misfit = std::sqrt(std::max(misfit2, 0.0) / n);
    pose.size = std::sqrt(std::max(spread_p, 0.0) / n);
    out.push_back(pose);
  }
  return out;
}

}  // namespace sphdem::liggghts
