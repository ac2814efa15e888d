// C++ unit tests of the SPH-DEM coupling (coupling/): eq 19/20 hand values, eq 15 density, the pair
// forces against a brute-force O(N_liquid x N_spheres) evaluation written out from the paper, action =
// reaction, periodic images, no work for far spheres, thread-count independence, the drag time-step bound
// and parameter errors. Physics-level checks (buoyancy, a run) live in tests/test_coupling_physics.py.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "check.hpp"
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <omp.h>

#include "sphdem/coupling/darcy.hpp"
#include "sphdem/coupling/sph_dem_coupling.hpp"
#include "sphdem/coupling/sphere_volume_kernel.hpp"
#include "sphdem/cubic_spline_kernel.hpp"
#include "sphdem/errors.hpp"
#include "sphdem/tait_eos.hpp"

using namespace sphdem;
using namespace sphdem::coupling;

static bool close(double a, double b, double rel, double abs_floor = 0.0) {
  return std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b)) + abs_floor;
}

// ---------------------------------------------------------------------------------------------
// A scene: liquid on a lattice (plus a layer of boundary particles that must be ignored), spheres.
struct Scene {
  ParticleArrays p;
  std::vector<double> sx, sv, sr;
  Domain domain;
  CouplingParameters params;
};

static Scene make_scene(unsigned seed, bool periodic, double darcy_constant, int n = 8,
                        DragLaw law = DragLaw::paper) {
  Scene sc;
  const double dx = 0.01, h = 1.3 * dx;
  auto& cp = sc.params;
  cp.liquid_rest_density = 1000.0;
  cp.sound_speed = 20.0;
  cp.kinematic_viscosity = 1e-3;
  cp.smoothing_length = h;
  cp.drag_law = law;
  cp.sphere_model = SphereModel::point;  // the brute-force reference below is written for eq 15 as printed
  cp.darcy_constant = darcy_constant;
  cp.viscous_multiplier = 3.08;
  cp.kozeny_carman_multiplier = 0.9;
  cp.clamp_negative_pressure = false;  // exercise negative P_s too
  sc.domain.lo = {0, 0, 0};
  sc.domain.hi = {n * dx, n * dx, (n + 1) * dx};
  sc.domain.periodic = {periodic, periodic, false};

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::size_t liquid = std::size_t(n) * n * n, boundary = std::size_t(n) * n;
  sc.p.resize(liquid + boundary);
  std::size_t k = 0;
  for (int iz = 0; iz <= n; ++iz)  // iz = n: a boundary layer on top
    for (int iy = 0; iy < n; ++iy)
      for (int ix = 0; ix < n; ++ix, ++k) {
        const double pos[3] = {(ix + 0.5) * dx, (iy + 0.5) * dx, (iz + 0.5) * dx};
        for (int a = 0; a < 3; ++a) {
          sc.p.position[3 * k + a] = pos[a] + 0.1 * dx * u(rng);
          sc.p.velocity[3 * k + a] = 0.3 * u(rng);
        }
        sc.p.mass[k] = 1000.0 * dx * dx * dx * (1.0 + 0.05 * u(rng));
        sc.p.kind[k] = std::uint8_t(iz == n ? ParticleKind::boundary : ParticleKind::fluid);
        sc.p.id[k] = std::int64_t(k);
        sc.p.density[k] = 1000.0 * (1.0 + 0.03 * u(rng));  // the core's liquid summation, stand-in
        sc.p.pressure[k] = 2000.0 * u(rng);                  // nonuniform, both signs
      }
  // Four spheres inside (one straddling the periodic x/y faces), one far away.
  const double centres[5][3] = {{0.5 * n * dx, 0.5 * n * dx, 0.5 * n * dx},
                                {0.2 * dx, 0.3 * dx, 0.35 * n * dx},
                                {0.7 * n * dx, 0.25 * n * dx, 0.7 * n * dx},
                                {0.3 * n * dx, 0.75 * n * dx, 0.25 * n * dx},
                                {0.5, 0.5, 3.0}};
  for (int s = 0; s < 5; ++s) {
    for (int a = 0; a < 3; ++a) {
      sc.sx.push_back(centres[s][a] + (s < 4 ? 0.2 * dx * u(rng) : 0.0));
      sc.sv.push_back(0.2 * u(rng));
    }
    sc.sr.push_back(dx * (0.8 + 0.3 * u(rng)));
  }
  return sc;
}

// Straight from the paper (eqs 6, 7, 15, 18-20) with the brief's P_s / rho_s rules, or with the default
// drag law written out from its definition (darcy.hpp), no grid, no cache.
struct Reference {
  std::vector<double> density, phi, acc, force, ps, rhos, K, S;
  double beta_max = 0.0;
};

