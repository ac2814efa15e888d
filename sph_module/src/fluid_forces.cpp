#include "sphdem/fluid_forces.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <omp.h>

#include "sphdem/pair_terms.hpp"

namespace sphdem {

namespace {

struct PairLoopInput {
  const ParticleArrays& p;
  const NeighbourList& nl;
  const Domain& domain;
  const FluidModel& fluid;
  const double* grad;
  const double* uvis;
  const double* p_over_rho2;
};

// The fused pair loop. Liquid-liquid pairs come from the half list and update both particles;
// liquid-boundary pairs update the liquid particle only (boundaries move kinematically).
template <bool Periodic, bool Artificial>
void pair_loop(const PairLoopInput& in, ScatterBuffers& acc_scatter, ScatterBuffers& rate_scatter) {
  const ParticleArrays& p = in.p;
  const double h = in.fluid.smoothing_length, c0 = in.fluid.sound_speed, nu = in.fluid.kinematic_viscosity;
  const double alpha = in.fluid.artificial_viscosity;
  const double eta2 = 0.01 * h * h;
  const double* x = p.position.data();
  const double* m = p.mass.data();
  const double* rho = p.density.data();
  const double* pr = in.p_over_rho2;
  const double* u = in.uvis;
  const double* grad = in.grad;
  const auto& off = in.nl.offsets();
  const auto& mid = in.nl.boundary_begin();
  const auto& idx = in.nl.indices();
  const std::size_t n = p.count;
#pragma omp parallel
  {
    const int t = omp_get_thread_num();
    double* acc = acc_scatter.target(t);
    double* rate = rate_scatter.target(t);  // max_j |u_ij . x_ij| / (r^2 + eta^2) [1/s]
#pragma omp for schedule(dynamic, 256)
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      double ax = 0, ay = 0, az = 0, rate_i = 0;
      const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
      const double ui = u[3 * i], vi = u[3 * i + 1], wi = u[3 * i + 2];
      const double mi = m[i], rhoi = rho[i], pri = pr[i];
      for (std::int64_t k = off[i]; k < off[i + 1]; ++k) {
        const double F = grad[k];
        if (F == 0.0) continue;  // outside the support: in the list only because of the skin
        const std::size_t j = std::size_t(idx[k]);
        double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
        if constexpr (Periodic) {
          dx = in.domain.separation(0, dx);
          dy = in.domain.separation(1, dy);
          dz = in.domain.separation(2, dz);
        }
        const double r2 = dx * dx + dy * dy + dz * dz;
        const double du = ui - u[3 * j], dv = vi - u[3 * j + 1], dw = wi - u[3 * j + 2];
        const double u_dot_x = du * dx + dv * dy + dw * dz;
        // One division per pair: inv = 1/((r^2 + eta^2)(rho_i + rho_j)) gives both reciprocals.
        const double r2_eta2 = r2 + eta2, rho_sum = rhoi + rho[j];
        const double inv = 1.0 / (r2_eta2 * rho_sum);
        const double inv_r2_eta2 = inv * rho_sum, inv_rho_sum = inv * r2_eta2;
        const double rate_ij = std::abs(u_dot_x) * inv_r2_eta2;
        rate_i = std::max(rate_i, rate_ij);

        double along_x = pair_terms::pressure(pri, pr[j], F);
        const double along_u = pair_terms::laminar_viscosity(nu, r2, F, inv_rho_sum, inv_r2_eta2);
        const bool liquid_pair = k < mid[i];
        // Artificial viscosity acts between liquid particles only: against the dummy walls it would
        // add a spurious no-slip drag far stronger than the liquid's physical viscosity.
        if constexpr (Artificial)
          if (liquid_pair)
            along_x += pair_terms::artificial_viscosity(alpha, c0, h, u_dot_x, F, inv_rho_sum, inv_r2_eta2);
        const double gx = along_x * dx + along_u * du, gy = along_x * dy + along_u * dv,
                     gz = along_x * dz + along_u * dw;
        ax += m[j] * gx;
        ay += m[j] * gy;
        az += m[j] * gz;
        if (liquid_pair) {  // the partner gets the opposite; a boundary particle moves kinematically
          acc[3 * j] -= mi * gx;
          acc[3 * j + 1] -= mi * gy;
          acc[3 * j + 2] -= mi * gz;
          rate[j] = std::max(rate[j], rate_ij);
        }
      }
      acc[3 * i] += ax;
      acc[3 * i + 1] += ay;
      acc[3 * i + 2] += az;
      rate[i] = std::max(rate[i], rate_i);
    }
  }
}

}  // namespace

double add_fluid_pair_forces(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                             const FluidModel& fluid, const double* grad, const double* uvis, double* acc,
                             PairForceWorkspace& work) {
  const std::size_t n = p.count;
  // P/rho^2 once per particle instead of twice per pair.
  work.p_over_rho2.resize(n);
  work.rate.assign(n, 0.0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) work.p_over_rho2[i] = p.pressure[i] / (p.density[i] * p.density[i]);

  work.acc_scatter.prepare(acc, 3 * n, 0.0);
  work.rate_scatter.prepare(work.rate.data(), n, 0.0);
  const PairLoopInput in{p, nl, domain, fluid, grad, uvis, work.p_over_rho2.data()};
  const bool periodic = domain.any_periodic();
  const bool artificial = fluid.artificial_viscosity > 0.0;
  // One instantiation per combination of the compile-time switches; a new switch adds one index.
  using Loop = void (*)(const PairLoopInput&, ScatterBuffers&, ScatterBuffers&);
  static const Loop loops[2][2] = {{pair_loop<false, false>, pair_loop<false, true>},
                                   {pair_loop<true, false>, pair_loop<true, true>}};
  loops[periodic][artificial](in, work.acc_scatter, work.rate_scatter);
  work.acc_scatter.reduce_sum();
  work.rate_scatter.reduce_max();

  const double h = fluid.smoothing_length, c0 = fluid.sound_speed;
  double min_acoustic_dt = std::numeric_limits<double>::infinity();
#pragma omp parallel for schedule(static) reduction(min : min_acoustic_dt)
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i)) min_acoustic_dt = std::min(min_acoustic_dt, h / (c0 + h * work.rate[i]));
  return min_acoustic_dt;
}

}  // namespace sphdem
