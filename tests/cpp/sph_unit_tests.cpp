// C++ unit tests of the SPH core's smallest pieces (kernel, EOS, pair-term antisymmetry, neighbour
// list against brute force). Physics-level tests live in pytest.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "check.hpp"
#include <random>

#include "sphdem/cubic_spline_kernel.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/pair_terms.hpp"
#include "sphdem/tait_eos.hpp"
#include "sphdem/wall_contact.hpp"

using namespace sphdem;

static void kernel_normalisation() {
  // Integral of W over its support: 4 pi int_0^2h W r^2 dr = 1 (Simpson, 2000 intervals).
  const double h = 0.37;
  const CubicSplineKernel k(h);
  const int n = 2000;
  const double b = 2 * h, dr = b / n;
  double s = 0;
  for (int i = 0; i <= n; ++i) {
    const double r = i * dr, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    s += w * k.value(r) * r * r;
  }
  s *= 4 * M_PI * dr / 3;
  CHECK(std::abs(s - 1) < 1e-9, "kernel integral %.12f != 1", s);
}

static void kernel_derivative_matches_finite_difference() {
  const CubicSplineKernel k(0.5);
  double worst = 0;
  for (double r = 0.01; r < 0.99; r += 0.0137) {
    const double e = 1e-6, fd = (k.value(r + e) - k.value(r - e)) / (2 * e);
    worst = std::max(worst, std::abs(fd - k.derivative(r)) / k.grad_norm);
  }
  CHECK(worst < 1e-6, "dW/dr differs from central difference by %.3g (relative to A/h)", worst);
  CHECK(k.value(1.0) == 0.0 && k.derivative(1.0) == 0.0, "kernel not zero at r = 2h");
  double worst_fused = 0;
  for (double r = 0.003; r < 1.0; r += 0.0071) {
    double w, f;
    k.value_and_derivative_over_r(r, w, f);
    worst_fused = std::max({worst_fused, std::abs(w - k.value(r)) / k.norm,
                            std::abs(f - k.derivative_over_r(r)) * r / k.grad_norm});
  }
  CHECK(worst_fused < 1e-13, "fused W, F differ from the separate ones by %.3g", worst_fused);
}

static void tait_round_trip() {
  TaitEquationOfState eos{1000.0, 30.0};
  eos.clamp_negative = false;
  for (double rho : {990.0, 1000.0, 1003.0, 1050.0}) {
    const double back = eos.density(eos.pressure(rho));
    CHECK(std::abs(back - rho) < 1e-9 * rho, "Tait inverse: %g -> %g", rho, back);
  }
  CHECK(eos.pressure(1000.0) == 0.0, "P(rho0) must be 0");
  eos.clamp_negative = true;
  CHECK(eos.pressure(990.0) == 0.0, "clamped pressure must not be negative");
}

static void pair_terms_are_antisymmetric() {
  // Swapping i and j flips x_ij and u_ij; the factors g_ij must stay equal so forces cancel exactly.
  const double F = -3.7, r2 = 0.4, inv_rs = 1.0 / 2000.0, inv_r2e = 1.0 / 0.401;
  const double pr_i = 10.0 / (1001.0 * 1001.0), pr_j = 20.0 / (999.0 * 999.0);
  CHECK(pair_terms::pressure(pr_i, pr_j, F) == pair_terms::pressure(pr_j, pr_i, F), "pressure term not symmetric");
  CHECK(pair_terms::pressure(pr_i, pr_j, F) > 0, "positive pressure must repel (positive along x_ij)");
  CHECK(pair_terms::laminar_viscosity(1e-3, r2, F, inv_rs, inv_r2e) < 0,
        "viscous factor must pull u_i towards u_j (negative along u_ij)");
  CHECK(pair_terms::artificial_viscosity(0.1, 30, 0.01, +1.0, F, inv_rs, inv_r2e) == 0.0,
        "artificial viscosity must vanish for separating pairs");
  CHECK(pair_terms::artificial_viscosity(0.1, 30, 0.01, -1.0, F, inv_rs, inv_r2e) > 0.0,
        "artificial viscosity must repel approaching pairs (positive along x_ij)");
}

