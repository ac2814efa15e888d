// Thin pybind11 binding: configuration structs, the Simulation, and zero-copy numpy views of the
// particle arrays. No physics here.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/eigen.h>

#include "sphdem/cubic_spline_kernel.hpp"
#include "sphdem/errors.hpp"
#include "sphdem/simulation.hpp"

namespace py = pybind11;
using namespace sphdem;
#ifdef SPHDEM_WITH_COUPLING  // set by coupling/CMakeLists.txt when it adds its binding to this module
namespace sphdem::coupling { void bind_coupling(py::module_& m); }  // coupling/python/bind_coupling.cpp
#endif

namespace {

// A numpy view of a std::vector owned by the Simulation; `owner` keeps the Simulation alive.
template <class T>
py::array view(std::vector<T>& data, std::size_t rows, std::size_t cols, py::handle owner) {
  if (cols == 1) return py::array_t<T>({rows}, {sizeof(T)}, data.data(), owner);
  return py::array_t<T>({rows, cols}, {cols * sizeof(T), sizeof(T)}, data.data(), owner);
}

// A property getter giving the zero-copy view of one particle field (`cols` values per particle).
template <class T>
auto array_view(std::vector<T> ParticleArrays::*field, std::size_t cols) {
  return [field, cols](py::object self) {
    auto& p = self.cast<Simulation&>().particles();
    return view(p.*field, p.count, cols, self);
  };
}

template <class T>
std::vector<T> flat(const py::array_t<T, py::array::c_style | py::array::forcecast>& a, std::size_t expected,
                    const char* name) {
  if (std::size_t(a.size()) != expected)
    throw ParameterError(std::string("array '") + name + "' has " + std::to_string(a.size()) +
                         " entries, expected " + std::to_string(expected));
  return std::vector<T>(a.data(), a.data() + a.size());
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "sphdem C++ SPH engine (weakly compressible SPH, Zhu, Wu & Yin 2021)";
  py::register_exception<ParameterError>(m, "ParameterError", PyExc_ValueError);
  py::register_exception<InstabilityError>(m, "InstabilityError", PyExc_RuntimeError);

  m.def("kernel_value", [](double r, double h) { return CubicSplineKernel(h).value(r); }, py::arg("r"), py::arg("h"),
        "Cubic spline W(r, h) of eq 2 [1/m^3]");
  m.def("kernel_derivative", [](double r, double h) { return CubicSplineKernel(h).derivative(r); },
        py::arg("r"), py::arg("h"), "dW/dr [1/m^4]");

  py::class_<FluidModel> fluid_model(m, "FluidModel");
  fluid_model.def(py::init<>())
      .def_readwrite("rest_density", &FluidModel::rest_density, "rho0 [kg/m^3]")
      .def_readwrite("sound_speed", &FluidModel::sound_speed, "c0 [m/s]")
      .def_readwrite("kinematic_viscosity", &FluidModel::kinematic_viscosity, "nu [m^2/s]")
      .def_readwrite("smoothing_length", &FluidModel::smoothing_length, "h [m]")
      .def_readwrite("clamp_negative_pressure", &FluidModel::clamp_negative_pressure);
  // The optional pair terms' parameters come from their table (fluid_model.hpp), and so does their
  // description for the scene schema.
  for (const PairTermParameter& parameter : kPairTermParameters)
    fluid_model.def_readwrite(parameter.name, parameter.member, parameter.description);
  fluid_model.def_static("pair_term_parameters", [] {
    py::list rows;
    const FluidModel defaults;
    for (const PairTermParameter& parameter : kPairTermParameters)
      rows.append(py::dict(py::arg("name") = parameter.name, py::arg("unit") = parameter.unit,
                           py::arg("minimum") = parameter.minimum, py::arg("default") = defaults.*parameter.member,
                           py::arg("description") = parameter.description));
    return rows;
  }, "The optional pair terms' parameters: name (the scene key liquid.<name>), unit, minimum, default, description");

  py::class_<Domain>(m, "Domain")
      .def(py::init<>())
      .def_readwrite("lo", &Domain::lo)
      .def_readwrite("hi", &Domain::hi)
      .def_readwrite("periodic", &Domain::periodic);

  py::class_<WallPrimitive> wall(m, "WallPrimitive");
  py::enum_<WallPrimitive::Shape>(wall, "Shape")
      .value("plane", WallPrimitive::Shape::plane)
      .value("cylinder_inside", WallPrimitive::Shape::cylinder_inside)
      .value("box_outside", WallPrimitive::Shape::box_outside)
      .value("mesh", WallPrimitive::Shape::mesh);
  wall.def(py::init<>())
      .def_readwrite("shape", &WallPrimitive::shape)
      .def_readwrite("point", &WallPrimitive::point)
      .def_readwrite("normal", &WallPrimitive::normal)
      .def_readwrite("radius", &WallPrimitive::radius)
      .def_readwrite("half_size", &WallPrimitive::half_size, "box: half extents along its axes [m]")
      .def_readwrite("axes", &WallPrimitive::axes, "box, mesh: its axes as matrix columns")
      .def_readwrite("mesh", &WallPrimitive::mesh, "mesh: the TriangleMesh (in its own frame)")
      .def_readwrite("velocity", &WallPrimitive::velocity, "[m/s]")
      .def_readwrite("angular_velocity", &WallPrimitive::angular_velocity, "[rad/s] about rotation_centre")
      .def_readwrite("rotation_centre", &WallPrimitive::rotation_centre, "[m]")
      .def("velocity_at", &WallPrimitive::velocity_at, py::arg("x"), "surface velocity at x [m/s]")
      .def_readwrite("name", &WallPrimitive::name)
      .def("signed_distance", [](const WallPrimitive& w, const Eigen::Vector3d& x) {
        Eigen::Vector3d n;
        return w.signed_distance(x, n);
      });

  py::class_<TriangleMesh, std::shared_ptr<TriangleMesh>>(m, "TriangleMesh",
      "A triangle mesh wall surface; the liquid is on the side its triangles face (counter-clockwise seen "
      "from the liquid)")
      .def(py::init([](py::array_t<double, py::array::c_style | py::array::forcecast> vertices,
                       py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> triangles,
                       double sheet_thickness) {
             if (vertices.ndim() != 2 || vertices.shape(1) != 3)
               throw ParameterError("mesh vertices must be an (n, 3) array [m]");
             if (triangles.ndim() != 2 || triangles.shape(1) != 3)
               throw ParameterError("mesh triangles must be an (m, 3) array of vertex indices");
             return std::make_shared<TriangleMesh>(
                 std::vector<double>(vertices.data(), vertices.data() + vertices.size()),
                 std::vector<std::int32_t>(triangles.data(), triangles.data() + triangles.size()), sheet_thickness);
           }),
           py::arg("vertices"), py::arg("triangles"), py::arg("sheet_thickness") = 0.0,
           "sheet_thickness [m]: 0 for a one-sided surface, > 0 for a two-sided plate of that thickness whose "
           "mid-surface the triangles are")
      .def("signed_distances", [](const TriangleMesh& mesh, py::array_t<double, py::array::c_style | py::array::forcecast> points,
                                  double max_distance) {
             if (points.ndim() != 2 || points.shape(1) != 3) throw ParameterError("points must be an (n, 3) array [m]");
             const auto n = std::size_t(points.shape(0));
             py::array_t<double> out(static_cast<py::ssize_t>(n));
             const double* x = points.data();
             double* d = out.mutable_data();
             {
               py::gil_scoped_release release;
#pragma omp parallel for schedule(dynamic, 64)
               for (std::size_t i = 0; i < n; ++i) {
                 Eigen::Vector3d normal;
                 d[i] = mesh.signed_distance(Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]), normal, max_distance);
               }
             }
             return out;
           },
           py::arg("points"), py::arg("max_distance") = std::numeric_limits<double>::infinity(),
           "signed distances [m] (> 0 on the liquid side); beyond max_distance a closed mesh gives +-max_distance")
      .def("contacts", [](const TriangleMesh& mesh, const Eigen::Vector3d& x, double radius) {
             TriangleMesh::Contact touch[8];
             const int n = mesh.contacts(x, radius, touch, 8);
             py::list out;
             for (int c = 0; c < n; ++c) out.append(py::make_tuple(touch[c].gap, Eigen::Vector3d(touch[c].normal)));
             return out;
           },
           py::arg("x"), py::arg("radius"),
           "the separate touches of the surface within radius of x: (gap [m], unit normal into the liquid), "
           "as the spring-dashpot wall law sees them")
      .def_property_readonly("triangle_count", &TriangleMesh::triangle_count)
      .def_property_readonly("closed", &TriangleMesh::closed)
      .def_property_readonly("sheet_thickness", &TriangleMesh::sheet_thickness, "[m]; 0: one-sided")
      .def_property_readonly("enclosed_volume", &TriangleMesh::enclosed_volume, "[m^3], > 0 when the triangles face outwards")
      .def_property_readonly("cell_width", &TriangleMesh::cell_width, "[m]")
      .def_property_readonly("bounds", [](const TriangleMesh& mesh) {
        return std::make_pair(Eigen::Vector3d(mesh.bounds().min()), Eigen::Vector3d(mesh.bounds().max()));
      });

  py::class_<WallContactLaw>(m, "WallContactLaw")
      .def(py::init<>())
      .def_readwrite("stiffness", &WallContactLaw::stiffness, "k_n [N/m]")
      .def_readwrite("damping", &WallContactLaw::damping, "c_n [N s/m]")
      .def_readwrite("contact_radius", &WallContactLaw::contact_radius, "[m]");

  py::class_<TimeStepSettings>(m, "TimeStepSettings")
      .def(py::init<>())
      .def_readwrite("courant", &TimeStepSettings::courant)
      .def_readwrite("courant_max", &TimeStepSettings::courant_max)
      .def_readwrite("viscous_factor", &TimeStepSettings::viscous_factor)
      .def_readwrite("fixed_dt", &TimeStepSettings::fixed_dt, "[s], 0 = automatic")
      .def_readwrite("max_dt", &TimeStepSettings::max_dt, "[s]");

  py::class_<StabilityLimits>(m, "StabilityLimits")
      .def(py::init<>())
      .def_readwrite("max_density_ratio", &StabilityLimits::max_density_ratio)
      .def_readwrite("max_mach", &StabilityLimits::max_mach);

  py::class_<ImplicitViscositySettings>(m, "ImplicitViscositySettings")
      .def(py::init<>())
      .def_readwrite("enabled", &ImplicitViscositySettings::enabled)
      .def_readwrite("tolerance", &ImplicitViscositySettings::tolerance, "relative CG residual")
      .def_readwrite("max_iterations", &ImplicitViscositySettings::max_iterations);

  py::class_<ParticleShiftingSettings>(m, "ParticleShiftingSettings")
      .def(py::init<>())
      .def_readwrite("enabled", &ParticleShiftingSettings::enabled)
      .def_readwrite("coefficient", &ParticleShiftingSettings::coefficient, "A in D = A h U dt [-]")
      .def_readwrite("surface_divergence", &ParticleShiftingSettings::surface_divergence, "div r threshold [-]")
      .def_readwrite("isolated_divergence", &ParticleShiftingSettings::isolated_divergence, "div r threshold [-]")
      .def_readwrite("max_shift_fraction", &ParticleShiftingSettings::max_shift_fraction, "of h per step [-]")
      .def_readwrite("clustering_weight", &ParticleShiftingSettings::clustering_weight, "R of Sun et al. 2017 [-]")
      .def_readwrite("spacing", &ParticleShiftingSettings::spacing, "dx [m]");

  py::enum_<DensityMethod>(m, "DensityMethod")
      .value("summation", DensityMethod::summation)
      .value("continuity", DensityMethod::continuity);

  py::class_<DensitySettings>(m, "DensitySettings")
      .def(py::init<>())
      .def_readwrite("method", &DensitySettings::method, "summation (eq 3) or continuity")
      .def_readwrite("diffusion", &DensitySettings::diffusion, "delta of the density diffusion [-]; 0 = off")
      .def_readwrite("hydrostatic_correction", &DensitySettings::hydrostatic_correction,
                     "Fourtakas et al. 2019: diffuse only the non-hydrostatic density difference");

  py::class_<SimulationConfig>(m, "SimulationConfig")
      .def(py::init<>())
      .def_readwrite("fluid", &SimulationConfig::fluid)
      .def_readwrite("domain", &SimulationConfig::domain)
      .def_readwrite("gravity", &SimulationConfig::gravity, "[m/s^2]")
      .def_readwrite("body_force", &SimulationConfig::body_force, "per unit mass [m/s^2]")
      .def_readwrite("walls", &SimulationConfig::walls)
      .def_readwrite("wall_contact", &SimulationConfig::wall_contact)
      .def_readwrite("time", &SimulationConfig::time)
      .def_readwrite("limits", &SimulationConfig::limits)
      .def_readwrite("neighbour_skin", &SimulationConfig::neighbour_skin, "[m], < 0 = h/4")
      .def_readwrite("implicit_viscosity", &SimulationConfig::implicit_viscosity)
      .def_readwrite("shifting", &SimulationConfig::shifting)
      .def_readwrite("density", &SimulationConfig::density);

  // The core's seam for physics outside it; the coupling's SphDemCoupling derives from it.
  py::class_<ExternalTerm, std::shared_ptr<ExternalTerm>>(m, "ExternalTerm", "Physics outside the SPH core (base class)")
      .def_property_readonly("name", &ExternalTerm::name)
      .def("stable_time_step", &ExternalTerm::stable_time_step, "the term's bound on the step [s] (inf: none)");

  py::class_<Simulation>(m, "Simulation")
      .def(py::init([](py::array_t<double, py::array::c_style | py::array::forcecast> position,
                       py::array_t<double, py::array::c_style | py::array::forcecast> velocity,
                       py::array_t<double, py::array::c_style | py::array::forcecast> mass,
                       py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> kind,
                       py::array_t<std::int64_t, py::array::c_style | py::array::forcecast> ids,
                       SimulationConfig config) {
             const std::size_t n = std::size_t(mass.size());
             ParticleArrays p(n);
             p.position = flat(position, 3 * n, "position");
             p.velocity = flat(velocity, 3 * n, "velocity");
             p.mass = flat(mass, n, "mass");
             p.kind = flat(kind, n, "kind");
             p.id = flat(ids, n, "id");
             py::gil_scoped_release release;
             return new Simulation(std::move(p), std::move(config));
           }),
           py::arg("position"), py::arg("velocity"), py::arg("mass"), py::arg("kind"), py::arg("id"),
           py::arg("config"))
      .def("advance", &Simulation::advance, py::arg("end_time"), py::arg("max_steps"),
           py::call_guard<py::gil_scoped_release>(),
           "Advance to end_time [s] or max_steps steps; returns steps taken")
      .def("step", &Simulation::step, py::call_guard<py::gil_scoped_release>())
      .def("begin_step", &Simulation::begin_step, py::call_guard<py::gil_scoped_release>(),
           "first half of a step: kick and drift the liquid to t + dt")
      .def("end_step", &Simulation::end_step, py::call_guard<py::gil_scoped_release>(),
           "second half: rates at t + dt, kick, invariant checks, next dt")
      .def("refresh_rates", &Simulation::refresh_rates, py::call_guard<py::gil_scoped_release>())
      .def("set_wall", &Simulation::set_wall, py::arg("index"), py::arg("wall"),
           "move wall `index` (same shape): pose and rigid velocity for the next force evaluation")
      .def("rebuild_neighbours", &Simulation::rebuild_neighbours,
           "sort the particles and rebuild the neighbour list now (before writing a checkpoint)")
      .def("restore_clock", &Simulation::restore_clock, py::arg("time"), py::arg("dt"), py::arg("steps"),
           "time [s], next dt [s] and step count of a run restarted from a checkpoint")
      .def_property_readonly("viscous_velocity", [](py::object self) {
        auto& v = self.cast<Simulation&>().viscous_velocity();
        return py::array_t<double>({py::ssize_t(v.size() / 3), py::ssize_t(3)}, v.data(), self);
      }, "velocity shown to the viscous terms (estimate of v(n+1)) [m/s], 3 per particle")
      .def_property_readonly("density_rate", [](py::object self) {
        auto& v = self.cast<Simulation&>().density_rate();
        return py::array_t<double>({py::ssize_t(v.size())}, v.data(), self);
      }, "continuity density: d rho/dt at the last evaluation [kg/m^3/s] per particle (empty with summation)")
      .def("set_time_step", &Simulation::set_time_step, py::arg("dt"),
           "impose the next step [s]; refused above the stable limit")
      .def_property_readonly("config", &Simulation::config, py::return_value_policy::reference_internal)
      .def_property_readonly("time", &Simulation::time)
      .def_property_readonly("dt", &Simulation::dt)
      .def_property_readonly("step_count", &Simulation::step_count)
      .def_property_readonly("shifting_sums", [](const Simulation& s) {
            const auto& v = s.shifting_sums();
            py::array_t<double> out({py::ssize_t(v.size() / 4), py::ssize_t(4)});
            std::copy(v.begin(), v.end(), out.mutable_data());
            return out;
          }, "particle shifting: grad C [1/m] (3) and div r [-] per particle, a copy (empty: shifting off)")
      .def("set_shifting_sums", [](Simulation& s, py::array_t<double, py::array::c_style | py::array::forcecast> a) {
            s.set_shifting_sums(std::vector<double>(a.data(), a.data() + a.size()));
          }, py::arg("sums"), "restore the shifting sums a checkpoint saved (n x 4)")
      .def_property_readonly("neighbour_builds", [](const Simulation& s) { return s.neighbours().builds(); })
      .def("add_external_term", &Simulation::add_external_term, py::arg("term"),
           py::call_guard<py::gil_scoped_release>(), "attach an ExternalTerm (e.g. SphDemCoupling); recomputes the rates")
      .def("stage_seconds", &Simulation::stage_seconds, "accumulated wall time per step stage [s]")
      .def("stable_limit", [](const Simulation& s) {
        std::string which;
        const double dt = s.stable_limit(&which);
        return py::make_tuple(dt, which);
      })
      .def("diagnostics", [](const Simulation& s) {
        const Diagnostics d = s.diagnostics();
        py::dict out;
        out["time"] = d.time;
        out["dt"] = d.dt;
        out["kinetic_energy"] = d.kinetic_energy;
        out["potential_energy"] = d.potential_energy;
        out["max_speed"] = d.max_speed;
        out["max_density_error"] = d.max_density_error;
        out["mean_density_error"] = d.mean_density_error;
        out["neighbours_per_particle"] = d.neighbours_per_particle;
        out["momentum"] = d.momentum;
        out["dt_bound"] = d.dt_bound;
        out["implicit_iterations"] = d.implicit_iterations;
        out["explicit_viscous_limit"] = d.explicit_viscous_limit;
        return out;
      })
      .def_property_readonly("position", array_view(&ParticleArrays::position, 3))
      .def_property_readonly("velocity", array_view(&ParticleArrays::velocity, 3))
      .def_property_readonly("acceleration", array_view(&ParticleArrays::acceleration, 3))
      .def_property_readonly("density", array_view(&ParticleArrays::density, 1))
      .def_property_readonly("pressure", array_view(&ParticleArrays::pressure, 1))
      .def_property_readonly("mass", array_view(&ParticleArrays::mass, 1))
      .def_property_readonly("kind", array_view(&ParticleArrays::kind, 1))
      .def_property_readonly("id", array_view(&ParticleArrays::id, 1));
#ifdef SPHDEM_WITH_COUPLING
  sphdem::coupling::bind_coupling(m);  // SphDemCoupling (needs Domain, FluidModel, ExternalTerm, Simulation bound)
#endif
}
