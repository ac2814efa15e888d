#include "sphdem/dummy_boundary.hpp"

#include <algorithm>
#include <cmath>

namespace sphdem {

void update_boundary_particles(ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                               const FluidModel& fluid, const std::array<double, 3>& g,
                               double* uvis) {
  const CubicSplineKernel kernel = fluid.kernel();
  const TaitEquationOfState eos = fluid.eos();
  const double support2 = 4.0 * kernel.h * kernel.h;
  const double* x = p.position.data();
  const double* v = p.velocity.data();
  const auto& off = nl.offsets();
  const auto& idx = nl.indices();
  const std::size_t n = p.count;
#pragma omp parallel for schedule(dynamic, 512)
  for (std::size_t w = 0; w < n; ++w) {
    if (p.is_fluid(w)) continue;
    double sum_w = 0, sum_pw = 0, hydro = 0, su = 0, sv = 0, sw = 0;
    for (std::int64_t k = off[w]; k < off[w + 1]; ++k) {  // boundary lists hold liquid only
      const std::size_t f = std::size_t(idx[k]);
      double d[3], r2 = 0;
      for (int a = 0; a < 3; ++a) {
        d[a] = domain.separation(a, x[3 * w + a] - x[3 * f + a]);
        r2 += d[a] * d[a];
      }
      if (r2 >= support2) continue;
      const double W = kernel.value(std::sqrt(r2));
      sum_w += W;
      sum_pw += p.pressure[f] * W;
      // Wall acceleration is taken as zero: walls here are fixed or move at constant velocity.
      hydro += p.density[f] * (g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) * W;
      su += uvis[3 * f] * W;
      sv += uvis[3 * f + 1] * W;
      sw += uvis[3 * f + 2] * W;
    }
    if (sum_w > 0) {
      double pw = (sum_pw + hydro) / sum_w;
      if (fluid.clamp_negative_pressure) pw = std::max(pw, 0.0);
      p.pressure[w] = pw;
      p.density[w] = eos.density(pw);
      uvis[3 * w] = 2.0 * v[3 * w] - su / sum_w;
      uvis[3 * w + 1] = 2.0 * v[3 * w + 1] - sv / sum_w;
      uvis[3 * w + 2] = 2.0 * v[3 * w + 2] - sw / sum_w;
    } else {
      p.pressure[w] = 0.0;
      p.density[w] = fluid.rest_density;
      for (int a = 0; a < 3; ++a) uvis[3 * w + a] = v[3 * w + a];
    }
  }
}

}  // namespace sphdem