static void neighbour_list_matches_brute_force() {
  // Liquid and boundary particles mixed; periodic on two axes. The stored lists (liquid half list,
  // liquid->boundary; boundary particles own none) must reproduce every interacting pair exactly once.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t n = 600;
  ParticleArrays p(n);
  for (std::size_t i = 0; i < 3 * n; ++i) p.position[i] = u(rng);
  for (std::size_t i = 0; i < n; i += 4) p.kind[i] = std::uint8_t(ParticleKind::boundary);
  Domain d;
  d.periodic = {true, false, true};
  const double support = 0.12;
  NeighbourList nl(support, 0.0);
  nl.update(p, d, true);
  std::vector<std::vector<char>> listed(n, std::vector<char>(n, 0));
  long duplicates = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (auto k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k) {
      const std::size_t j = std::size_t(nl.indices()[k]);
      const bool liquid_pair = p.is_fluid(i) && p.is_fluid(j);
      if (liquid_pair) {
        CHECK(j > i && k < nl.boundary_begin()[i], "liquid pair (%zu, %zu) not in the half-list part", i, j);
        duplicates += listed[i][j] || listed[j][i];
        listed[i][j] = listed[j][i] = 1;
      } else {
        CHECK(p.is_fluid(i) && k >= nl.boundary_begin()[i], "pair (%zu, %zu) not in a liquid particle's boundary part",
              i, j);
        duplicates += listed[i][j] || listed[j][i];
        listed[i][j] = listed[j][i] = 1;
      }
    }
  long mismatches = 0, pairs = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      double r2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double s = d.separation(a, p.position[3 * i + a] - p.position[3 * j + a]);
        r2 += s * s;
      }
      const bool acts = p.is_fluid(i) || p.is_fluid(j);  // boundary-boundary pairs never act
      const bool inside = r2 < support * support && acts;
      pairs += inside;
      mismatches += (inside != bool(listed[i][j]));
    }
  CHECK(mismatches == 0 && duplicates == 0 && pairs > 0, "neighbour list: %ld mismatches, %ld duplicates in %ld pairs",
        mismatches, duplicates, pairs);
}

// Skipping walls out of reach must never skip a wall that a point of the liquid's box can touch: random
// boxes, planes, cylinders and oriented boxes, each checked against points sampled in the box (corners
// included). For planes and cylinders the test is exact, so a wall within reach of a corner is kept.
static void walls_out_of_reach_are_never_within_reach() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  long missed = 0, exact_wrong = 0, skipped = 0, cases = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Eigen::Vector3d c(u(rng), u(rng), u(rng)), half(0.3 * (u(rng) + 1.1), 0.3 * (u(rng) + 1.1), 0.3 * (u(rng) + 1.1));
    const Eigen::AlignedBox3d box(c - half, c + half);
    WallPrimitive w;
    w.shape = static_cast<WallPrimitive::Shape>(trial % 3);
    w.point = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 1.5;
    w.normal = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    w.radius = 1.0 + u(rng);
    w.half_size = Eigen::Vector3d(0.2 + 0.1 * u(rng), 0.1, 0.05);
    w.axes = Eigen::AngleAxisd(3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    const double reach = 0.05;
    const bool kept = wall_within_reach(w, box, reach);
    double closest = 1e300;
    Eigen::Vector3d n;
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3d x = k < 8 ? box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k))
                                      : Eigen::Vector3d(c + half.cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng))));
      closest = std::min(closest, w.signed_distance(x, n));
    }
    ++cases;
    skipped += !kept;
    missed += (!kept && closest < reach);
    // Planes and cylinders: a kept wall must really be within reach of some point (the sampled points
    // include the corners, where their minimum lies), so the test is not merely conservative.
    if (w.shape != WallPrimitive::Shape::box_outside) exact_wrong += (kept && closest >= reach);
  }
  CHECK(missed == 0 && exact_wrong == 0 && skipped > cases / 10,
        "walls out of reach: %ld skipped walls were within reach, %ld plane/cylinder verdicts inexact, %ld of %ld skipped",
        missed, exact_wrong, skipped, cases);
}

int main() {
  kernel_normalisation();
  kernel_derivative_matches_finite_difference();
  tait_round_trip();
  pair_terms_are_antisymmetric();
  neighbour_list_matches_brute_force();
  walls_out_of_reach_are_never_within_reach();
  return sphdem_test::report();
}
