// The `fix mesh/surface` meshes of a LIGGGHTS run as the liquid's walls (issue 15): their triangles once,
// and each step their rigid pose, so whatever moves them (`fix move/mesh` rotate, linear, wiggle,
// rotate/variable, several stacked) the liquid follows without knowing the motion's parameters.
//
// capture(): every rank sends its owned triangles (by element ID) to every rank, so each holds the whole
// mesh as it was then: the reference pose. poses(): each rank sums, over the nodes of its owned
// triangles, 18 moments of (reference node p, current node q) pairs; one MPI_Reduce brings them to rank
// 0, where the least-squares rigid motion q = R p + t follows (Kabsch: an SVD of their 3x3 covariance)
// together with the rms misfit, which tells a rigid motion (round-off) from a deforming mesh. The cost is
// one pass over the triangles and 18 doubles per mesh of traffic per step, whatever the mesh's size.
#pragma once
#include <string>
#include <vector>

#include <mpi.h>

namespace LAMMPS_NS {
class LAMMPS;
}

namespace sphdem::liggghts {

struct DemMesh {
  std::string fix_id;           // the fix mesh/surface ID
  bool moving = false;          // a move/mesh is registered on it (at capture)
  std::vector<double> corners;  // rank 0: n x 3 corners x 3 coordinates [m], ascending element ID
};

// The rigid pose of a mesh relative to its captured one: x = rotation * x_captured + translation.
struct MeshPose {
  double rotation[9];     // row-major
  double translation[3];  // [m]
  double rms_misfit;      // [m]: rms distance of the nodes from the rigid fit (round-off when rigid)
  double size;            // [m]: rms distance of the captured nodes from their centroid
};

class MeshWalls {
 public:
  explicit MeshWalls(LAMMPS_NS::LAMMPS* lmp) : lmp_(lmp) {}
  // Collective. The meshes of every fix mesh/surface (and its variants), in fix-list order; the
  // corners on rank 0 only. Replaces an earlier capture.
  std::vector<DemMesh> capture(MPI_Comm world);
  // Collective. Rank 0: one pose per captured mesh, in capture order. Throws if a mesh fix is gone.
  std::vector<MeshPose> poses(MPI_Comm world);
  std::size_t size() const { return meshes_.size(); }

 private:
  struct Reference {
    std::string fix_id;
    std::vector<double> corners;  // every rank: n x 9, indexed by element ID - min ID
    int min_id = 0;
    double centroid[3] = {0, 0, 0};
  };
  LAMMPS_NS::LAMMPS* lmp_;
  std::vector<Reference> meshes_;
};

}  // namespace sphdem::liggghts
