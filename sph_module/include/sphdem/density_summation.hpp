// Density by summation, eq 3: rho_i = m_i W(0) + sum_j m_j W_ij over liquid and boundary neighbours.
// Solids (eq 15) are added afterwards by the coupling's own density contribution, so this loop does not
// know about them.
#pragma once
#include <vector>

#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/scatter_buffers.hpp"

namespace sphdem {

// Writes density[i] for liquid particles; boundary entries are left alone. Also stores, per neighbour
// list entry of a liquid particle, F = (dW/dr)/r (0 outside the support), so the force pass that
// follows at the same positions needs no second square root.
// It also stores W per entry (0 outside the support), which the dummy particles' extrapolation and
// particle shifting's clustering weight read.
void sum_density(const ParticleArrays& particles, const NeighbourList& neighbours, const Domain& domain,
                 const CubicSplineKernel& kernel, double* density, std::vector<double>& pair_gradient,
                 ScatterBuffers& scatter, std::vector<double>& pair_value);

}  // namespace sphdem
