#include "sphdem/dummy_boundary.hpp"

#include <algorithm>
#include <cmath>

#include <omp.h>

namespace sphdem {
namespace {

constexpr int kSums = 6;  // sum W, sum P W, sum rho g . x_wf W, sum u W (3)

// Each liquid particle adds its share to the sums of the dummies in its list.
template <bool Periodic>
void scatter_sums(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                  const std::array<double, 3>& g, const double* W, const double* uvis, ScatterBuffers& scatter) {
  const double* x = p.position.data();
  const auto& off = nl.offsets();
  const auto& mid = nl.boundary_begin();
  const auto& idx = nl.indices();
  const std::size_t n = p.count;
#pragma omp parallel
  {
    double* sums = scatter.target(omp_get_thread_num());
#pragma omp for schedule(dynamic, 256)
    for (std::size_t f = 0; f < n; ++f) {
      if (!p.is_fluid(f)) continue;
      const double pf = p.pressure[f], rhof = p.density[f];
      const double uf = uvis[3 * f], vf = uvis[3 * f + 1], wf = uvis[3 * f + 2];
      for (std::int64_t k = mid[f]; k < off[f + 1]; ++k) {
        const double w = W[k];
        if (w == 0.0) continue;  // outside the support: in the list only because of the skin
        const std::size_t b = std::size_t(idx[k]);
        double dx, dy, dz;  // x_w - x_f
        domain.pair_separation<Periodic>(x, b, f, dx, dy, dz);
        double* s = sums + kSums * b;
        s[0] += w;
        s[1] += pf * w;
        // Wall acceleration is taken as zero: walls here are fixed or move at constant velocity.
        s[2] += rhof * (g[0] * dx + g[1] * dy + g[2] * dz) * w;
        s[3] += uf * w;
        s[4] += vf * w;
        s[5] += wf * w;
      }
    }
  }
}

}  // namespace

void update_boundary_particles(ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                               const FluidModel& fluid, const std::array<double, 3>& g, const double* pair_value,
                               double* uvis, BoundaryWorkspace& work) {
  const TaitEquationOfState eos = fluid.eos();
  const std::size_t n = p.count;
  work.sums.assign(kSums * n, 0.0);
  work.scatter.prepare(work.sums.data(), kSums * n, 0.0);
  if (domain.any_periodic())
    scatter_sums<true>(p, nl, domain, g, pair_value, uvis, work.scatter);
  else
    scatter_sums<false>(p, nl, domain, g, pair_value, uvis, work.scatter);
  work.scatter.reduce_sum();
  const double* v = p.velocity.data();
  const double* sums = work.sums.data();
#pragma omp parallel for schedule(static)
  for (std::size_t w = 0; w < n; ++w) {
    if (p.is_fluid(w)) continue;
    const double* s = sums + kSums * w;
    const double sum_w = s[0];
    if (sum_w > 0) {
      double pw = (s[1] + s[2]) / sum_w;
      if (fluid.clamp_negative_pressure) pw = std::max(pw, 0.0);
      p.pressure[w] = pw;
      p.density[w] = eos.density(pw);
      for (int a = 0; a < 3; ++a) uvis[3 * w + a] = 2.0 * v[3 * w + a] - s[3 + a] / sum_w;
    } else {
      p.pressure[w] = 0.0;
      p.density[w] = fluid.rest_density;
      for (int a = 0; a < 3; ++a) uvis[3 * w + a] = v[3 * w + a];
    }
  }
}

}  // namespace sphdem