static Reference reference(const Scene& sc) {
  const auto& p = sc.p;
  const auto& cp = sc.params;
  const CubicSplineKernel kern(cp.smoothing_length);
  TaitEquationOfState eos{cp.liquid_rest_density, cp.sound_speed};
  const std::size_t n = p.count, ns = sc.sr.size();
  Reference r;
  r.density = p.density;
  r.phi.assign(n, 0.0);
  r.acc.assign(3 * n, 0.0);
  r.force.assign(3 * ns, 0.0);
  auto sep = [&](std::size_t i, std::size_t s, double* d) {
    double X[3] = {sc.sx[3 * s], sc.sx[3 * s + 1], sc.sx[3 * s + 2]};
    double r2 = 0;
    for (int a = 0; a < 3; ++a) {
      double v = p.position[3 * i + a] - X[a];
      if (sc.domain.periodic[a]) {
        const double L = sc.domain.length(a);
        v -= L * std::round(v / L);
      }
      d[a] = v;
      r2 += v * v;
    }
    return std::sqrt(r2);
  };
  const double two_h = 2 * cp.smoothing_length;
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    double solid = 0;
    for (std::size_t s = 0; s < ns; ++s) {
      double d[3];
      const double q = sep(i, s, d);
      if (q < two_h) solid += cp.liquid_rest_density * 4.0 / 3.0 * M_PI * std::pow(sc.sr[s], 3) * kern.value(q);
    }
    r.phi[i] = solid > 0 ? solid / (p.density[i] + solid) : 0.0;
    r.density[i] = p.density[i] + solid;
  }
  // Per sphere: its pressure P_s (Shepard average, inverse Tait) and, for the default law, Phi_s = sum w Phi_i /
  // sum w with w = (m_i / rho_i) W_is and K_s = 6 pi rho nu R (1 - Phi_s) F_hat(Phi_s), written out.
  r.ps.assign(ns, 0.0);
  r.rhos.assign(ns, cp.liquid_rest_density);
  r.K.assign(ns, 0.0);
  r.S.assign(ns, 0.0);
  for (std::size_t s = 0; s < ns; ++s) {
    double sw = 0, spw = 0, S = 0, SP = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      double d[3];
      const double q = sep(i, s, d);
      if (q >= two_h) continue;
      sw += kern.value(q);
      spw += kern.value(q) * p.pressure[i];
      const double w = p.mass[i] / r.density[i] * kern.value(q);
      S += w;
      SP += w * r.phi[i];
    }
    if (sw > 0) {
      r.ps[s] = spw / sw;
      if (cp.clamp_negative_pressure) r.ps[s] = std::max(r.ps[s], 0.0);
      r.rhos[s] = eos.density(r.ps[s]);
    }
    if (S <= 0) continue;
    const double P = std::min(SP / S, 1.0 - 1e-6), Q = 1 - P;
    const double f_hat = cp.viscous_multiplier * Q * Q * (1 + 1.5 * std::sqrt(P)) + cp.kozeny_carman_multiplier * 10 * P / (Q * Q);
    r.K[s] = 6 * M_PI * cp.liquid_rest_density * cp.kinematic_viscosity * sc.sr[s] * Q * f_hat;
    r.S[s] = S;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    double beta = 0;
    for (std::size_t s = 0; s < ns; ++s) {
      double d[3];
      const double q = sep(i, s, d);
      if (q >= two_h) continue;
      const double ms = cp.liquid_rest_density * 4.0 / 3.0 * M_PI * std::pow(sc.sr[s], 3);
      const double rho_i = r.density[i];
      double gradW[3];
      for (int a = 0; a < 3; ++a) gradW[a] = kern.derivative(q) * d[a] / q;
      const double phi = std::min(r.phi[i], 1.0 - 1e-6);
      const double lambda = 1 + cp.darcy_constant * phi * phi / (std::pow(1 - phi, 3) * sc.sr[s] * sc.sr[s]);
      const double xdotgrad = d[0] * gradW[0] + d[1] * gradW[1] + d[2] * gradW[2];
      const double h2 = cp.smoothing_length * cp.smoothing_length;
      double cv = cp.viscous_multiplier * lambda * 4 * ms * cp.kinematic_viscosity * xdotgrad /
                  ((rho_i + r.rhos[s]) * (q * q + 0.01 * h2));
      if (cp.drag_law == DragLaw::kozeny_carman) cv = -r.K[s] * kern.value(q) / (rho_i * r.S[s]);
      beta += std::abs(cv);
      for (int a = 0; a < 3; ++a) {
        const double ai = -ms * (p.pressure[i] / (rho_i * rho_i) + r.ps[s] / (r.rhos[s] * r.rhos[s])) * gradW[a] +
                          cv * (p.velocity[3 * i + a] - sc.sv[3 * s + a]);
        r.acc[3 * i + a] += ai;
        r.force[3 * s + a] -= p.mass[i] * ai;
      }
    }
    r.beta_max = std::max(r.beta_max, beta);
  }
  return r;
}

struct Result {
  std::vector<double> density, acc, force, phi, ps, rhos;
  double dt;
  std::size_t pairs;
};

// The core's order: add_density on the liquid summation, (the EOS would run here: the scene's
// pressures stand in), add_acceleration onto a zero acceleration with u_i = the particle velocity.
static Result evaluate(Scene sc) {
  SphDemCoupling c(sc.params, sc.domain);
  c.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size());
  c.add_density(sc.p, sc.p.density.data());
  Result r;
  r.density = sc.p.density;
  r.pairs = c.pair_count();
  r.acc.assign(3 * sc.p.count, 0.0);
  c.add_acceleration(sc.p, sc.p.velocity.data(), r.acc.data());
  r.force = c.sphere_forces();
  r.phi = c.solid_fraction();
  r.ps = c.sphere_pressure();
  r.rhos = c.sphere_density();
  r.dt = c.stable_time_step();
  return r;
}

