// Dummy (boundary) particles after Adami, Hu & Adams (2012): each takes the pressure extrapolated from
// the liquid around it, including the hydrostatic part (g - a_wall) . sum rho_f x_wf W_wf, the density of
// that pressure from the inverse Tait law, and a viscous velocity 2 u_wall - u_liquid that enforces
// no-slip on the wall surface.
#pragma once
#include <array>

#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"

namespace sphdem {

void update_boundary_particles(ParticleArrays& particles, const NeighbourList& neighbours,
                               const Domain& domain, const FluidModel& fluid,
                               const std::array<double, 3>& body_acceleration,
                               double* viscous_velocity);

}  // namespace sphdem
