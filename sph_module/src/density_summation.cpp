#include "sphdem/density_summation.hpp"

#include <cmath>

namespace sphdem {

void sum_density(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                 const CubicSplineKernel& kernel, double* density, std::vector<double>& pair_gradient) {
  pair_gradient.resize(nl.indices().size());
  double* grad = pair_gradient.data();
  const double* x = p.position.data();
  const double* m = p.mass.data();
  const auto& off = nl.offsets();
  const auto& idx = nl.indices();
  const double w0 = kernel.value(0.0);
  const double support2 = 4.0 * kernel.h * kernel.h;
  const std::size_t n = p.count;
#pragma omp parallel for schedule(dynamic, 512)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    double rho = m[i] * w0;
    for (std::int64_t k = off[i]; k < off[i + 1]; ++k) {
      const std::size_t j = std::size_t(idx[k]);
      double r2 = 0;
      for (int a = 0; a < 3; ++a) {
        const double d = domain.separation(a, x[3 * i + a] - x[3 * j + a]);
        r2 += d * d;
      }
      if (r2 < support2) {
        const double r = std::sqrt(r2);
        rho += m[j] * kernel.value(r);
        grad[k] = kernel.derivative_over_r(r);
      } else {
        grad[k] = 0.0;
      }
    }
    density[i] = rho;
  }
}

}  // namespace sphdem