// ---------------------------------------------------------------------------------------------
static void darcy_hand_values() {
  CHECK(solid_fraction(3.0, 1.0) == 0.25, "Phi(3, 1) = %g", solid_fraction(3.0, 1.0));
  CHECK(solid_fraction(0.0, 0.0) == 0.0 && solid_fraction(2.0, 0.0) == 0.0, "Phi without solid part must be 0");
  CHECK(solid_fraction(0.0, 5.0) == 1.0, "Phi of a pure solid part must be 1");
  // 1 + C Phi^2 / ((1 - Phi)^3 R^2): Phi = 0.5, C = 1e-6, R = 0.5 -> 1 + 1e-6 * 0.25 / (0.125 * 0.25) = 1 + 8e-6
  CHECK(close(darcy_lambda(0.5, 1e-6, 0.5), 1.000008, 1e-15), "lambda(0.5) = %.17g", darcy_lambda(0.5, 1e-6, 0.5));
  // The paper's C = 8.07e-7 with R = 0.5 m at its porous-medium Phi = 0.5236:
  const double phi = 0.5236, expect = 1 + 8.07e-7 * phi * phi / (std::pow(1 - phi, 3) * 0.25);
  CHECK(close(darcy_lambda(phi, 8.07e-7, 0.5), expect, 1e-15), "lambda(0.5236) = %.17g", darcy_lambda(phi, 8.07e-7, 0.5));
  // Clamped near 1: finite, equal to the value at 1 - 1e-6.
  const double at_clamp = darcy_lambda(1.0 - 1e-6, 1e-6, 0.5);
  CHECK(std::isfinite(darcy_lambda(1.0, 1e-6, 0.5)) && darcy_lambda(1.0, 1e-6, 0.5) == at_clamp &&
            darcy_lambda(7.0, 1e-6, 0.5) == at_clamp,
        "lambda must be clamped at Phi = 1 - 1e-6");
  CHECK(close(at_clamp, 1 + 1e-6 * std::pow(1 - 1e-6, 2) / (1e-18 * 0.25), 1e-9), "lambda at clamp %.6g", at_clamp);
  bool unity = true;
  for (double p : {0.0, 0.3, 0.9, 0.999999, 1.0, 2.0}) unity = unity && darcy_lambda(p, 0.0, 0.01) == 1.0;
  CHECK(unity, "lambda must be exactly 1 for C = 0");
  CHECK(darcy_lambda(-0.1, 1e-6, 0.5) == 1.0, "negative Phi clamps to 0");
  CHECK(close(liquid_equivalent_mass(1000.0, 0.5), 1000.0 * 4.0 / 3.0 * M_PI * 0.125, 1e-15),
        "m_s = %.17g", liquid_equivalent_mass(1000.0, 0.5));
}

static bool throws_naming(const CouplingParameters& p, const std::string& name) {
  try {
    SphDemCoupling c(p);
  } catch (const ParameterError& e) {
    return std::string(e.what()).find(name) != std::string::npos;
  }
  return false;
}

static void parameter_errors() {
  CouplingParameters ok;
  ok.liquid_rest_density = 1000;
  ok.sound_speed = 20;
  ok.kinematic_viscosity = 1e-3;
  ok.smoothing_length = 0.013;
  auto bad = [&](auto setter, const char* name) {
    CouplingParameters p = ok;
    setter(p);
    CHECK(throws_naming(p, name), "no ParameterError naming '%s'", name);
  };
  bad([](CouplingParameters& p) { p.liquid_rest_density = 0; }, "liquid_rest_density");
  bad([](CouplingParameters& p) { p.sound_speed = -1; }, "sound_speed");
  bad([](CouplingParameters& p) { p.kinematic_viscosity = -1e-3; }, "kinematic_viscosity");
  bad([](CouplingParameters& p) { p.smoothing_length = std::nan(""); }, "smoothing_length");
  bad([](CouplingParameters& p) { p.darcy_constant = -1; }, "darcy_constant");
  bad([](CouplingParameters& p) { p.viscous_multiplier = std::numeric_limits<double>::infinity(); },
      "viscous_multiplier");
  CHECK(throws_naming(CouplingParameters{}, "liquid_rest_density"), "defaults must be refused (unset liquid)");
  bool threw = false;
  try {
    SphDemCoupling c(ok);
    const double x[3] = {0, 0, 0}, v[3] = {0, 0, 0}, r[1] = {0.0};
    c.set_spheres(x, v, r, 1);
  } catch (const ParameterError& e) {
    threw = std::string(e.what()).find("radius of sphere 0") != std::string::npos;
  }
  CHECK(threw, "radius 0 must raise ParameterError naming the sphere");
  threw = false;
  try {
    Domain d;
    d.hi = {0.04, 1, 1};
    d.periodic = {true, false, false};
    SphDemCoupling c(ok, d);  // 0.04 m < 4h = 0.052 m
  } catch (const ParameterError& e) {
    threw = std::string(e.what()).find("periodic axis 0") != std::string::npos;
  }
  CHECK(threw, "a periodic axis shorter than 4h must be refused");
}

