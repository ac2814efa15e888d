#include "sphdem/density_continuity.hpp"

#include <algorithm>
#include <cmath>

#include <omp.h>

#include "sphdem/errors.hpp"
#include "sphdem/pair_kernel_cache.hpp"
#include "sphdem/pair_terms.hpp"

namespace sphdem {

void DensitySettings::validate() const {
  if (method != DensityMethod::summation && method != DensityMethod::continuity)
    throw_parameter("density.method", double(int(method)), "must be summation or continuity");
  if (!(diffusion >= 0.0 && diffusion <= 1.0))
    throw_parameter("density.diffusion", diffusion, "must be in [0, 1] (delta; 0.1 is the usual value)");
}

namespace {

struct RateInput {
  const ParticleArrays& p;
  const NeighbourList& nl;
  const Domain& domain;
  const FluidModel& fluid;
  const DensitySettings& settings;
  const std::array<double, 3>& body;
  const double* u;  // liquid velocities (v(n+1) estimate); boundaries use their own velocity
};

template <bool Periodic, bool Diffusion>
void rate_pairs(const RateInput& in, ScatterBuffers& scatter, double* grad, double* value) {
  const ParticleArrays& p = in.p;
  const CubicSplineKernel kernel = in.fluid.kernel();
  const double h = kernel.h, support2 = 4.0 * h * h, eta2 = 0.01 * h * h;
  const double rho0 = in.fluid.rest_density, c0 = in.fluid.sound_speed;
  const double delta_h_c0 = in.settings.diffusion * h * c0;
  // rho^H_ji = rho0 b . (x_j - x_i) / c^2 = -hydro_scale b . x_ij (rho_mean/rho0)^(1 - gamma)
  const double hydro_scale = in.settings.hydrostatic_correction ? rho0 / (c0 * c0) : 0.0;
  const double bx = in.body[0], by = in.body[1], bz = in.body[2];
  const double* x = p.position.data();
  const double* vb = p.velocity.data();
  const double* u = in.u;
  const double* m = p.mass.data();
  const double* rho = p.density.data();
  const auto& off = in.nl.offsets();
  const auto& mid = in.nl.boundary_begin();
  const auto& idx = in.nl.indices();
  const std::size_t n = p.count;
#pragma omp parallel
  {
    double* rate = scatter.target(omp_get_thread_num());
#pragma omp for schedule(dynamic, 256)
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      double rate_i = 0.0;
      const double ui = u[3 * i], vi = u[3 * i + 1], wi = u[3 * i + 2];
      const double mi = m[i], rhoi = rho[i];
      for (std::int64_t k = off[i]; k < off[i + 1]; ++k) {
        const std::size_t j = std::size_t(idx[k]);
        double dx, dy, dz;
        in.domain.pair_separation<Periodic>(x, i, j, dx, dy, dz);
        const double r2 = dx * dx + dy * dy + dz * dz;
        double W, F;
        if (!cache_pair_kernel<true>(kernel, r2, support2, grad, value, k, W, F)) continue;
        const bool liquid_pair = k < mid[i];
        const double* uj = liquid_pair ? &u[3 * j] : &vb[3 * j];  // a wall moves with its own velocity
        const double u_dot_x = (ui - uj[0]) * dx + (vi - uj[1]) * dy + (wi - uj[2]) * dz;
        const double g = pair_terms::continuity(u_dot_x, F);
        rate_i += m[j] * g;
        if (!liquid_pair) continue;
        double rate_j = mi * g;
        if constexpr (Diffusion) {
          const double rhoj = rho[j];
          const double ratio = 0.5 * (rhoi + rhoj) / rho0, r3 = ratio * ratio * ratio;
          const double hydro_ji = -hydro_scale * (bx * dx + by * dy + bz * dz) / (r3 * r3);  // gamma = 7
          const double d = pair_terms::density_diffusion(delta_h_c0, F, r2, 1.0 / (r2 + eta2), rhoj - rhoi - hydro_ji);
          rate_i += (m[j] / rhoj) * d;
          rate_j -= (mi / rhoi) * d;
        }
        rate[j] += rate_j;
      }
      rate[i] += rate_i;
    }
  }
}

}  // namespace

void continuity_density_rate(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                             const FluidModel& fluid, const DensitySettings& settings,
                             const std::array<double, 3>& body, const double* velocity_liquid, double* rate,
                             std::vector<double>& pair_gradient, ScatterBuffers& scatter,
                             std::vector<double>& pair_value) {
  pair_gradient.resize(nl.indices().size());
  pair_value.resize(nl.indices().size());
  std::fill(rate, rate + p.count, 0.0);
  scatter.prepare(rate, p.count, 0.0);
  const RateInput in{p, nl, domain, fluid, settings, body, velocity_liquid};
  const bool periodic = domain.any_periodic();
  const bool diffusion = settings.diffusion > 0.0;
  // One instantiation per combination the engine uses; a branch inside the pair loop would cost more.
  using Fn = void (*)(const RateInput&, ScatterBuffers&, double*, double*);
  static const Fn table[2][2] = {{rate_pairs<false, false>, rate_pairs<false, true>},
                                 {rate_pairs<true, false>, rate_pairs<true, true>}};
  table[periodic][diffusion](in, scatter, pair_gradient.data(), pair_value.data());
  scatter.reduce_sum();
}

}  // namespace sphdem
