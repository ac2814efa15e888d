// LIGGGHTS fix style `sphdem/coupling`: hands the spheres of its group to the SPH liquid every step and adds
// the liquid's force on each sphere to LIGGGHTS' force array, in the same step (POST_FORCE: after the contact
// forces f(n+1), before final_integrate turns them into v(n+1)). No SPH or coupling physics here: the liquid
// is an Exchange callback (on MPI rank 0 only), so this file knows LIGGGHTS and nothing else.
//
//   fix ID group-ID sphdem/coupling [key value ...]
//
// The key-value pairs are handed, untouched, to the liquid factory that the front end registered
// (sphdem.liggghts: `scene FILE out FILE`), which builds the liquid on rank 0.
//
// Per step on every rank: the owned atoms of the group are packed (tag, x, v(n+1/2), radius), gathered on
// rank 0 and sorted by tag, so the liquid sees the same sphere order whatever the rank count; rank 0 calls
// the Exchange; the forces go back to the ranks that own the atoms. An exception in the liquid is kept on
// rank 0, every rank learns of it through one broadcast status, and all ranks throw, so a failing liquid
// stops every rank instead of leaving them waiting.
//
// A liquid that wants the run's `fix mesh/surface` meshes as its walls (Liquid::wants_meshes) gets their
// triangles once, at the first run's set-up, and with every exchange their rigid poses (mesh_walls.hpp).
#pragma once
#include <exception>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <mpi.h>

#include "fix.h"
#include "mesh_walls.hpp"

namespace sphdem::liggghts {

// bodies: n rows of x y z vx vy vz radius [m, m/s, m] and the force on the atom so far this step (fx fy fz
// [N]: contacts, walls, gravity) in ascending tag order; forces: n rows Fx Fy Fz [N]
// to fill. advance = false at the set-up of a run: the liquid returns the forces of its current state
// without stepping (LIGGGHTS recomputes all forces at set-up); true: advance the liquid by dt [s] first.
// mesh_poses: n_meshes rows (kMeshPose values each) of the captured meshes' poses at the step's end:
// rotation (9, row-major), translation (3) [m], rms misfit of the rigid fit [m], mesh size [m].
using Exchange = std::function<void(const double* bodies, int n, bool advance, double dt, const double* mesh_poses,
                                    int n_meshes, double* forces)>;
constexpr int kMeshPose = 14;
using MeshReceiver = std::function<void(const std::vector<DemMesh>& meshes)>;
struct Liquid {
  Exchange exchange;
  MeshReceiver receive_meshes;  // called once (rank 0) before the first exchange, if wants_meshes
  bool wants_meshes = false;
};
// Called once on rank 0 when the fix is created: fix ID and its key-value arguments -> the liquid.
using LiquidFactory = std::function<Liquid(const std::string& fix_id, const std::vector<std::string>& args)>;

void set_liquid_factory(LiquidFactory factory);

struct ExchangeTimings {
  long long steps = 0;        // exchanges that advanced the liquid
  long long spheres = 0;      // spheres of the last exchange
  double gather_s = 0.0;      // packing, gathering, sorting, scattering, adding forces [s]
  double liquid_s = 0.0;      // inside the Exchange (rank 0; liquid step + coupling physics) [s]
  double wait_s = 0.0;        // ranks > 0: waiting for rank 0's liquid [s]
  double mesh_s = 0.0;        // fitting the meshes' poses (walls_to_liquid; part of gather_s) [s]
};
// Timings of the fix with this ID on this rank (zeros for an unknown ID).
ExchangeTimings exchange_timings(const std::string& fix_id);

class FixSphdemCoupling : public LAMMPS_NS::Fix {
 public:
  FixSphdemCoupling(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg);
  ~FixSphdemCoupling() override;
  int setmask() override;
  void init() override;
  void setup(int vflag) override;
  void post_force(int vflag) override;

 private:
  void exchange(bool advance);
  void hand_over_meshes();

  std::string fix_id_;
  Liquid liquid_;               // rank 0 only
  int wants_meshes_ = 0;        // every rank (broadcast from rank 0)
  bool meshes_captured_ = false;
  MeshWalls mesh_walls_;
  std::vector<double> mesh_poses_;  // rank 0
  int rank_ = 0, ranks_ = 1;
  std::vector<int> local_;      // owned atoms of the group, in packing order
  std::vector<double> packed_;  // their tag x y z vx vy vz r
  std::vector<double> gathered_tags_;  // rank 0: tags in gathered order at the last sort
  std::vector<double> gathered_, bodies_, sorted_forces_, gathered_forces_, local_forces_;
  std::vector<int> counts_, displs_, force_counts_, force_displs_, order_;
};

}  // namespace sphdem::liggghts