static double max_rel_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double scale = 0, diff = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    scale = std::max(scale, std::abs(b[k]));
    diff = std::max(diff, std::abs(a[k] - b[k]));
  }
  return scale > 0 ? diff / scale : diff;
}

// n = 6 makes the periodic axes 0.06 m: two cells of >= 2h = 0.026 m, each searched once.
static void matches_reference(bool periodic, double darcy_constant, int n = 8, DragLaw law = DragLaw::paper) {
  const Scene sc = make_scene(periodic ? 11u : 5u, periodic, darcy_constant, n, law);
  const Reference ref = reference(sc);
  const Result got = evaluate(sc);
  const std::string tag_s = std::string(periodic ? "periodic" : "open") + " n=" + std::to_string(n) +
                            (law == DragLaw::paper ? " paper" : " kozeny_carman");
  const char* tag = tag_s.c_str();
  CHECK(got.pairs > 50, "%s: only %zu pairs, scene too sparse", tag, got.pairs);
  // eq 15: rho = liquid sum + sum_s m_s W; boundary entries untouched (bitwise).
  bool boundary_same = true;
  for (std::size_t i = 0; i < sc.p.count; ++i)
    if (!sc.p.is_fluid(i)) boundary_same = boundary_same && got.density[i] == sc.p.density[i] && got.phi[i] == 0.0;
  CHECK(boundary_same, "%s: boundary particles must not see the spheres", tag);
  CHECK(max_rel_diff(got.density, ref.density) < 1e-14, "%s: density differs from liquid + m_s W by %.3g", tag,
        max_rel_diff(got.density, ref.density));
  CHECK(max_rel_diff(got.phi, ref.phi) < 1e-13, "%s: Phi differs by %.3g", tag, max_rel_diff(got.phi, ref.phi));
  double phi_max = 0;
  for (double v : got.phi) phi_max = std::max(phi_max, v);
  CHECK(phi_max > 0.05, "%s: max Phi %.3g too small for a meaningful lambda", tag, phi_max);
  CHECK(max_rel_diff(got.ps, ref.ps) < 1e-13 && max_rel_diff(got.rhos, ref.rhos) < 1e-14,
        "%s: sphere P/rho differ (%.3g, %.3g)", tag, max_rel_diff(got.ps, ref.ps), max_rel_diff(got.rhos, ref.rhos));
  CHECK(max_rel_diff(got.acc, ref.acc) < 1e-12, "%s, C = %g: accelerations differ from eqs 6/7/18 by %.3g", tag,
        darcy_constant, max_rel_diff(got.acc, ref.acc));
  CHECK(max_rel_diff(got.force, ref.force) < 1e-12, "%s: sphere forces differ by %.3g", tag,
        max_rel_diff(got.force, ref.force));
  CHECK(close(got.dt, 0.5 / ref.beta_max, 1e-12), "%s: stable dt %.6g, expected 0.5/beta = %.6g", tag, got.dt,
        0.5 / ref.beta_max);
  // The far sphere (index 4): no liquid neighbours -> P_s = 0, rho_s = rho_l0, no force.
  CHECK(got.ps[4] == 0.0 && got.rhos[4] == sc.params.liquid_rest_density && got.force[12] == 0.0 &&
            got.force[13] == 0.0 && got.force[14] == 0.0,
        "%s: a sphere without liquid neighbours must have P_s = 0, rho_s = rho_l0, F = 0", tag);

  // Action = reaction: sum_i m_i a_i + sum_s F_s = 0 to round-off.
  double total[3] = {0, 0, 0}, scale = 0;
  for (std::size_t i = 0; i < sc.p.count; ++i)
    for (int a = 0; a < 3; ++a) {
      total[a] += sc.p.mass[i] * got.acc[3 * i + a];
      scale += std::abs(sc.p.mass[i] * got.acc[3 * i + a]);
    }
  for (std::size_t s = 0; s < sc.sr.size(); ++s)
    for (int a = 0; a < 3; ++a) total[a] += got.force[3 * s + a];
  const double worst = std::max({std::abs(total[0]), std::abs(total[1]), std::abs(total[2])});
  CHECK(scale > 0 && worst < 1e-14 * scale, "%s: momentum not conserved: |sum| = %.3g of scale %.3g", tag, worst,
        scale);
  std::printf("  %s C=%g: %zu pairs, max Phi %.3f, |sum m a + sum F| / sum |m a| = %.2g, dt_drag = %.3g s\n", tag,
              darcy_constant, got.pairs, phi_max, worst / scale, got.dt);
}

