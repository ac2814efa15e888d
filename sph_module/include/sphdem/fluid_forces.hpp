// The liquid-liquid and liquid-boundary pair terms, fused in one loop over the neighbour list so that
// each pair is visited once per step (the terms themselves are the small inline functions in
// pair_terms.hpp, one per physical term).
#pragma once
#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/scatter_buffers.hpp"

#include <vector>

namespace sphdem {

// Scratch arrays reused from step to step (no allocation in the hot path).
struct PairForceWorkspace {
  std::vector<double> p_over_rho2, rate;
  ScatterBuffers acc_scatter, rate_scatter;
};

// Adds to `acceleration` (3 per particle, fluid entries only; must start at zero for boundaries) the pressure gradient (eq 6), the
// laminar viscosity (eq 7, Lo & Shao) and, if alpha > 0, Monaghan's artificial viscosity.
// `pair_gradient` is F = (dW/dr)/r per list entry, from sum_density. `viscous_velocity` is the velocity each particle shows to velocity-dependent terms.
// Returns the acoustic time-step bound of eq 23, min_i h / (c0 + h max_j |u_ij . x_ij| / x_ij^2) [s].
double add_fluid_pair_forces(const ParticleArrays& particles, const NeighbourList& neighbours,
                             const Domain& domain, const FluidModel& fluid,
                             const double* pair_gradient, const double* viscous_velocity,
                             double* acceleration, PairForceWorkspace& workspace);

}  // namespace sphdem
