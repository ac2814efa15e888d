// Implicit (backward Euler) integration of the laminar viscous term, eq 7 in the Lo & Shao form, and of
// the drag external terms hand over (SPH-DEM viscous coupling, eqs 7 + 18-19), so that the step is set by
// the acoustic limit instead of the explicit viscous limit 0.125 h^2 / (lambda nu).
//
// Over one step dt, per velocity component and for every liquid particle i:
//
//   m_i v_i' + dt sum_j K_ij (v_i' - v_j') + dt sum_b K_ib (v_i' - u_b) + dt m_i gamma_i v_i'
//       = m_i v_i* + dt m_i G_i
//
// with K_ij = m_i m_j |g_ij| (g_ij the symmetric eq 7 factor of pair_terms.hpp, so K_ij = K_ji), j over
// liquid neighbours, b over boundary (dummy) neighbours with their velocity u_b held at this step's
// extrapolation, gamma_i = sum_s gamma_is the drag rate of the solids [1/s] and G_i = sum_s gamma_is U_s
// with the solids' velocities U_s held for the step. The matrix is symmetric positive definite (a
// mass-weighted graph Laplacian plus a positive diagonal), solved by conjugate gradients with a Jacobi
// preconditioner from v* as start. Pair terms are antisymmetric, so liquid momentum changes only by the
// wall and drag terms; the caller books the drag's reaction on the solids with the same v'.
//
// It is first-order operator splitting (the rest of the step stays kick-drift-kick); backward Euler is
// unconditionally stable, damps what it cannot resolve, and keeps steady states exact (Poiseuille).
// A theta-method (Crank-Nicolson) was tried and dropped: the wall particles' velocities are lagged
// (extrapolated from the liquid before the solve), and the explicit share of that term made
// Poiseuille at 12x the explicit viscous limit blow up at theta = 0.5 and lose accuracy at 0.6-0.75.
#pragma once
#include <cstddef>
#include <vector>

#include "sphdem/domain.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/scatter_buffers.hpp"

namespace sphdem {

struct ImplicitViscositySettings {
  bool enabled = false;
  double tolerance = 1e-8;   // relative residual (preconditioner norm) at which CG stops
  int max_iterations = 500;  // beyond this the step is refused as not converged
};

struct ImplicitSolveStats {
  int iterations = 0;
  double relative_residual = 0.0;
};

class ImplicitViscositySolver {
 public:
  // velocity: v* in, v' out (liquid particles only; boundaries untouched). boundary_velocity: u_b per
  // particle (3 per particle; read for boundary particles). drag_rate, drag_target: gamma_i [1/s] and G_i
  // [m/s^2] per particle (may be null: no drag). grad: (dW/dr)/r per neighbour-list entry.
  ImplicitSolveStats solve(const ParticleArrays& p, const NeighbourList& nl, const Domain& domain,
                           const FluidModel& fluid, const double* grad, const double* boundary_velocity,
                           const double* drag_rate, const double* drag_target, double dt,
                           const ImplicitViscositySettings& settings, double* velocity);

 private:
  void apply(const ParticleArrays& p, const NeighbourList& nl, const double* x, double* y);

  std::vector<double> coef_;  // dt K_ij per neighbour-list entry (liquid and boundary entries)
  std::vector<double> diag_;  // D_i = m_i (1 + dt gamma_i) + sum of dt K over all of i's pairs
  std::vector<double> b_, r_, z_, d_, q_;
  ScatterBuffers scatter_;
};

}  // namespace sphdem