// Many spheres at random places (several per cell, some outside the liquid block, some beyond the
// periodic faces) stress the cell search: every pair must be found exactly once.
static void dense_spheres_match_reference() {
  for (bool periodic : {false, true}) {
    Scene sc = make_scene(periodic ? 41u : 43u, periodic, 1e-5);
    std::mt19937 rng(periodic ? 7 : 8);
    std::uniform_real_distribution<double> u(-0.02, 0.1);
    sc.sx.clear();
    sc.sv.clear();
    sc.sr.clear();
    for (int s = 0; s < 400; ++s) {
      for (int a = 0; a < 3; ++a) {
        sc.sx.push_back(u(rng));
        sc.sv.push_back(u(rng));
      }
      sc.sr.push_back(0.002 + 0.05 * std::abs(u(rng)));
    }
    const Reference ref = reference(sc);
    const Result got = evaluate(sc);
    std::size_t expected_pairs = 0;
    for (std::size_t i = 0; i < sc.p.count; ++i)
      if (sc.p.is_fluid(i))
        for (std::size_t s = 0; s < sc.sr.size(); ++s) {
          double r2 = 0;
          for (int a = 0; a < 3; ++a) {
            double d = sc.p.position[3 * i + a] - sc.sx[3 * s + a];
            if (sc.domain.periodic[a]) d -= sc.domain.length(a) * std::round(d / sc.domain.length(a));
            r2 += d * d;
          }
          expected_pairs += r2 < 4 * sc.params.smoothing_length * sc.params.smoothing_length;
        }
    CHECK(got.pairs == expected_pairs, "%s: %zu pairs found, brute force %zu", periodic ? "periodic" : "open",
          got.pairs, expected_pairs);
    CHECK(max_rel_diff(got.density, ref.density) < 1e-13 && max_rel_diff(got.acc, ref.acc) < 1e-11 &&
              max_rel_diff(got.force, ref.force) < 1e-11,
          "%s dense: density %.3g, acc %.3g, force %.3g", periodic ? "periodic" : "open",
          max_rel_diff(got.density, ref.density), max_rel_diff(got.acc, ref.acc), max_rel_diff(got.force, ref.force));
  }
}

static void lambda_is_one_without_darcy() {
  // C = 0 -> the viscous part is eq 7 times k_visc only: equal to the result with a tiny-R-free C, and to
  // the reference with lambda = 1 (checked in matches_reference(C = 0)); here: C > 0 must change it.
  const Result a = evaluate(make_scene(3, false, 0.0));
  const Result b = evaluate(make_scene(3, false, 1e-5));
  CHECK(max_rel_diff(a.acc, b.acc) > 1e-3, "C = 1e-5 m^2 should change the drag (%.3g)", max_rel_diff(a.acc, b.acc));
  CHECK(b.dt < a.dt, "lambda > 1 must tighten the drag bound");
}

static void far_spheres_do_nothing() {
  Scene sc = make_scene(9, false, 1e-5);
  for (std::size_t s = 0; s < sc.sr.size(); ++s) sc.sx[3 * s + 2] += 10.0;  // all far above
  const std::vector<double> before = sc.p.density;
  const Result r = evaluate(sc);
  CHECK(r.pairs == 0, "far spheres found %zu pairs", r.pairs);
  CHECK(r.density == before, "density must be bitwise unchanged with no sphere in range");
  bool zero = true;
  for (double v : r.acc) zero = zero && v == 0.0;
  for (double v : r.force) zero = zero && v == 0.0;
  for (double v : r.phi) zero = zero && v == 0.0;
  CHECK(zero, "no sphere in range: zero acceleration, zero force, zero Phi");
  CHECK(std::isinf(r.dt), "no pairs: no drag bound (dt = %g)", r.dt);

  // No spheres at all.
  SphDemCoupling c(sc.params, sc.domain);
  std::vector<double> acc(3 * sc.p.count, 0.0), rho = sc.p.density;
  c.add_density(sc.p, rho.data());
  c.add_acceleration(sc.p, sc.p.velocity.data(), acc.data());
  CHECK(rho == before && std::all_of(acc.begin(), acc.end(), [](double v) { return v == 0.0; }) &&
            c.sphere_forces().empty() && std::isinf(c.stable_time_step()),
        "no spheres: nothing changes");
}

static void thread_count_independent() {
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const Result one = evaluate(make_scene(21, true, 1e-5));
  omp_set_num_threads(std::max(2, threads));
  const Result many = evaluate(make_scene(21, true, 1e-5));
  omp_set_num_threads(threads);
  CHECK(one.acc == many.acc && one.force == many.force && one.density == many.density,
        "results must be bitwise identical for 1 and %d threads", std::max(2, threads));
}

static void spheres_reset_between_density_and_forces() {
  // add_acceleration without a matching add_density (the spheres were set again in between) finds its
  // pairs itself and takes Phi = solid part / density: same result as the normal order.
  Scene sc = make_scene(13, false, 1e-5);
  const Result normal = evaluate(sc);
  SphDemCoupling c(sc.params, sc.domain);
  c.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size());
  c.add_density(sc.p, sc.p.density.data());
  c.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size());
  std::vector<double> acc(3 * sc.p.count, 0.0);
  c.add_acceleration(sc.p, sc.p.velocity.data(), acc.data());
  CHECK(max_rel_diff(acc, normal.acc) < 1e-13 && max_rel_diff(c.sphere_forces(), normal.force) < 1e-13,
        "fallback pair search differs (%.3g)", max_rel_diff(acc, normal.acc));
}

