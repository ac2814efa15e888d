#include "fix_sphdem_coupling.hpp"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <stdexcept>

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "update.h"

namespace sphdem::liggghts {
namespace {

constexpr int kPacked = 11;  // tag x y z vx vy vz radius fx fy fz
constexpr int kBody = 10;    // x y z vx vy vz radius fx fy fz

LiquidFactory& factory() {
  static LiquidFactory f;
  return f;
}

std::map<std::string, ExchangeTimings>& timings() {
  static std::map<std::string, ExchangeTimings> t;
  return t;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void set_liquid_factory(LiquidFactory f) { factory() = std::move(f); }

ExchangeTimings exchange_timings(const std::string& fix_id) {
  auto it = timings().find(fix_id);
  return it == timings().end() ? ExchangeTimings{} : it->second;
}

FixSphdemCoupling::FixSphdemCoupling(LAMMPS_NS::LAMMPS* lmp, int narg, char** arg)
    : LAMMPS_NS::Fix(lmp, narg, arg), fix_id_(arg[0]), mesh_walls_(lmp) {
  MPI_Comm_rank(world, &rank_);
  MPI_Comm_size(world, &ranks_);
  if ((narg - 3) % 2 != 0)
    error->all(FLERR, "fix sphdem/coupling: arguments must be key value pairs (scene FILE out FILE)");
  if (!atom->radius_flag) error->all(FLERR, "fix sphdem/coupling needs per-atom radius (atom_style granular)");
  std::vector<std::string> args(arg + 3, arg + narg);
  // The factory may fail on rank 0 only (a bad scene): every rank must hear of it, or the others would
  // wait in the first exchange for ever.
  int ok = 1;
  std::string why;
  if (rank_ == 0) {
    try {
      if (!factory()) throw std::runtime_error("no liquid factory is registered: run LIGGGHTS input scripts "
                                               "that use sphdem/coupling with `python3 -m sphdem liggghts`");
      liquid_ = factory()(fix_id_, args);
      if (!liquid_.exchange) throw std::runtime_error("the liquid factory returned no exchange");
      wants_meshes_ = liquid_.wants_meshes ? 1 : 0;
    } catch (const std::exception& e) {
      ok = 0;
      why = e.what();
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  MPI_Bcast(&wants_meshes_, 1, MPI_INT, 0, world);
  if (!ok) {
    if (rank_ == 0) throw std::runtime_error("fix sphdem/coupling: " + why);
    throw std::runtime_error("fix sphdem/coupling: the liquid on rank 0 could not be built");
  }
  timings()[fix_id_] = ExchangeTimings{};
}

FixSphdemCoupling::~FixSphdemCoupling() = default;

int FixSphdemCoupling::setmask() { return LAMMPS_NS::FixConst::POST_FORCE; }

void FixSphdemCoupling::init() {
  if (!atom->radius) error->all(FLERR, "fix sphdem/coupling: atoms have no radius");
}

// LIGGGHTS recomputes every force when a run starts: the liquid's forces of its current state are added
// again, without stepping it.
void FixSphdemCoupling::setup(int) {
  if (wants_meshes_ && !meshes_captured_) hand_over_meshes();
  exchange(false);
}

// The meshes as they are at the first run's set-up are the liquid's walls; later runs move them.
void FixSphdemCoupling::hand_over_meshes() {
  meshes_captured_ = true;
  const std::vector<DemMesh> meshes = mesh_walls_.capture(world);
  int status = 0;
  std::string why;
  if (rank_ == 0) {
    try {
      liquid_.receive_meshes(meshes);
    } catch (const std::exception& e) {
      status = 1;
      why = e.what();
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, world);
  if (status != 0) {
    if (rank_ == 0) throw std::runtime_error("fix sphdem/coupling: " + why);
    throw std::runtime_error("the liquid on rank 0 stopped (its message is on rank 0's output)");
  }
}

void FixSphdemCoupling::post_force(int) { exchange(true); }

void FixSphdemCoupling::exchange(bool advance) {
  const auto t0 = std::chrono::steady_clock::now();
  ExchangeTimings& timing = timings()[fix_id_];
  const int nlocal = atom->nlocal;
  const int* mask = atom->mask;
  const int* tag = atom->tag;
  double** x = atom->x;
  double** v = atom->v;
  const double* radius = atom->radius;
  double** f_now = atom->f;
  if (wants_meshes_) {
    const auto t_mesh = std::chrono::steady_clock::now();
    const std::vector<MeshPose> poses = mesh_walls_.poses(world);  // collective; rank 0 gets them
    mesh_poses_.clear();
    for (const MeshPose& p : poses) {
      mesh_poses_.insert(mesh_poses_.end(), p.rotation, p.rotation + 9);
      mesh_poses_.insert(mesh_poses_.end(), p.translation, p.translation + 3);
      mesh_poses_.push_back(p.rms_misfit);
      mesh_poses_.push_back(p.size);
    }
    timing.mesh_s += seconds_since(t_mesh);
  }
  local_.clear();
  for (int i = 0; i < nlocal; ++i)
    if (mask[i] & groupbit) local_.push_back(i);
  packed_.resize(local_.size() * kPacked);
  for (std::size_t j = 0; j < local_.size(); ++j) {
    const int i = local_[j];
    double* p = &packed_[j * kPacked];
    p[0] = double(tag[i]);
    p[1] = x[i][0], p[2] = x[i][1], p[3] = x[i][2];
    p[4] = v[i][0], p[5] = v[i][1], p[6] = v[i][2];
    p[7] = radius[i];
    // The force on the atom so far this step [N]: contacts, walls and gravity (the fixes defined before
    // this one, as run.py's script orders them). The liquid's drag relaxation takes it as the DEM's other
    // forces of the step: exact, where the YADE backend only knows the weight.
    p[8] = f_now[i][0], p[9] = f_now[i][1], p[10] = f_now[i][2];
  }
  const int mine = int(packed_.size());
  counts_.assign(ranks_, 0);
  MPI_Gather(&mine, 1, MPI_INT, counts_.data(), 1, MPI_INT, 0, world);
  int total = 0;
  if (rank_ == 0) {
    displs_.assign(ranks_, 0);
    for (int r = 1; r < ranks_; ++r) displs_[r] = displs_[r - 1] + counts_[r - 1];
    total = displs_.back() + counts_.back();
    gathered_.resize(total);
  }
  MPI_Gatherv(packed_.data(), mine, MPI_DOUBLE, gathered_.data(), counts_.data(), displs_.data(), MPI_DOUBLE,
              0, world);

  int status = 0;
  std::exception_ptr failure;
  double liquid_s = 0.0, wait_s = 0.0;
  const auto t_liquid = std::chrono::steady_clock::now();
  if (rank_ == 0) {
    const int n = total / kPacked;
    // Atoms change places only when LIGGGHTS re-sorts or migrates them: keep the order while the
    // gathered tag sequence is the same as last step's.
    bool same = int(gathered_tags_.size()) == n;
    for (int k = 0; same && k < n; ++k) same = gathered_tags_[k] == gathered_[k * kPacked];
    if (!same) {
      gathered_tags_.resize(n);
      for (int k = 0; k < n; ++k) gathered_tags_[k] = gathered_[k * kPacked];
      order_.resize(n);
      std::iota(order_.begin(), order_.end(), 0);
      std::sort(order_.begin(), order_.end(), [&](int a, int b) { return gathered_tags_[a] < gathered_tags_[b]; });
    }
    // Element loops, not std::copy_n: a library memmove call per 80-byte row cost more than the copy
    // (profiled: a tenth of a 19,440-solid coupled step went to memmove).
    bodies_.resize(std::size_t(n) * kBody);
    for (int k = 0; k < n; ++k) {
      const double* from = &gathered_[std::size_t(order_[k]) * kPacked + 1];
      double* to = &bodies_[std::size_t(k) * kBody];
      for (int c = 0; c < kBody; ++c) to[c] = from[c];
    }
    sorted_forces_.assign(std::size_t(n) * 3, 0.0);
    const auto t_call = std::chrono::steady_clock::now();
    try {
      liquid_.exchange(bodies_.data(), n, advance, update->dt, mesh_poses_.data(),
                       int(mesh_poses_.size() / kMeshPose), sorted_forces_.data());
    } catch (...) {
      failure = std::current_exception();
      status = 1;
    }
    liquid_s = seconds_since(t_call);
    timing.spheres = n;
    gathered_forces_.resize(std::size_t(n) * 3);
    for (int k = 0; k < n; ++k)
      for (int c = 0; c < 3; ++c) gathered_forces_[std::size_t(order_[k]) * 3 + c] = sorted_forces_[std::size_t(k) * 3 + c];
    force_counts_.resize(ranks_);
    force_displs_.resize(ranks_);
    for (int r = 0; r < ranks_; ++r) {
      force_counts_[r] = counts_[r] / kPacked * 3;
      force_displs_[r] = displs_[r] / kPacked * 3;
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, world);
  if (rank_ != 0) wait_s = seconds_since(t_liquid);
  if (status != 0) {
    if (rank_ == 0) std::rethrow_exception(failure);
    throw std::runtime_error("the liquid on rank 0 stopped (its message is on rank 0's output)");
  }
  local_forces_.resize(local_.size() * 3);
  MPI_Scatterv(gathered_forces_.data(), force_counts_.data(), force_displs_.data(), MPI_DOUBLE,
               local_forces_.data(), int(local_forces_.size()), MPI_DOUBLE, 0, world);
  double** f = atom->f;
  for (std::size_t j = 0; j < local_.size(); ++j)
    for (int c = 0; c < 3; ++c) f[local_[j]][c] += local_forces_[j * 3 + c];
  if (advance) ++timing.steps;
  timing.liquid_s += liquid_s;
  timing.wait_s += wait_s;
  timing.gather_s += seconds_since(t0) - liquid_s - wait_s;
}

}  // namespace sphdem::liggghts
