// Python binding of the SPH-DEM coupling, compiled into the sphdem._core module (bindings.cpp calls
// bind_coupling(m) after it has bound Domain, FluidModel and Simulation). No physics here.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/eigen.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>

#include "sphdem/coupling/coupled_step.hpp"
#include "sphdem/coupling/coupled_step_loop.hpp"
#include "sphdem/coupling/darcy.hpp"
#include "sphdem/coupling/sph_dem_coupling.hpp"
#include "sphdem/coupling/sphere_volume_kernel.hpp"
#include "sphdem/errors.hpp"
#include "sphdem/external_term.hpp"
#include "sphdem/simulation.hpp"

namespace py = pybind11;

namespace sphdem::coupling {

namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

py::array_t<double> copy_rows(const std::vector<double>& data, std::size_t cols) {
  const auto rows = py::ssize_t(cols ? data.size() / cols : 0), width = py::ssize_t(cols);
  py::array_t<double> out = cols == 1 ? py::array_t<double>({rows}) : py::array_t<double>({rows, width});
  std::copy(data.begin(), data.end(), out.mutable_data());
  return out;
}

void check_rows(const DoubleArray& a, std::size_t rows, std::size_t cols, const char* name) {
  const bool ok = cols == 1 ? (a.ndim() == 1 && std::size_t(a.shape(0)) == rows)
                            : (a.ndim() == 2 && std::size_t(a.shape(0)) == rows && std::size_t(a.shape(1)) == cols);
  if (!ok) {
    std::string shape = "(";
    for (py::ssize_t k = 0; k < a.ndim(); ++k) shape += (k ? ", " : "") + std::to_string(a.shape(k));
    shape += a.ndim() == 1 ? ",)" : ")";
    throw ParameterError(std::string("array '") + name + "' has shape " + shape + ", expected (" +
                         std::to_string(rows) + (cols == 1 ? ",)" : ", " + std::to_string(cols) + ")"));
  }
}

}  // namespace

