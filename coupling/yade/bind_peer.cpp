// Python binding of the FoamCoupling peer (module sphdem.yade._yade_peer), so that the fluid program
// can be a Python script driving the SPH engine, with the MPI protocol itself in C++.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "foam_coupling_peer.hpp"

namespace py = pybind11;
using sphdem::yade::CoupledBodies;
using sphdem::yade::FoamCouplingPeer;

PYBIND11_MODULE(_yade_peer, m) {
  m.doc() = "Fluid side of YADE's FoamCoupling serial point-mode protocol";
  py::register_exception<sphdem::yade::CouplingError>(m, "CouplingError", PyExc_RuntimeError);

  py::class_<FoamCouplingPeer>(m, "FoamCouplingPeer")
      .def(py::init([](double silence_timeout_s, double startup_timeout_s, bool verbose) {
             sphdem::yade::PeerOptions options;
             options.startup_timeout_s = startup_timeout_s;
             options.verbose = verbose;
             return new FoamCouplingPeer(nullptr, nullptr, silence_timeout_s, options);
           }),
           py::arg("silence_timeout_s") = 30.0, py::arg("startup_timeout_s") = 0.0, py::arg("verbose") = true)
      .def("receive_bodies",
           [](FoamCouplingPeer& peer) -> py::object {
             CoupledBodies bodies;
             bool more;
             {
               py::gil_scoped_release release;
               more = peer.receive_bodies(bodies);
             }
             if (!more) return py::none();
             const py::ssize_t n = bodies.count();
             py::array_t<double> out({n, py::ssize_t(sphdem::yade::kStateStride)});
             std::copy(bodies.state.begin(), bodies.state.end(), out.mutable_data());
             return std::move(out);
           },
           "(n, 10) array x y z vx vy vz wx wy wz radius, or None when YADE terminates")
      .def("send_forces",
           [](FoamCouplingPeer& peer, py::array_t<double, py::array::c_style | py::array::forcecast> f6) {
             if (f6.ndim() != 2 || f6.shape(1) != sphdem::yade::kForceStride)
               throw std::invalid_argument("send_forces expects an (n, 6) array Fx Fy Fz Tx Ty Tz [N, N m]");
             py::gil_scoped_release release;
             peer.send_forces(f6.data(), int(f6.shape(0)));
           })
      .def("exchange_time_step",
           [](FoamCouplingPeer& peer, double fluid_dt) {
             py::gil_scoped_release release;
             return peer.exchange_time_step(fluid_dt);
           },
           py::arg("fluid_dt_s"), "send the fluid dt, return YADE's dt [s]")
      .def("abort", &FoamCouplingPeer::abort, py::arg("why"), py::arg("code") = 2)
      .def_property_readonly("data_exchange_interval", &FoamCouplingPeer::data_exchange_interval)
      .def_property_readonly("fluid_rank", &FoamCouplingPeer::fluid_rank)
      .def_property_readonly("fluid_size", &FoamCouplingPeer::fluid_size)
      .def("stats", [](const FoamCouplingPeer& peer) {
        const auto& s = peer.stats();
        py::dict d;
        d["exchanges"] = s.exchanges;
        d["body_exchanges"] = s.body_exchanges;
        d["wait_s"] = s.wait_s;
        d["comm_s"] = s.comm_s();
        d["bcast_s"] = s.bcast_s;
        d["claim_s"] = s.claim_s;
        d["forces_s"] = s.forces_s;
        d["dt_s"] = s.dt_s;
        d["us_per_body_exchange"] = s.us_per_body_exchange();
        d["summary"] = s.summary();
        return d;
      });
}
