// Particle shifting (Lind et al. 2012, J Comput Phys 231:1499; the Fickian form for weakly
// compressible SPH of Skillen et al. 2013 and Sun et al. 2017): each drift moves a liquid particle a
// little down its concentration gradient, dr_i = -D grad C_i with grad C_i = sum_j V_j grad W_ij and
// D = A h U dt, U the liquid's largest speed this step relative to its mean velocity. A sheared or
// stirred liquid then keeps a near-uniform particle distribution instead of breaking into
// particle-scale clusters, the disorder that viscosity otherwise drains as if it were flow (a vortex
// decayed 3.5x too fast without it). Not energy-conserving: in an impact (a drop hitting a floor at
// Mach 0.17) it moved particles out of the compressed zone and added 18 % to the energy, so it is off
// by default.
// The velocity is not corrected for the shift, so linear momentum stays exact.
//
// Free surface (Lind et al. 2012, sec 3.3): where the particle cloud is incomplete, grad C points into
// the liquid and a plain shift would push particles out through the surface. The divergence of
// position, div r_i = -sum_j V_j r_ij . grad W_ij (3 inside the liquid), finds those particles: below
// `surface_divergence` only the shift along the surface is kept (its component along grad C is
// removed); below `isolated_divergence` (a splash droplet) there is no shift. Dummy wall particles
// count as neighbours, so a liquid beside them is not a surface; beside spring-dashpot walls it is,
// and there the shift stays tangential too.
#pragma once
#include <vector>

#include "sphdem/cubic_spline_kernel.hpp"
#include "sphdem/domain.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/scatter_buffers.hpp"

namespace sphdem {

struct ParticleShiftingSettings {
  bool enabled = false;
  double coefficient = 4.0;           // A in D = A h U dt [-] (Sun et al. 2017's CFL Ma (2h)^2 is A = 4)
  double surface_divergence = 2.75;   // div r below this: near the free surface (3-D; 1.5 in 2-D codes)
  double isolated_divergence = 1.5;   // div r below this: an isolated particle, not shifted
  double max_shift_fraction = 0.1;    // |dr| <= this x h per step: a guard against a gradient spike
  // Sun et al. 2017's anti-clustering weight on each pair's gradient, 1 + R (W_ij / W(dx))^4: pairs
  // closer than the lattice spacing push apart harder. 0 = Lind's plain gradient.
  double clustering_weight = 0.2;     // R [-] (Sun et al. 2017's value)
  double spacing = 0.0;               // dx [m], the reference distance of that weight
  void validate() const;
};

// Per liquid particle: the concentration gradient sum_j V_j grad W_ij [1/m] (3 values) and div r [-]
// (1 value), from the pair gradients F = (dW/dr)/r the density pass stored per neighbour-list entry.
// Terms outside the core (the coupling's spheres) add their share afterwards (ExternalTerm).
struct ShiftingSums {
  std::vector<double> values;  // 4 per particle: grad C (x, y, z), div r
  ScatterBuffers scatter;
};

// pair_value: W per entry from the density pass (needed when clustering_weight > 0).
void sum_shifting_terms(const ParticleArrays& particles, const NeighbourList& neighbours, const Domain& domain,
                        const CubicSplineKernel& kernel, const ParticleShiftingSettings& settings,
                        const double* pair_gradient, const double* pair_value, ShiftingSums& sums);

// U of D = A h U dt: the largest liquid speed relative to the liquid's mean velocity [m/s], so that
// a liquid in uniform motion (a falling drop) is not shifted: translation does not disorder it.
double shifting_speed(const ParticleArrays& particles);

// The shift of each liquid particle for a step of dt [s] (3 per particle, zero for boundaries), with
// U = max_speed [m/s] and h [m].
void shifting_displacements(const ParticleArrays& particles, const ShiftingSums& sums,
                            const ParticleShiftingSettings& settings, double h, double max_speed, double dt,
                            std::vector<double>& shift);

}  // namespace sphdem
