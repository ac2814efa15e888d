// Dummy (boundary) particles after Adami, Hu & Adams (2012): each takes the pressure extrapolated from
// the liquid around it, including the hydrostatic part (g - a_wall) . sum rho_f x_wf W_wf, the density of
// that pressure from the inverse Tait law, and a viscous velocity 2 u_wall - u_liquid that enforces
// no-slip on the wall surface.
//
// The sums run over the liquid particles' boundary partners (the neighbour list stores each liquid-dummy
// pair once, in the liquid particle's list) with W cached by the density pass at the same positions, and
// are scattered to the dummies: the dummies need no lists of their own and no second kernel evaluation.
#pragma once
#include <array>
#include <vector>

#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/scatter_buffers.hpp"

namespace sphdem {

struct BoundaryWorkspace {
  std::vector<double> sums;  // per particle: sum W, sum P W, hydrostatic sum, sum u W (3)
  ScatterBuffers scatter;
};

// pair_value: W per neighbour-list entry (0 outside the support), from sum_density or
// continuity_density_rate at the current positions.
void update_boundary_particles(ParticleArrays& particles, const NeighbourList& neighbours,
                               const Domain& domain, const FluidModel& fluid,
                               const std::array<double, 3>& body_acceleration, const double* pair_value,
                               double* viscous_velocity, BoundaryWorkspace& workspace);

}  // namespace sphdem
