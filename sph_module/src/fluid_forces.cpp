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

// One pair's contribution within the support (F != 0): the acceleration factor g (the partner's mass left
// out) along the separation and the velocity difference, and the pair's rate |u_ij . x_ij| / (r^2 + eta^2)
// [1/s].
struct PairTerm {
  double gx, gy, gz, rate;
};

template <bool Periodic, bool Artificial>
inline PairTerm pair_term(const PairLoopInput& in, double dx, double dy, double dz, double du, double dv, double dw,
                          double F, double pri, double prj, double rho_sum, double nu, double alpha, double c0,
                          double h, double eta2) {
  if constexpr (Periodic) {
    dx = in.domain.separation(0, dx);
    dy = in.domain.separation(1, dy);
    dz = in.domain.separation(2, dz);
  }
  const double r2 = dx * dx + dy * dy + dz * dz;
  const double u_dot_x = du * dx + dv * dy + dw * dz;
  // One division per pair: inv = 1/((r^2 + eta^2)(rho_i + rho_j)) gives both reciprocals.
  const double r2_eta2 = r2 + eta2;
  const double inv = 1.0 / (r2_eta2 * rho_sum);
  const double inv_r2_eta2 = inv * rho_sum, inv_rho_sum = inv * r2_eta2;
  const double rate = std::abs(u_dot_x) * inv_r2_eta2;
  double along_x = pair_terms::pressure(pri, prj, F);
  const double along_u = pair_terms::laminar_viscosity(nu, r2, F, inv_rho_sum, inv_r2_eta2);
  if constexpr (Artificial)
    along_x += pair_terms::artificial_viscosity(alpha, c0, h, u_dot_x, F, inv_rho_sum, inv_r2_eta2);
  return {along_x * dx + along_u * du, along_x * dy + along_u * dv, along_x * dz + along_u * dw, rate};
}

// The pair loop. Liquid-liquid pairs come from the half list and update both particles; liquid-boundary
// pairs update the liquid particle only (boundaries move kinematically), each in its own inner loop.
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
      // Artificial viscosity acts between liquid particles only: against the dummy walls it would add a
      // spurious no-slip drag far stronger than the liquid's physical viscosity.
      for (std::int64_t k = off[i]; k < mid[i]; ++k) {
        if (grad[k] == 0.0) continue;  // outside the support: in the list only because of the skin
        const std::size_t j = std::size_t(idx[k]);
        const PairTerm g = pair_term<Periodic, Artificial>(
            in, xi - x[3 * j], yi - x[3 * j + 1], zi - x[3 * j + 2], ui - u[3 * j], vi - u[3 * j + 1],
            wi - u[3 * j + 2], grad[k], pri, pr[j], rhoi + rho[j], nu, alpha, c0, h, eta2);
        rate_i = std::max(rate_i, g.rate);
        ax += m[j] * g.gx;
        ay += m[j] * g.gy;
        az += m[j] * g.gz;
        acc[3 * j] -= mi * g.gx;  // the partner gets the opposite
        acc[3 * j + 1] -= mi * g.gy;
        acc[3 * j + 2] -= mi * g.gz;
        rate[j] = std::max(rate[j], g.rate);
      }
      // The boundary partners: this side only. (The two loops' shared lines stay written out: the same
      // body as a lambda measured 10 % slower.)
      for (std::int64_t k = mid[i]; k < off[i + 1]; ++k) {
        if (grad[k] == 0.0) continue;
        const std::size_t j = std::size_t(idx[k]);
        const PairTerm g = pair_term<Periodic, false>(
            in, xi - x[3 * j], yi - x[3 * j + 1], zi - x[3 * j + 2], ui - u[3 * j], vi - u[3 * j + 1],
            wi - u[3 * j + 2], grad[k], pri, pr[j], rhoi + rho[j], nu, alpha, c0, h, eta2);
        rate_i = std::max(rate_i, g.rate);
        ax += m[j] * g.gx;
        ay += m[j] * g.gy;
        az += m[j] * g.gz;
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
