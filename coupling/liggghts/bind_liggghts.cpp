// Python module sphdem.liggghts._liggghts: a LIGGGHTS instance in this process (MPI_COMM_WORLD; import
// mpi4py first so MPI is initialised), our styles registered in it, the liquid factory that
// `fix sphdem/coupling` calls, and the atoms gathered on rank 0 (for fills and statistics).
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include <mpi.h>

#include "atom.h"
#include "fix_sphdem_coupling.hpp"
#include "input.h"
#include "lammps.h"
#include "sphdem/coupling/step_entry.h"
#include "style_registry.hpp"
#include "update.h"

namespace py = pybind11;
namespace lg = sphdem::liggghts;

namespace {

class Instance {
 public:
  explicit Instance(std::vector<std::string> args) {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) throw std::runtime_error("MPI is not initialised: import mpi4py.MPI before sphdem.liggghts");
    args.insert(args.begin(), "liggghts");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    lmp_ = new LAMMPS_NS::LAMMPS(int(argv.size()), argv.data(), MPI_COMM_WORLD);
    lg::register_styles(lmp_);
  }
  ~Instance() { close(); }

  void close() {
    delete lmp_;
    lmp_ = nullptr;
  }
  LAMMPS_NS::LAMMPS* get() const {
    if (!lmp_) throw std::runtime_error("the LIGGGHTS instance is closed");
    return lmp_;
  }
  void command(const std::string& line) { get()->input->one(line.c_str()); }
  void file(const std::string& path) { get()->input->file(path.c_str()); }
  double time() const { return get()->update->get_cur_time(); }
  long long step() const { return get()->update->ntimestep; }
  long long natoms() const { return get()->atom->natoms; }

  // Rank 0: (N, 8) tag x y z vx vy vz radius of every atom, ascending tag; other ranks: None.
  py::object gather_atoms() const {
    auto* atom = get()->atom;
    int rank = 0, ranks = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    std::vector<double> mine;
    mine.reserve(std::size_t(atom->nlocal) * 8);
    for (int i = 0; i < atom->nlocal; ++i)
      mine.insert(mine.end(), {double(atom->tag[i]), atom->x[i][0], atom->x[i][1], atom->x[i][2],
                               atom->v[i][0], atom->v[i][1], atom->v[i][2], atom->radius ? atom->radius[i] : 0.0});
    int count = int(mine.size());
    std::vector<int> counts(ranks), displs(ranks, 0);
    MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::vector<double> all;
    if (rank == 0) {
      for (int r = 1; r < ranks; ++r) displs[r] = displs[r - 1] + counts[r - 1];
      all.resize(displs.back() + counts.back());
    }
    MPI_Gatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
                MPI_COMM_WORLD);
    if (rank != 0) return py::none();
    const py::ssize_t n = py::ssize_t(all.size() / 8);
    std::vector<py::ssize_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return all[a * 8] < all[b * 8]; });
    py::array_t<double> out({n, py::ssize_t(8)});
    auto o = out.mutable_unchecked<2>();
    for (py::ssize_t k = 0; k < n; ++k)
      for (int c = 0; c < 8; ++c) o(k, c) = all[order[k] * 8 + c];
    return std::move(out);
  }

 private:
  LAMMPS_NS::LAMMPS* lmp_ = nullptr;
};

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The C entry a liquid publishes as `step_entry` (a capsule, or None while Python must take every step);
// read again after each Python visit, and kept alive by holding the capsule.
struct StepEntry {
  py::object capsule = py::none();
  const sphdem_step_entry* entry = nullptr;
  void refresh(const py::object& liquid) {
    py::object now = py::getattr(liquid, "step_entry", py::none());
    if (now.is(capsule)) return;
    capsule = now;
    entry = nullptr;
    if (now.is_none()) return;
    auto* e = static_cast<const sphdem_step_entry*>(PyCapsule_GetPointer(now.ptr(), SPHDEM_STEP_ENTRY_CAPSULE));
    if (!e) throw py::error_already_set();
    if (e->version != SPHDEM_STEP_ENTRY_VERSION)
      throw std::runtime_error("the liquid's step entry has version " + std::to_string(e->version) + ", this "
                               "module knows " + std::to_string(SPHDEM_STEP_ENTRY_VERSION) + ": rebuild both");
    entry = e;
  }
};

}  // namespace