void bind_coupling(py::module_& m) {
  m.def("solid_fraction", &solid_fraction, py::arg("liquid_part"), py::arg("solid_part"),
        "eq 20: Phi = solid / (liquid + solid) of two kernel sums [kg/m^3]; 0 without solid part");
  m.def("darcy_lambda", &darcy_lambda, py::arg("phi"), py::arg("darcy_constant"), py::arg("radius"),
        "eq 19: 1 + C Phi^2 / ((1 - Phi)^3 R^2), Phi clamped to [0, 1 - 1e-6]; C [m^2], R [m]");
  m.def("drag_correction", &drag_correction, py::arg("phi"), py::arg("viscous_multiplier"),
        py::arg("kozeny_carman_multiplier"),
        "F_hat(Phi) = k_visc (1-Phi)^2 (1 + 1.5 sqrt(Phi)) + c_KC 10 Phi/(1-Phi)^2 of the default drag law");
  m.def("relaxation_factor", &relaxation_factor, py::arg("x"),
        "(1 - exp(-x)) / x: the factor on a sphere's drag coefficient that makes an explicit DEM step of "
        "x = K dt / M the exact exponential relaxation");
  m.def("sphere_drag_coefficient", &sphere_drag_coefficient, py::arg("liquid_density"), py::arg("nu"),
        py::arg("radius"), py::arg("phi"), py::arg("viscous_multiplier"), py::arg("kozeny_carman_multiplier"),
        "K = 6 pi rho nu R (1 - Phi) F_hat(Phi) [kg/s] of the default drag law");
  py::enum_<DragLaw>(m, "DragLaw", "liquid-sphere drag law of the coupling")
      .value("kozeny_carman", DragLaw::kozeny_carman)
      .value("paper", DragLaw::paper);
  m.def(
      "sphere_volume_kernel",
      [](double r, double radius, double h) {
        double B, dB, mm, dm;
        SphereVolumeKernel::exact(r, radius, h, B, dB, mm, dm);
        return py::make_tuple(B, dB, mm, dm);
      },
      py::arg("r"), py::arg("radius"), py::arg("smoothing_length"),
      "(B, dB/dr [1/m], m [m], dm/dr) of the cubic spline convolved with a ball of this radius at distance r "
      "> 0 [m] from its centre (sphere_volume_kernel.hpp)");
  py::enum_<SphereModel>(m, "SphereModel", "how a sphere enters the liquid's kernel sums (sphere_volume_kernel.hpp)")
      .value("finite_volume", SphereModel::finite_volume)
      .value("point", SphereModel::point);
  m.def("liquid_equivalent_mass", &liquid_equivalent_mass, py::arg("liquid_rest_density"), py::arg("radius"),
        "eq 15 mass of a sphere: rho_l0 (4/3) pi R^3 [kg]");

  py::class_<CouplingParameters>(m, "CouplingParameters", "SPH-DEM coupling parameters (SI)")
      .def(py::init<>())
      .def_static("from_fluid", &CouplingParameters::from_fluid, py::arg("fluid"),
                  "rho0, c0, nu, h and the pressure clamp of a FluidModel; C = 0, k_visc = 1")
      .def_readwrite("liquid_rest_density", &CouplingParameters::liquid_rest_density, "rho_l0 [kg/m^3]")
      .def_readwrite("sound_speed", &CouplingParameters::sound_speed, "c0 [m/s] (Tait law of the solids' pressure)")
      .def_readwrite("kinematic_viscosity", &CouplingParameters::kinematic_viscosity, "nu [m^2/s]")
      .def_readwrite("smoothing_length", &CouplingParameters::smoothing_length, "h [m]")
      .def_readwrite("drag_law", &CouplingParameters::drag_law, "DragLaw (default kozeny_carman)")
      .def_readwrite("sphere_model", &CouplingParameters::sphere_model, "SphereModel (default finite_volume)")
      .def_readwrite("darcy_constant", &CouplingParameters::darcy_constant, "C [m^2] of eq 19 (paper law)")
      .def_readwrite("viscous_multiplier", &CouplingParameters::viscous_multiplier, "k_visc [-]")
      .def_readwrite("kozeny_carman_multiplier", &CouplingParameters::kozeny_carman_multiplier,
                     "c_KC [-] of the default drag law (1 = Kozeny-Carman)")
      .def_readwrite("clamp_negative_pressure", &CouplingParameters::clamp_negative_pressure)
      .def("validate", &CouplingParameters::validate);

  py::class_<SphDemCoupling, ExternalTerm, std::shared_ptr<SphDemCoupling>>(
      m, "SphDemCoupling", "Two-way SPH-DEM coupling (Zhu, Wu & Yin 2021, eqs 6, 7, 15, 18-20)")
      .def(py::init([](const CouplingParameters& p, std::optional<Domain> domain) {
             return std::make_shared<SphDemCoupling>(p, domain.value_or(Domain{}));
           }),
           py::arg("parameters"), py::arg("domain") = py::none(),
           "domain: the Simulation's Domain (needed for periodic axes); attach() sets it itself")
      .def("set_spheres",
           [](SphDemCoupling& c, DoubleArray position, DoubleArray velocity, DoubleArray radius,
              std::optional<DoubleArray> mass) {
             if (radius.ndim() != 1) throw ParameterError("array 'radius' must be 1-D (n,)");
             const std::size_t n = std::size_t(radius.shape(0));
             check_rows(position, n, 3, "position");
             check_rows(velocity, n, 3, "velocity");
             if (mass) check_rows(*mass, n, 1, "mass");
             c.set_spheres(position.data(), velocity.data(), radius.data(), n, mass ? mass->data() : nullptr);
           },
           py::arg("position"), py::arg("velocity"), py::arg("radius"), py::arg("mass") = py::none(),
           "the spheres of this step: position (n,3) [m], velocity (n,3) [m/s], radius (n,) [m], DEM mass "
           "(n,) [kg] or None (0 or inf: not moved by the DEM)")
      .def("set_dem_time_step", &SphDemCoupling::set_dem_time_step, py::arg("dt"),
           "DEM step [s] over which the DEM integrates the drag; with the masses it sets the relaxation factor "
           "(0: none)")
      .def_property_readonly("dem_time_step", &SphDemCoupling::dem_time_step)
      .def("set_sphere_other_forces",
           [](SphDemCoupling& c, std::optional<DoubleArray> force) {
             if (!force) return c.set_sphere_other_forces(nullptr, 0);
             check_rows(*force, c.sphere_count(), 3, "force");
             c.set_sphere_other_forces(force->data(), c.sphere_count());
           },
           py::arg("force"),
           "the DEM's other forces on the spheres this step (n,3) [N] (weight, contacts), or None; with the "
           "masses and the DEM step, the sphere gets -(1 - phi) of them through the drag (call after set_spheres)")
      .def("attach",
           [](std::shared_ptr<SphDemCoupling> c, Simulation& sim) {
             c->set_domain(sim.config().domain);
             py::gil_scoped_release release;
             sim.add_external_term(c);
           },
           py::arg("simulation"),
           "takes the Simulation's domain and adds this term to it (same as "
           "sim.add_external_term(self) with domain=sim's domain); recomputes the rates")
      .def("set_domain", &SphDemCoupling::set_domain, py::arg("domain"))
      .def_property_readonly("domain", &SphDemCoupling::domain)
      .def_property_readonly("parameters", &SphDemCoupling::parameters)
      .def_property_readonly("sphere_count", &SphDemCoupling::sphere_count)
      .def_property_readonly("pair_count", &SphDemCoupling::pair_count,
                             "liquid-sphere pairs within reach (2h; R + 2h for finite_volume) at the last evaluation")
      .def_property_readonly("sphere_forces", [](const SphDemCoupling& c) { return copy_rows(c.sphere_forces(), 3); },
                             "force of the liquid on each sphere [N], (n,3) copy")
      .def_property_readonly("solid_fraction", [](const SphDemCoupling& c) { return copy_rows(c.solid_fraction(), 1); },
                             "Phi of eq 20 per particle [-], (N,) copy; 0 away from spheres")
      .def_property_readonly("sphere_pressure", [](const SphDemCoupling& c) { return copy_rows(c.sphere_pressure(), 1); },
                             "P_s [Pa], (n,) copy: the liquid's pressure at the sphere centre (finite_volume: "
                             "linear fit to the liquid neighbours; point: their Shepard average)")
      .def_property_readonly("sphere_pressure_gradient",
                             [](const SphDemCoupling& c) { return copy_rows(c.sphere_pressure_gradient(), 3); },
                             "G_s [Pa/m], (n,3) copy: the liquid's pressure gradient at the sphere "
                             "(finite_volume; 0 for point)")
      .def_property_readonly("sphere_density", [](const SphDemCoupling& c) { return copy_rows(c.sphere_density(), 1); },
                             "rho_s = inverse Tait of P_s [kg/m^3], (n,) copy")
      .def_property_readonly("explicit_drag_limit", &SphDemCoupling::explicit_drag_limit,
                             "0.5 / max sum |drag rate| [s]: the step an explicit drag would need (inf without "
                             "pairs), also when the drag is implicit")
      .def_property_readonly("sphere_drag_coefficients",
                             [](const SphDemCoupling& c) { return copy_rows(c.sphere_drag_coefficients(), 1); },
                             "drag coefficient K of each sphere [kg/s], (n,) copy: its drag is K (u - U) in a "
                             "uniform liquid, relaxation factor included; an explicit DEM step dt is stable "
                             "for K dt / m_sphere < 2 (always, with the factor)")
      .def_property_readonly("sphere_solid_fraction",
                             [](const SphDemCoupling& c) { return copy_rows(c.sphere_solid_fraction(), 1); },
                             "Phi_s of each sphere: eq 20's Phi of its liquid neighbours, kernel-weighted (default "
                             "drag law; 0 with the paper's), (n,) copy")
      .def_property_readonly("sphere_relaxation",
                             [](const SphDemCoupling& c) { return copy_rows(c.sphere_relaxation(), 1); },
                             "relaxation factor (1 - exp(-x))/x of each sphere's drag, x = K dt / M (1 without "
                             "masses or DEM step), (n,) copy");

  m.def(
      "rows_near_liquid",
      [](Simulation& sim, DoubleArray rows, double reach) {
        if (rows.ndim() != 2 || rows.shape(1) < 3) throw ParameterError("array 'rows' must be (n, >= 3): x y z first");
        std::vector<std::size_t> inside;
        rows_near_liquid(sim.particles(), rows.data(), std::size_t(rows.shape(0)), std::size_t(rows.shape(1)), reach,
                         inside);
        py::array_t<std::int64_t> out(py::ssize_t(inside.size()));
        std::copy(inside.begin(), inside.end(), out.mutable_data());
        return out;
      },
      py::arg("simulation"), py::arg("rows"), py::arg("reach"),
      "indices of the rows (n, >= 3; x y z [m] first) within `reach` [m] of the bounding box of the simulation's "
      "liquid (kind 0) on every axis; none without liquid (the coupled loop's Python path; CoupledStepper does "
      "the same)");

  py::class_<CoupledStepper>(m, "CoupledStepper",
                             "one coupled DEM step of the liquid in C++ (sub-steps, turning walls, spheres in "
                             "reach, averaged forces): sphdem/coupling/coupled_liquid.py's per-step path")
      .def(py::init([](Simulation& sim, std::shared_ptr<SphDemCoupling> coupling, double courant_ratio, double reach,
                       bool add_radius_to_reach, bool periodic, bool fixed, double release_time) {
             CoupledStepOptions o;
             o.courant_ratio = courant_ratio, o.reach = reach, o.add_radius_to_reach = add_radius_to_reach;
             o.periodic = periodic, o.fixed = fixed, o.release_time = release_time;
             return std::make_unique<CoupledStepper>(sim, std::move(coupling), o);
           }),
           py::arg("simulation"), py::arg("coupling"), py::arg("courant_ratio"), py::arg("reach"),
           py::arg("add_radius_to_reach"), py::arg("periodic"), py::arg("fixed"), py::arg("release_time"),
           py::keep_alive<1, 2>(), py::keep_alive<1, 3>(),
           "reach: the kernel support 2h [m] (add_radius_to_reach: plus the largest sphere radius, finite-volume "
           "spheres); fixed / release_time [s]: the solids are held (no masses handed to the coupling)")
      .def("add_turning_wall",
           [](CoupledStepper& st, std::size_t index, const WallPrimitive& wall, const Eigen::Vector3d& arm,
              const Eigen::Matrix3d& axes, const Eigen::Vector3d& pivot, const Eigen::Vector3d& axis, double omega,
              double ramp_time, double start_time, std::optional<double> stop_time, double initial_angle,
              double angle0) {
             TurningWall w;
             w.index = index, w.wall = wall, w.pivot = pivot, w.axis = axis, w.angle0 = angle0;
             w.arm = arm, w.wall.point = pivot + arm, w.wall.axes = axes;
             w.schedule = TurnSchedule{omega, ramp_time, start_time,
                                       stop_time.value_or(std::numeric_limits<double>::infinity()), initial_angle};
             st.add_turning_wall(w);
           },
           py::arg("index"), py::arg("wall"), py::arg("arm"), py::arg("axes"), py::arg("pivot"), py::arg("axis"),
           py::arg("omega"), py::arg("ramp_time"),
           py::arg("start_time"), py::arg("stop_time"), py::arg("initial_angle"), py::arg("angle0"),
           "a wall (engine index; its primitive, whose pose at the schedule's angle angle0 [rad] is its centre "
           "pivot + arm [m] and axes (columns)) turning about the unit axis "
           "through pivot [m] on the schedule omega [rad/s], ramp_time, start_time, stop_time (None: never) [s], "
           "initial_angle [rad] (sphdem.scene.rotation_schedule.BladeSchedule)")
      .def_property_readonly("turning_walls", &CoupledStepper::turning_walls)
      .def_property_readonly("selected",
                             [](const CoupledStepper& st) {
                               const auto& sel = st.selected();
                               py::array_t<std::int64_t> out(py::ssize_t(sel.size()));
                               std::copy(sel.begin(), sel.end(), out.mutable_data());
                               return out;
                             },
                             "indices of the spheres handed to the coupling at the last evaluation, (m,) copy")
      .def("place_walls", &CoupledStepper::place_walls, py::arg("t"), "the turning walls at their pose at time t [s]")
      .def("step",
           [](CoupledStepper& st, DoubleArray start, DoubleArray start_other, DoubleArray end, DoubleArray end_other,
              DoubleArray mass, double dem_dt) {
             if (mass.ndim() != 1) throw ParameterError("array 'mass' must be 1-D (n,)");
             const std::size_t n = std::size_t(mass.shape(0));
             check_rows(start, n, 7, "start");
             check_rows(end, n, 7, "end");
             check_rows(start_other, n, 3, "start_other");
             check_rows(end_other, n, 3, "end_other");
             py::array_t<double> forces({py::ssize_t(n), py::ssize_t(3)});
             const CoupledStepReport r = st.step(start.data(), start_other.data(), end.data(), end_other.data(),
                                                 mass.data(), n, dem_dt, forces.mutable_data());
             py::dict report;
             report["substeps"] = r.substeps;
             report["first_limit"] = r.first_limit;
             report["bound"] = r.bound;
             report["explicit_drag_limit"] = r.explicit_drag_limit;
             report["spheres_in_reach"] = r.spheres_in_reach;
             return py::make_tuple(forces, report);
           },
           py::arg("start"), py::arg("start_other"), py::arg("end"), py::arg("end_other"), py::arg("mass"),
           py::arg("dem_dt"),
           "one DEM step of dem_dt [s]: the spheres (n, 7: x y z vx vy vz R) and the DEM's other forces on them "
           "(n, 3) [N] at its start and end, their masses (n,) [kg]; returns (forces (n, 3) [N] averaged over the "
           "sub-steps, {substeps, first_limit [s], bound, explicit_drag_limit [s], spheres_in_reach})");

  py::class_<CoupledStepLoop>(m, "CoupledStepLoop",
                              "the coupled DEM steps between two Python visits, taken by a DEM backend's adapter "
                              "through a C entry (coupling/include/sphdem/coupling/coupled_step_loop.hpp)")
      .def(py::init<CoupledStepper&>(), py::arg("stepper"), py::keep_alive<1, 2>())
      .def("arm",
           [](CoupledStepLoop& loop, DoubleArray start, DoubleArray start_other, DoubleArray mass, double python_at,
              double diagnostic_at, double progress_in_s, int logged_substeps, const std::string& logged_bound) {
             if (mass.ndim() != 1) throw ParameterError("array 'mass' must be 1-D (n,)");
             const std::size_t n = std::size_t(mass.shape(0));
             check_rows(start, n, CoupledStepLoop::kRow, "start");
             check_rows(start_other, n, 3, "start_other");
             loop.arm(start.data(), start_other.data(), mass.data(), n, python_at, diagnostic_at, progress_in_s,
                      logged_substeps, logged_bound);
           },
           py::arg("start"), py::arg("start_other"), py::arg("mass"), py::arg("python_at"), py::arg("diagnostic_at"),
           py::arg("progress_in_s"), py::arg("logged_substeps"), py::arg("logged_bound"),
           "the next step's start: spheres (n, 7: x y z vx vy vz R), the DEM's other forces on them (n, 3) [N], masses "
           "(n,) [kg]; Python is due from liquid time python_at [s], for a step ending at or after diagnostic_at [s], "
           "or after progress_in_s [s] of wall time; logged_substeps / logged_bound: the log's last sub-step line")
      .def("disarm", &CoupledStepLoop::disarm)
      .def("mark_read", &CoupledStepLoop::mark_read, "disarms and clears the counts of the steps since arm()")
      .def_property_readonly("armed", &CoupledStepLoop::armed)
      .def("step",
           [](CoupledStepLoop& loop, DoubleArray rows, double dem_dt) {
             if (rows.ndim() != 2 || rows.shape(1) != CoupledStepLoop::kStride)
               throw ParameterError("array 'rows' must be (n, 10): x y z vx vy vz R fx fy fz");
             const std::size_t n = std::size_t(rows.shape(0));
             py::array_t<double> forces({py::ssize_t(n), py::ssize_t(3)});
             const int r = loop.step(rows.data(), n, CoupledStepLoop::kStride, dem_dt, forces.mutable_data());
             return py::make_tuple(r, forces);
           },
           py::arg("rows"), py::arg("dem_dt"),
           "what the adapter's C entry does (for tests): (1 taken / 0 Python is due / -1 failed, forces (n, 3) [N])")
      .def_property_readonly("entry",
                             [](const CoupledStepLoop& loop) {
                               return py::capsule(const_cast<sphdem_step_entry*>(loop.entry()),
                                                  SPHDEM_STEP_ENTRY_CAPSULE);
                             },
                             "the C entry (step_entry.h) in a capsule; valid while this object lives")
      .def_property_readonly("bodies", [](const CoupledStepLoop& l) { return copy_rows(l.bodies(), CoupledStepLoop::kRow); },
                             "the spheres at the last step's end (n, 7), copy")
      .def_property_readonly("other_forces", [](const CoupledStepLoop& l) { return copy_rows(l.other_forces(), 3); },
                             "the DEM's other forces on them then (n, 3) [N], copy")
      .def_property_readonly("forces", [](const CoupledStepLoop& l) { return copy_rows(l.forces(), 3); },
                             "the liquid's forces of the last step (n, 3) [N], copy")
      .def_property_readonly("steps", &CoupledStepLoop::steps, "steps taken since arm()")
      .def_property_readonly("substeps", &CoupledStepLoop::substeps, "liquid sub-steps in them")
      .def_property_readonly("last_substeps", &CoupledStepLoop::last_substeps)
      .def_property_readonly("last_dem_dt", &CoupledStepLoop::last_dem_dt)
      .def_property_readonly("explicit_drag_min", &CoupledStepLoop::explicit_drag_min, "[s]")
      .def_property_readonly("seconds", &CoupledStepLoop::seconds, "wall time inside the steps [s]")
      .def_property_readonly("log_events",
                             [](const CoupledStepLoop& l) {
                               py::list out;
                               for (const auto& e : l.log_events())
                                 out.append(py::make_tuple(e.time, e.substeps, e.limit, e.dem_dt, e.bound));
                               return out;
                             },
                             "[(time [s], substeps, limit [s], dem_dt [s], bound)] to log")
      .def_property_readonly("error", &CoupledStepLoop::error)
      .def_property_readonly("error_is_instability", &CoupledStepLoop::error_is_instability);
}

}  // namespace sphdem::coupling
