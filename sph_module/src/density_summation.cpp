#include "sphdem/density_summation.hpp"

#include <cmath>

#include <omp.h>

#include "sphdem/pair_kernel_cache.hpp"
#include "sphdem/scatter_buffers.hpp"

namespace sphdem {

namespace {

template <bool Periodic>
void sum_pairs(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
               const CubicSplineKernel& kernel, ScatterBuffers& scatter, double* grad, double* value) {
  const double* x = p.position.data();
  const double* m = p.mass.data();
  const auto& off = nl.offsets();
  const auto& mid = nl.boundary_begin();
  const auto& idx = nl.indices();
  const double support2 = 4.0 * kernel.h * kernel.h;
  const std::size_t n = p.count;
#pragma omp parallel
  {
    double* rho = scatter.target(omp_get_thread_num());
#pragma omp for schedule(dynamic, 256)
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      double rho_i = 0.0;
      // The liquid half list first (the partner gets its share too), then the boundary partners (this
      // side only): two loops, so neither tests which part an entry is in. (Their shared lines stay written
      // out, as in fluid_forces.cpp, where the same body as a lambda measured 10 % slower.)
      for (std::int64_t k = off[i]; k < mid[i]; ++k) {
        const std::size_t j = std::size_t(idx[k]);
        double dx, dy, dz;
        domain.pair_separation<Periodic>(x, i, j, dx, dy, dz);
        const double r2 = dx * dx + dy * dy + dz * dz;
        double W, F;
        if (!cache_pair_kernel<true>(kernel, r2, support2, grad, value, k, W, F)) continue;
        rho_i += m[j] * W;
        rho[j] += m[i] * W;
      }
      for (std::int64_t k = mid[i]; k < off[i + 1]; ++k) {
        const std::size_t j = std::size_t(idx[k]);
        double dx, dy, dz;
        domain.pair_separation<Periodic>(x, i, j, dx, dy, dz);
        const double r2 = dx * dx + dy * dy + dz * dz;
        double W, F;
        if (!cache_pair_kernel<true>(kernel, r2, support2, grad, value, k, W, F)) continue;
        rho_i += m[j] * W;
      }
      rho[i] += rho_i;
    }
  }
}

}  // namespace

void sum_density(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                 const CubicSplineKernel& kernel, double* density, std::vector<double>& pair_gradient,
                 ScatterBuffers& scatter, std::vector<double>& pair_value) {
  pair_gradient.resize(nl.indices().size());
  pair_value.resize(nl.indices().size());
  const double w0 = kernel.value(0.0);
  const std::size_t n = p.count;
  // Liquid entries start from the self term; boundary entries are never written by the pair loop
  // (both members of a half-list pair are liquid), and their private copies add zero to them.
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i)) density[i] = p.mass[i] * w0;
  scatter.prepare(density, n, 0.0);
  if (domain.any_periodic())
    sum_pairs<true>(p, nl, domain, kernel, scatter, pair_gradient.data(), pair_value.data());
  else
    sum_pairs<false>(p, nl, domain, kernel, scatter, pair_gradient.data(), pair_value.data());
  scatter.reduce_sum();
}

}  // namespace sphdem
