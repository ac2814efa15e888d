#include "sphdem/fluid_forces.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "sphdem/pair_terms.hpp"

namespace sphdem {

double add_fluid_pair_forces(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                             const FluidModel& fluid, const double* grad, const double* uvis, double* acc) {
  const double h = fluid.smoothing_length, c0 = fluid.sound_speed, nu = fluid.kinematic_viscosity;
  const double alpha = fluid.artificial_viscosity;
  const double eta2 = 0.01 * h * h;
  const double* x = p.position.data();
  const double* m = p.mass.data();
  const double* rho = p.density.data();
  const auto& off = nl.offsets();
  const auto& idx = nl.indices();
  const std::size_t n = p.count;
  const bool any_periodic = domain.periodic[0] || domain.periodic[1] || domain.periodic[2];

  // P/rho^2 once per particle instead of twice per pair.
  std::vector<double> p_over_rho2(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) p_over_rho2[i] = p.pressure[i] / (rho[i] * rho[i]);
  const double* pr = p_over_rho2.data();

  double min_acoustic_dt = std::numeric_limits<double>::infinity();
#pragma omp parallel for schedule(dynamic, 512) reduction(min : min_acoustic_dt)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    double ax = 0, ay = 0, az = 0;
    double max_rate = 0;  // max_j |u_ij . x_ij| / (x_ij^2 + eta^2) [1/s]
    const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
    const double ui = uvis[3 * i], vi = uvis[3 * i + 1], wi = uvis[3 * i + 2];
    for (std::int64_t k = off[i]; k < off[i + 1]; ++k) {
      const double F = grad[k];
      if (F == 0.0) continue;  // outside the support: in the list only because of the skin
      const std::size_t j = std::size_t(idx[k]);
      double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
      if (any_periodic) {
        dx = domain.separation(0, dx);
        dy = domain.separation(1, dy);
        dz = domain.separation(2, dz);
      }
      const double r2 = dx * dx + dy * dy + dz * dz;
      const double du = ui - uvis[3 * j], dv = vi - uvis[3 * j + 1], dw = wi - uvis[3 * j + 2];
      const double u_dot_x = du * dx + dv * dy + dw * dz;
      // One division per pair: inv = 1/((r^2 + eta^2)(rho_i + rho_j)) gives both reciprocals.
      const double r2_eta2 = r2 + eta2, rho_sum = rho[i] + rho[j];
      const double inv = 1.0 / (r2_eta2 * rho_sum);
      const double inv_r2_eta2 = inv * rho_sum, inv_rho_sum = inv * r2_eta2;
      max_rate = std::max(max_rate, std::abs(u_dot_x) * inv_r2_eta2);

      double along_x = pair_terms::pressure(m[j], pr[i], pr[j], F);
      // Artificial viscosity acts between liquid particles only: against the dummy walls it would
      // add a spurious no-slip drag far stronger than the liquid's physical viscosity.
      if (alpha > 0 && p.is_fluid(j))
        along_x += pair_terms::artificial_viscosity(m[j], alpha, c0, h, u_dot_x, F, inv_rho_sum, inv_r2_eta2);
      const double along_u = pair_terms::laminar_viscosity(m[j], nu, r2, F, inv_rho_sum, inv_r2_eta2);
      ax += along_x * dx + along_u * du;
      ay += along_x * dy + along_u * dv;
      az += along_x * dz + along_u * dw;
    }
    acc[3 * i] += ax;
    acc[3 * i + 1] += ay;
    acc[3 * i + 2] += az;
    min_acoustic_dt = std::min(min_acoustic_dt, h / (c0 + h * max_rate));
  }
  return min_acoustic_dt;
}

}  // namespace sphdem