// The default law's pieces by hand: F_hat at Phi = 0 is k_visc (Stokes); at Phi = 0.5 with k_visc = 0 it is
// KC's 10 Phi/(1-Phi)^2 = 20; the relaxation factor (1 - e^-x)/x at 0, 1 and 1000.
static void drag_law_hand_values() {
  CHECK(drag_correction(0.0, 3.0, 1.0) == 3.0, "F_hat(0) = k_visc");
  CHECK(close(drag_correction(0.5, 0.0, 1.0), 20.0, 1e-15), "F_hat(0.5) KC term = %.17g", drag_correction(0.5, 0.0, 1.0));
  CHECK(close(drag_correction(0.25, 1.0, 0.0), 0.5625 * 1.75, 1e-15), "dilute term at 0.25 = %.17g",
        drag_correction(0.25, 1.0, 0.0));
  CHECK(std::isfinite(drag_correction(1.0, 1.0, 1.0)) && drag_correction(2.0, 1.0, 1.0) == drag_correction(1.0, 1.0, 1.0),
        "F_hat clamps Phi below 1");
  CHECK(relaxation_factor(0.0) == 1.0 && relaxation_factor(-1.0) == 1.0, "no drag: factor 1");
  CHECK(close(relaxation_factor(1.0), 1.0 - std::exp(-1.0), 1e-15), "phi(1) = %.17g", relaxation_factor(1.0));
  CHECK(close(relaxation_factor(1e-8), 1.0 - 0.5e-8, 1e-15), "phi(1e-8) = %.17g", relaxation_factor(1e-8));
  CHECK(close(relaxation_factor(1000.0), 1e-3, 1e-15), "phi(1000) = %.17g", relaxation_factor(1000.0));
  // K = 6 pi rho nu R (1 - Phi) F_hat: Stokes' 6 pi mu R at Phi = 0 with k_visc = 1.
  CHECK(close(sphere_drag_coefficient(1000.0, 2.0, 0.1, 0.0, 1.0, 1.0), 6 * M_PI * 1000.0 * 2.0 * 0.1, 1e-15), "K(0)");
  CHECK(close(sphere_drag_coefficient(1000.0, 2.0, 0.1, 0.5, 0.0, 1.0), 6 * M_PI * 200.0 * 0.5 * 20.0, 1e-15), "K(0.5)");
}

// |sum_i m_i a_i + sum_s F_s| over sum_i |m_i a_i|: action = reaction between liquid and spheres.
static double momentum_residual(const ParticleArrays& p, const std::vector<double>& acc, const std::vector<double>& force) {
  double total[3] = {0, 0, 0}, scale = 0.0;
  for (std::size_t i = 0; i < p.count; ++i)
    for (int a = 0; a < 3; ++a) {
      total[a] += p.mass[i] * acc[3 * i + a];
      scale += std::abs(p.mass[i] * acc[3 * i + a]);
    }
  for (std::size_t k = 0; k < force.size(); ++k) total[k % 3] += force[k];
  return std::max({std::abs(total[0]), std::abs(total[1]), std::abs(total[2])}) / scale;
}