PYBIND11_MODULE(_liggghts, m) {
  m.doc() = "LIGGGHTS 3.8 in this process, with the sphdem/coupling fix style";
  py::register_exception<lg::LiggghtsError>(m, "LiggghtsError", PyExc_RuntimeError);

  py::class_<Instance>(m, "Instance")
      .def(py::init<std::vector<std::string>>(), py::arg("args"),
           "command-line arguments without the program name, e.g. ['-log', 'none', '-screen', 'file']")
      .def("command", &Instance::command, py::arg("line"))
      .def("file", &Instance::file, py::arg("path"))
      .def("close", &Instance::close)
      .def_property_readonly("time", &Instance::time, "simulated time [s]")
      .def_property_readonly("step", &Instance::step)
      .def_property_readonly("natoms", &Instance::natoms)
      .def("gather_atoms", &Instance::gather_atoms,
           "rank 0: (N, 8) tag x y z vx vy vz radius [SI], ascending tag; other ranks: None (collective)");

  m.def("set_liquid_factory",
        [](py::function factory) {
          // The factory returns a liquid object: liquid.exchange(bodies (n, 10), advance, dt, mesh_poses (k, 14))
          // -> forces (n, 3), with bodies x y z vx vy vz radius and the DEM's own force on the atom this step
          // (fx fy fz) [SI]; and, if liquid.wants_dem_meshes, liquid.receive_dem_meshes([{"fix_id", "moving",
          // "corners" (m, 3, 3) [m]}, ...]) once before the first exchange.
          lg::set_liquid_factory([factory](const std::string& id, const std::vector<std::string>& args) {
            py::object liquid = factory(id, args);
            lg::Liquid out;
            out.wants_meshes = py::hasattr(liquid, "wants_dem_meshes") && liquid.attr("wants_dem_meshes").cast<bool>();
            py::object exchange = liquid.attr("exchange");
            auto entry = std::make_shared<StepEntry>();
            out.exchange = [liquid, exchange, entry](const double* bodies, int n, bool advance, double dt,
                                                     const double* poses, int n_meshes, double* forces) {
              // Between two Python visits the liquid takes the step in C++, through the entry it published
              // at the last visit (step_entry.h); 0: Python is due, -1: the liquid raises the loop's error.
              if (advance && entry->entry) {
                const int taken = entry->entry->step(entry->entry->context, bodies, n, 10, dt, forces);
                if (taken == 1) return;
                if (taken < 0) {
                  liquid.attr("raise_step_loop_error")();
                  throw std::runtime_error("the liquid's step loop failed and raised nothing");
                }
              }
              // Copies (no base object): the fix reuses its buffers, and the liquid keeps the arrays.
              py::array_t<double> spheres({py::ssize_t(n), py::ssize_t(10)}, bodies);
              py::array_t<double> mesh_poses({py::ssize_t(n_meshes), py::ssize_t(lg::kMeshPose)}, poses);
              Array result = exchange(spheres, advance, dt, mesh_poses);
              if (result.ndim() != 2 || result.shape(0) != n || result.shape(1) != 3)
                throw std::runtime_error("the liquid's exchange must return an (n, 3) array of forces [N]");
              std::copy_n(result.data(), std::size_t(n) * 3, forces);
              entry->refresh(liquid);
            };
            if (out.wants_meshes) {
              py::object receive = liquid.attr("receive_dem_meshes");
              out.receive_meshes = [receive](const std::vector<lg::DemMesh>& meshes) {
                py::list items;
                for (const auto& mesh : meshes) {
                  py::dict d;
                  d["fix_id"] = mesh.fix_id;
                  d["moving"] = mesh.moving;
                  d["corners"] = py::array_t<double>({py::ssize_t(mesh.corners.size() / 9), py::ssize_t(3),
                                                      py::ssize_t(3)}, mesh.corners.data());
                  items.append(d);
                }
                receive(items);
              };
            }
            return out;
          });
        },
        py::arg("factory"), "factory(fix_id, [key, value, ...]) -> liquid (see the comment in bind_liggghts.cpp)");
  m.def("clear_liquid_factory", [] { lg::set_liquid_factory(nullptr); });
  m.def("exchange_timings", [](const std::string& fix_id) {
    const auto t = lg::exchange_timings(fix_id);
    py::dict d;
    d["steps"] = t.steps;
    d["spheres"] = t.spheres;
    d["gather_s"] = t.gather_s;
    d["liquid_s"] = t.liquid_s;
    d["wait_s"] = t.wait_s;
    d["mesh_s"] = t.mesh_s;
    return d;
  });
}
