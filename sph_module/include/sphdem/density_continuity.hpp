// Density from the continuity equation with delta-SPH density diffusion, the alternative to summation
// (eq 3) that modern weakly compressible codes (DualSPHysics, SPHinXsys) default to:
//
//   d rho_i / dt = sum_j m_j u_ij . grad_i W_ij                                   (continuity)
//                + delta h c0 sum_j V_j psi_ij . grad_i W_ij                      (density diffusion)
//   psi_ij = 2 (rho^T_j - rho^T_i) (x_j - x_i) / (r^2 + 0.01 h^2),  V_j = m_j / rho_j,
//
// Molteni & Colagrossi (2009), Comput Phys Commun 180:861, with the hydrostatic correction of
// Fourtakas et al. (2019), Comput Fluids 190:346: rho^T_j - rho^T_i = (rho_j - rho_i) - rho^H_ji, where
// rho^H_ji = rho0 b . (x_j - x_i) / c^2 is the density difference the hydrostatic pressure gradient of
// the body force b asks for between the two particles (c^2 = c0^2 (rho_mean/rho0)^(gamma-1), Tait's
// dP/drho), so a column at rest is not diffused towards uniform density. The diffusion smooths the
// pressure noise of a weakly compressible liquid (the single-particle "layer mode" at rest, and the
// pressure spikes of impacts) without changing the mean: it is antisymmetric in (i, j), so
// sum_i V_i (d rho_i / dt)_diffusion = 0 for liquid pairs. It acts between liquid particles only; at
// walls the dummy particles take their density from the extrapolated pressure (dummy_boundary.hpp).
//
// Why it is offered: with summation, a free surface has a kernel deficit (rho < rho0 there, pressure
// clamped to 0) and the still liquid keeps a 3 % single-particle pressure noise; with continuity the
// surface keeps rho0 and diffusion removes the noise. Why it is not the default everywhere: the SPH-DEM
// coupling's eq 15 adds the solids' volume to a *summed* density, so coupled runs keep summation.
#pragma once
#include <array>
#include <vector>

#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/scatter_buffers.hpp"

namespace sphdem {

enum class DensityMethod : int { summation = 0, continuity = 1 };

struct DensitySettings {
  DensityMethod method = DensityMethod::summation;
  double diffusion = 0.1;              // delta [-] of the diffusion term (Molteni & Colagrossi: 0.1); 0 = off
  bool hydrostatic_correction = true;  // Fourtakas et al. 2019: diffuse only the non-hydrostatic part
  bool continuity() const { return method == DensityMethod::continuity; }
  void validate() const;
};

// The rate d rho / dt [kg/m^3/s] of every liquid particle (boundary entries 0), at the current positions,
// densities and velocities: liquid particles move with `velocity_liquid` (the estimate of v(n+1) the
// viscous terms see), boundary particles with their own prescribed velocity. `body` [m/s^2]: the body
// force per unit mass that sets the hydrostatic gradient. Also stores, per neighbour-list entry, F =
// (dW/dr)/r (0 outside the support) and W, exactly as sum_density() does, so the passes that follow need
// no second square root.
void continuity_density_rate(const ParticleArrays& particles, const NeighbourList& neighbours, const Domain& domain,
                             const FluidModel& fluid, const DensitySettings& settings,
                             const std::array<double, 3>& body, const double* velocity_liquid, double* rate,
                             std::vector<double>& pair_gradient, ScatterBuffers& scatter,
                             std::vector<double>& pair_value);

}  // namespace sphdem