// With the DEM masses and step, each sphere's pair rates carry phi(K dt / M): the forces are the reference's
// (factor 1) with the drag part scaled per sphere, K is reported with the factor, and momentum is exact.
static void relaxation_scales_each_sphere() {
  const Scene sc = make_scene(17, false, 0.0, 8, DragLaw::kozeny_carman);
  SphDemCoupling plain(sc.params, sc.domain), relaxed(sc.params, sc.domain);
  std::vector<double> masses(sc.sr.size());
  for (std::size_t s = 0; s < masses.size(); ++s) masses[s] = 1e-6 * (1.0 + double(s));  // light: x >> 1
  masses[2] = std::numeric_limits<double>::infinity();  // a sphere the DEM holds: factor 1
  plain.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size());
  relaxed.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size(), masses.data());
  const double dt = 1e-3;
  relaxed.set_dem_time_step(dt);
  ParticleArrays p1 = sc.p, p2 = sc.p;
  plain.add_density(p1, p1.density.data());
  relaxed.add_density(p2, p2.density.data());
  std::vector<double> a1(3 * sc.p.count, 0.0), a2(3 * sc.p.count, 0.0);
  plain.add_acceleration(p1, p1.velocity.data(), a1.data());
  relaxed.add_acceleration(p2, p2.velocity.data(), a2.data());
  double worst = 0.0;
  bool some_strong = false;
  for (std::size_t s = 0; s < 4; ++s) {
    const double K = plain.sphere_drag_coefficients()[s], x = K * dt / masses[s];
    const double factor = s == 2 ? 1.0 : -std::expm1(-x) / x;
    some_strong = some_strong || x > 10.0;
    worst = std::max(worst, std::abs(relaxed.sphere_relaxation()[s] - factor) / factor);
    worst = std::max(worst, std::abs(relaxed.sphere_drag_coefficients()[s] - factor * K) / (factor * K));
  }
  CHECK(some_strong, "the test needs a sphere with K dt / M > 10");
  CHECK(worst < 1e-13, "relaxation factor or K differ from (1 - e^-x)/x by %.3g", worst);
  CHECK(momentum_residual(sc.p, a2, relaxed.sphere_forces()) < 1e-14, "relaxed drag: momentum not conserved");
  CHECK(relaxed.stable_time_step() > plain.stable_time_step(), "the factored drag must relax the liquid's drag bound");

  // With the DEM's other forces F_o as well: the DEM's explicit step v' = v + dt (F_o + F)/M must be the exact
  // solution of M dv/dt = F_o + F_plain(v) over dt, F_plain = F_p + K (u - v) the factor-free force (linear
  // in v). That is F = phi (F_plain + F_o) - F_o per sphere, phi = (1 - e^-x)/x.
  std::vector<double> other(3 * sc.sr.size());
  for (std::size_t k = 0; k < other.size(); ++k) other[k] = 1e-4 * (double(k % 5) - 2.0);
  SphDemCoupling full(sc.params, sc.domain);
  full.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size(), masses.data());
  full.set_sphere_other_forces(other.data(), sc.sr.size());
  full.set_dem_time_step(dt);
  ParticleArrays p3 = sc.p;
  full.add_density(p3, p3.density.data());
  std::vector<double> a3(3 * sc.p.count, 0.0);
  full.add_acceleration(p3, p3.velocity.data(), a3.data());
  double err = 0.0, ref_scale = 0.0;
  for (std::size_t s = 0; s < 4; ++s) {
    const double factor = relaxed.sphere_relaxation()[s];
    for (int a = 0; a < 3; ++a) {
      const double expect = factor * (plain.sphere_forces()[3 * s + a] + other[3 * s + a]) - other[3 * s + a];
      err = std::max(err, std::abs(full.sphere_forces()[3 * s + a] - expect));
      ref_scale = std::max(ref_scale, std::abs(plain.sphere_forces()[3 * s + a]) + std::abs(other[3 * s + a]));
    }
  }
  CHECK(err < 1e-12 * ref_scale, "relaxed force with other forces differs from phi (F + F_o) - F_o by %.3g of %.3g",
        err, ref_scale);
  CHECK(momentum_residual(sc.p, a3, full.sphere_forces()) < 1e-14,
        "relaxed drag with other forces: momentum not conserved");
}

// ---------------------------------------------------------------------------------------------
// The finite-volume sphere (sphere_volume_kernel.hpp): its kernel integrals, and the coupling with it.
static void sphere_volume_kernel_integrals() {
  const double h = 1.3;
  for (double R : {0.05, 0.5, 1.0, 2.0, 3.0}) {
    const SphereVolumeKernel K(R, h, 1024);  // the coupling's table size
    const double V = 4.0 / 3.0 * M_PI * R * R * R, S = K.support();
    const int n = 40000;
    double all = 0.0, out = 0.0, slope = 0.0;
    for (int k = 0; k < n; ++k) {
      const double r = (k + 0.5) * S / n, dV = 4.0 * M_PI * r * r * S / n;
      const SphereVolumeKernel::Values v = K.at(r);
      all += v.fraction * dV;
      if (r > R) {
        out += v.fraction * dV;
        slope += (v.moment_a + v.moment_b * r * r / 3.0) * dV;  // the angular mean of T_zz
      }
    }
    // B is the ball convolved with a normalised kernel: it integrates to V.
    CHECK(close(all, V, 2e-5), "R = %g: integral of B = %.8g, V = %.8g", R, all, V);
    // Continuum Archimedes: liquid at rest outside the ball with P = P_s + G . z pushes the sphere with
    // -V G exactly, the uniform-pressure pair part giving V B(R) + int_out B and the slope part -int_out T.
    double BR, dBR, mR, dmR;
    SphereVolumeKernel::exact(R, R, h, BR, dBR, mR, dmR);
    CHECK(close(V * BR + out - slope, V, 1e-4), "R = %g: continuum buoyancy %.6f of rho g V", R,
          (V * BR + out - slope) / V);
    // Derivatives against central differences, and the table against the exact integrals.
    for (double r : {0.3 * R, 0.99 * R, 1.01 * R, R + h, R + 1.9 * h}) {
      double B, dB, m, dm, Bp, dBp, mp, dmp, Bm, dBm, mm, dmm;
      const double e = 1e-6 * S;
      SphereVolumeKernel::exact(r, R, h, B, dB, m, dm);
      SphereVolumeKernel::exact(r + e, R, h, Bp, dBp, mp, dmp);
      SphereVolumeKernel::exact(r - e, R, h, Bm, dBm, mm, dmm);
      CHECK(close(dB, (Bp - Bm) / (2 * e), 1e-6, 1e-10) && close(dm, (mp - mm) / (2 * e), 1e-6, 1e-10),
            "R = %g, r = %g: derivatives %.10g vs %.10g, %.10g vs %.10g", R, r, dB, (Bp - Bm) / (2 * e), dm,
            (mp - mm) / (2 * e));
      const SphereVolumeKernel::Values v = K.at(r);
      // Linear interpolation on 1024 nodes: ~1e-5 relative where the kernel's kinks (s = h, 2h) pass.
      CHECK(close(v.fraction, B, 1e-4, 1e-8) && close(v.gradient_over_r, dB / r, 1e-4, 1e-8) &&
                close(v.moment_a, m / r, 1e-4, 1e-8),
            "R = %g, r = %g: table %.8g %.8g %.8g vs exact %.8g %.8g %.8g", R, r, v.fraction, v.gradient_over_r,
            v.moment_a, B, dB / r, m / r);
    }
  }
  // A small sphere is eq 15's point: B -> V W(r).
  const double R = 0.01, V = 4.0 / 3.0 * M_PI * R * R * R;
  const CubicSplineKernel W(h);
  for (double r : {0.3, 1.0, 1.7}) {
    double B, dB, m, dm;
    SphereVolumeKernel::exact(r, R, h, B, dB, m, dm);
    CHECK(close(B / V, W.value(r), 1e-3) && close(dB / V, W.derivative(r), 1e-3), "R -> 0 at r = %g: B/V = %.8g, W = %.8g",
          r, B / V, W.value(r));
  }
  // A sphere larger than the support fills the whole kernel at its centre.
  CHECK(close(SphereVolumeKernel(3.0, h).at(0.0).fraction, 1.0, 1e-9), "B(0) for R > 2h must be 1");
}

