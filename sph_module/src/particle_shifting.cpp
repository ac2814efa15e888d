#include "sphdem/particle_shifting.hpp"

#include <algorithm>
#include <cmath>

#include <omp.h>

#include "sphdem/errors.hpp"

namespace sphdem {

void ParticleShiftingSettings::validate() const {
  if (!enabled) return;
  if (!(coefficient > 0.0)) throw_parameter("shifting.coefficient", coefficient, "must be > 0");
  if (!(surface_divergence > isolated_divergence && isolated_divergence >= 0.0 && surface_divergence <= 3.0))
    throw_parameter("shifting.surface_divergence", surface_divergence,
                    "must lie in (isolated_divergence, 3] (3 is the value inside the liquid)");
  if (clustering_weight < 0.0) throw_parameter("shifting.clustering_weight", clustering_weight, "must be >= 0");
  if (clustering_weight > 0.0 && !(spacing > 0.0))
    throw_parameter("shifting.spacing", spacing, "must be > 0 m when clustering_weight > 0");
  if (!(max_shift_fraction > 0.0 && max_shift_fraction <= 0.5))
    throw_parameter("shifting.max_shift_fraction", max_shift_fraction, "must be in (0, 0.5]");
}

namespace {

template <bool Periodic>
void sum_pairs(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain, double R, double inv_w_dx,
               const double* grad, const double* value, ScatterBuffers& scatter) {
  const double* x = p.position.data();
  const auto& off = nl.offsets();
  const auto& mid = nl.boundary_begin();
  const auto& idx = nl.indices();
  const std::size_t n = p.count;
#pragma omp parallel
  {
    double* out = scatter.target(omp_get_thread_num());
#pragma omp for schedule(dynamic, 256)
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      const double vi = p.mass[i] / p.density[i];
      double gx = 0, gy = 0, gz = 0, div = 0;
      for (std::int64_t k = off[i]; k < off[i + 1]; ++k) {
        const double F = grad[k];
        if (F == 0.0) continue;
        const std::size_t j = std::size_t(idx[k]);
        double dx, dy, dz;
        domain.pair_separation<Periodic>(x, i, j, dx, dy, dz);
        const double r2 = dx * dx + dy * dy + dz * dz;
        const double vj = p.mass[j] / p.density[j];
        double Fw = F;
        if (R > 0.0) {
          const double q = value[k] * inv_w_dx, q2 = q * q;
          Fw *= 1.0 + R * q2 * q2;
        }
        // grad_i W_ij = F x_ij; div r_i = sum_j V_j (x_j - x_i) . grad_i W_ij = -sum_j V_j F r^2.
        gx += vj * Fw * dx;
        gy += vj * Fw * dy;
        gz += vj * Fw * dz;
        div -= vj * F * r2;
        if (k < mid[i]) {  // liquid half list: the partner's sums, with x_ji = -x_ij
          out[4 * j] -= vi * Fw * dx;
          out[4 * j + 1] -= vi * Fw * dy;
          out[4 * j + 2] -= vi * Fw * dz;
          out[4 * j + 3] -= vi * F * r2;
        }
      }
      out[4 * i] += gx;
      out[4 * i + 1] += gy;
      out[4 * i + 2] += gz;
      out[4 * i + 3] += div;
    }
  }
}

}  // namespace

void sum_shifting_terms(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                        const CubicSplineKernel& kernel, const ParticleShiftingSettings& s,
                        const double* pair_gradient, const double* pair_value, ShiftingSums& sums) {
  sums.values.assign(4 * p.count, 0.0);
  sums.scatter.prepare(sums.values.data(), sums.values.size(), 0.0);
  const double R = s.clustering_weight;
  const double inv_w_dx = R > 0.0 ? 1.0 / kernel.value(s.spacing) : 0.0;
  if (domain.any_periodic())
    sum_pairs<true>(p, nl, domain, R, inv_w_dx, pair_gradient, pair_value, sums.scatter);
  else
    sum_pairs<false>(p, nl, domain, R, inv_w_dx, pair_gradient, pair_value, sums.scatter);
  sums.scatter.reduce_sum();
}

double shifting_speed(const ParticleArrays& p) {
  const std::size_t n = p.count;
  double m = 0, mx = 0, my = 0, mz = 0;
#pragma omp parallel for schedule(static) reduction(+ : m, mx, my, mz)
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i)) {
      m += p.mass[i];
      mx += p.mass[i] * p.velocity[3 * i];
      my += p.mass[i] * p.velocity[3 * i + 1];
      mz += p.mass[i] * p.velocity[3 * i + 2];
    }
  if (!(m > 0.0)) return 0.0;
  const double ux = mx / m, uy = my / m, uz = mz / m;
  double max_v2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max_v2)
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i)) {
      const double dx = p.velocity[3 * i] - ux, dy = p.velocity[3 * i + 1] - uy, dz = p.velocity[3 * i + 2] - uz;
      max_v2 = std::max(max_v2, dx * dx + dy * dy + dz * dz);
    }
  return std::sqrt(max_v2);
}

void shifting_displacements(const ParticleArrays& p, const ShiftingSums& sums, const ParticleShiftingSettings& s,
                            double h, double max_speed, double dt, std::vector<double>& shift) {
  const std::size_t n = p.count;
  shift.assign(3 * n, 0.0);
  const double D = s.coefficient * h * max_speed * dt;  // [m^2]
  const double cap = s.max_shift_fraction * h;
  if (!(D > 0.0)) return;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    const double* g = &sums.values[4 * i];
    const double div = g[3];
    if (div < s.isolated_divergence) continue;
    double d[3] = {-D * g[0], -D * g[1], -D * g[2]};
    if (div < s.surface_divergence) {
      // Keep the part along the surface only: remove the component along grad C (the surface normal).
      const double g2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
      if (g2 > 0.0) {
        const double along = (d[0] * g[0] + d[1] * g[1] + d[2] * g[2]) / g2;
        for (int a = 0; a < 3; ++a) d[a] -= along * g[a];
      }
    }
    const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double scale = len > cap ? cap / len : 1.0;
    for (int a = 0; a < 3; ++a) shift[3 * i + a] = scale * d[a];
  }
}

}  // namespace sphdem
