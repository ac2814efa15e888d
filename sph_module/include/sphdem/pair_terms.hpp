// One physical pair term per function, each returning the factor g_ij that is symmetric in (i, j):
// particle i gains m_j g_ij (times x_ij or u_ij) and particle j loses m_i g_ij of the same vector, so
// pair forces cancel exactly and an isolated liquid conserves linear momentum to round-off.
// Conventions: x_ij = x_i - x_j, u_ij = u_i - u_j, grad_i W_ij = F x_ij with F = (dW/dr)/r < 0.
// The caller supplies reciprocals it has already formed, so that each pair costs one division.
#pragma once

namespace sphdem::pair_terms {

// Pressure gradient, eq 6: a_i += m_j g x_ij, with p_over_rho2 = P/rho^2 of each particle.
inline double pressure(double p_over_rho2_i, double p_over_rho2_j, double F) {
  return -(p_over_rho2_i + p_over_rho2_j) * F;
}

// Laminar viscosity, eq 7 (Lo & Shao 2002): a_i += m_j g u_ij. The paper prints eq 7 without u_ij;
// the term it cites is 4 m_j nu (x_ij . grad W) / ((rho_i + rho_j)(r^2 + 0.01 h^2)) u_ij.
// inv_rho_sum = 1/(rho_i + rho_j), inv_r2_eta2 = 1/(r^2 + 0.01 h^2).
inline double laminar_viscosity(double nu, double r2, double F, double inv_rho_sum, double inv_r2_eta2) {
  return 4.0 * nu * (F * r2) * inv_rho_sum * inv_r2_eta2;
}

// Monaghan (1992) artificial viscosity for approaching pairs: a_i += m_j g x_ij.
// Pi_ij = -alpha c0 mu_ij / rho_mean, mu_ij = h u_ij.x_ij / (r^2 + eta^2), rho_mean = (rho_i + rho_j)/2.
// Zero for separating pairs (u_ij . x_ij >= 0); the sign test is a select, so pair loops do not branch on it.
inline double artificial_viscosity(double alpha, double c0, double h, double u_dot_x, double F,
                                   double inv_rho_sum, double inv_r2_eta2) {
  const double mu = h * u_dot_x * inv_r2_eta2;
  const double pi_ij = -alpha * c0 * mu * 2.0 * inv_rho_sum;
  const double value = -pi_ij * F;
  return u_dot_x < 0.0 ? value : 0.0;
}

}  // namespace sphdem::pair_terms

namespace sphdem::pair_terms {

// Continuity equation, the time derivative of eq 3: d rho_i/dt += m_j g with g = u_ij . grad_i W_ij
// = F (u_ij . x_ij), the same for both particles of a pair.
inline double continuity(double u_dot_x, double F) { return F * u_dot_x; }

// delta-SPH density diffusion (density_continuity.hpp): d rho_i/dt += V_j g with
// g = delta h c0 psi_ij . grad_i W_ij = -2 delta h c0 F r^2 / (r^2 + 0.01 h^2) (rho_j - rho_i - rho^H_ji),
// and particle j gains V_i times minus the same g (rho^H_ij = -rho^H_ji): positive where the
// neighbour is denser than the hydrostatic profile asks, since F < 0.
inline double density_diffusion(double delta_h_c0, double F, double r2, double inv_r2_eta2, double excess_ji) {
  return -2.0 * delta_h_c0 * F * r2 * inv_r2_eta2 * excess_ji;
}

}  // namespace sphdem::pair_terms