static void finite_volume_coupling() {
  for (bool periodic : {false, true}) {
    Scene sc = make_scene(31, periodic, 0.0, 8, DragLaw::kozeny_carman);
    sc.params.sphere_model = SphereModel::finite_volume;
    const Result r = evaluate(sc);
    CHECK(r.pairs > 0, "finite volume: no pairs");
    // Action = reaction, to round-off, also with the uniform-pressure balance of the spheres.
    CHECK(momentum_residual(sc.p, r.acc, r.force) < 1e-13, "finite volume (periodic %d): momentum not conserved", periodic);
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const Result one = evaluate(sc);
    omp_set_num_threads(std::max(2, threads));
    const Result many = evaluate(sc);
    omp_set_num_threads(threads);
    CHECK(one.acc == many.acc && one.force == many.force && one.density == many.density,
          "finite volume: results must be bitwise identical for 1 and %d threads", std::max(2, threads));
  }
  // A uniform pressure exerts no force on a sphere (the sphere keeps only what a non-uniform pressure
  // makes), while the liquid is still pushed out of the ball; a linear pressure gives -V G exactly
  // through the fit, whatever the (random) arrangement of the liquid.
  Scene sc = make_scene(32, false, 0.0, 8, DragLaw::kozeny_carman);
  sc.params.sphere_model = SphereModel::finite_volume;
  sc.params.kinematic_viscosity = 0.0;  // pressure only
  for (std::size_t i = 0; i < sc.p.count; ++i) sc.p.pressure[i] = 1500.0;
  SphDemCoupling c(sc.params, sc.domain);
  c.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size());
  c.add_density(sc.p, sc.p.density.data());
  std::vector<double> acc(3 * sc.p.count, 0.0);
  c.add_acceleration(sc.p, sc.p.velocity.data(), acc.data());
  const double scale = 1500.0 * M_PI * sc.sr[0] * sc.sr[0];  // P on one hemisphere's projected area
  double worst = 0.0;
  for (double f : c.sphere_forces()) worst = std::max(worst, std::abs(f));
  CHECK(worst < 1e-12 * scale, "uniform pressure: sphere force %.3g N (scale %.3g N)", worst, scale);
  const double G[3] = {300.0, -200.0, -9810.0};  // [Pa/m]
  for (std::size_t i = 0; i < sc.p.count; ++i) {
    sc.p.pressure[i] = 1500.0;
    for (int a = 0; a < 3; ++a) sc.p.pressure[i] += G[a] * (sc.p.position[3 * i + a] - sc.sx[a]);
  }
  c.set_spheres(sc.sx.data(), sc.sv.data(), sc.sr.data(), sc.sr.size());
  c.add_density(sc.p, sc.p.density.data());
  c.add_acceleration(sc.p, sc.p.velocity.data(), acc.data());
  for (int a = 0; a < 3; ++a)
    CHECK(close(c.sphere_pressure_gradient()[a], G[a], 1e-9), "fitted G[%d] = %.10g, expected %g", a,
          c.sphere_pressure_gradient()[a], G[a]);
  CHECK(close(c.sphere_pressure()[0], 1500.0, 1e-9), "fitted P_s = %.10g", c.sphere_pressure()[0]);
}

int main() {
  darcy_hand_values();
  drag_law_hand_values();
  parameter_errors();
  matches_reference(false, 0.0);
  matches_reference(false, 1e-5);
  matches_reference(true, 1e-5);
  matches_reference(true, 1e-5, 6);
  matches_reference(false, 0.0, 8, DragLaw::kozeny_carman);
  matches_reference(true, 0.0, 8, DragLaw::kozeny_carman);
  relaxation_scales_each_sphere();
  dense_spheres_match_reference();
  lambda_is_one_without_darcy();
  far_spheres_do_nothing();
  thread_count_independent();
  spheres_reset_between_density_and_forces();
  sphere_volume_kernel_integrals();
  finite_volume_coupling();
  return sphdem_test::report();
}
