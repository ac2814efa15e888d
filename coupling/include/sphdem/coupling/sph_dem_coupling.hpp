// Two-way SPH-DEM coupling of Zhu, Wu & Yin (2021), sec 2.3, as an ExternalTerm of the SPH core. The solids
// are spheres handed over by a DEM backend every step (positions, velocities, radii, and optionally the
// DEM masses; SI); nothing here knows which DEM code that is. Only liquid particles
// (ParticleKind::fluid) interact with spheres.
//
// Per step, at the positions of the core's compute_rates():
//  add_density      eq 15: rho_i += sum_s m_s W(|x_i - X_s|), m_s = rho_l0 (4/3) pi R_s^3 (liquid mass of
//                   the sphere's volume), and eq 20: Phi_i = solid part / (liquid part + solid part), the
//                   liquid part being the density the core summed. finite_volume (default): rho_l0 B_is
//                   instead of m_s W_is, and Phi_i = sum_s B_is (the solid share of the kernel volume).
//  add_acceleration each sphere's pressure P_s is the Shepard average sum_i P_i W_is / sum_i W_is of its
//                   liquid neighbours (so a sphere in still liquid carries the hydrostatic pressure at
//                   its centre), rho_s the inverse Tait law of P_s; a sphere without liquid neighbours
//                   has P_s = 0, rho_s = rho_l0 and feels no force. For each liquid-sphere pair within 2h:
//                     pressure, eq 6:  a_i += -m_s (P_i/rho_i^2 + P_s/rho_s^2) grad_i W_is
//                   finite_volume (default): W_is -> B_is / V (sphere_volume_kernel.hpp), pairs within
//                   R + 2h, P_s and the gradient G_s from a weighted linear fit, the slope term
//                   -(1/rho_l0) T(d) G_s added to the pair, and the sphere's share of the uniform part
//                   handed back to the liquid (balance_uniform_pressure): buoyancy rho_l g V at any R / h.
//                     drag:            a_i += -gamma_is (u_i - U_s), gamma_is >= 0 [1/s], by the drag law:
//                       "kozeny_carman" (default, darcy.hpp): each sphere has the drag coefficient
//                         K_s = 6 pi rho_l nu R (1 - Phi_s) F_hat(Phi_s): Stokes for a lone sphere,
//                         Kozeny-Carman's permeability in a bed, independent of h. Phi_s is the mean of
//                         eq 20's Phi_i over its liquid neighbours weighted by w_is = (m_i / rho_i) W_is, and
//                         K_s is shared among them by the same weights: gamma_is = K_s w_is / (m_i sum_j w_js);
//                       "paper": eq 7 in the Lo & Shao form the paper cites (eq 7 as printed omits u_is),
//                         times lambda(Phi_i) of eqs 18-19 and k_visc:
//                         gamma_is = -k_visc lambda 4 m_s nu (x_is . grad_i W_is) / ((rho_i + rho_s)(r^2 + 0.01 h^2))
//                   and the sphere receives exactly -m_i times that contribution, so liquid + solids
//                   conserve linear momentum to round-off. Torque is ignored, as in the paper.
//  DEM relaxation   with the DEM masses M_s and step dt given, every pair rate of sphere s is multiplied
//                   by phi(K_s dt / M_s) (darcy.hpp), K_s = sum_i m_i gamma_is, and the sphere also gets
//                   -(1 - phi)(F_other + F_p): F_p its eq 6 pressure force, F_other the DEM's other forces
//                   on it that the backend hands over (CoupledLiquid: the weight). The DEM's explicit step
//                   v' = v + dt (F_other + F)/M is then the exact solution of
//                   M dv/dt = F_other + F_p + K (u - v) over dt for constant forces and u, at any K dt / M:
//                   no overshoot, and the right slip (F_other + F_p) / K in steady state. The liquid books
//                   the opposite of both parts, the second shared among the sphere's pairs by their drag
//                   (m_i gamma_is / K_s), so momentum stays exact.
//  (implicit)       with the core's implicit viscosity the drag leaves add_acceleration: its rates go to
//                   the backward-Euler solve and its reaction is booked from the solved velocities.
//  stable_time_step dt <= 0.5 / max_i beta_i, beta_i = sum_s gamma_is: the explicit bound of the drag on
//                   the liquid side (none when the drag is implicit).
//
// Neighbours: a linked-cell grid over the spheres (cells >= 2h), rebuilt in set_spheres(), queried once
// per liquid particle in add_density(); W and (dW/dr)/r of every pair are cached for add_acceleration()
// (same positions within one step). With no sphere within 2h of the liquid a step costs one box or
// cell-mask test per liquid particle. Pairs are kept in liquid order and, transposed, in sphere order, so
// sphere sums need no atomics and every result is bitwise independent of the thread count.
#pragma once
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include "sphdem/coupling/sphere_volume_kernel.hpp"
#include "sphdem/cubic_spline_kernel.hpp"
#include "sphdem/domain.hpp"
#include "sphdem/external_term.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/tait_eos.hpp"

namespace sphdem::coupling {

// SI throughout. The four liquid quantities have no default on purpose: they must match the liquid's
// FluidModel (from_fluid() copies them), or the solids would see another kernel and another EOS.
// How the liquid-sphere drag is modelled (see the header comment). Both keep eq 6 for the pressure.
enum class DragLaw { kozeny_carman, paper };
// How a sphere enters the liquid's kernel sums (eq 15 and eq 6); see sphere_volume_kernel.hpp.
//   finite_volume (default): the kernel convolved with the ball, B(x_i - X), with the pressure inside the
//     ball taken linear (P_s + G_s . z, fitted to the liquid around it): the sphere displaces exactly its
//     volume, so its buoyancy is rho_l g V at any R / h. Support R + 2h.
//   point: eq 15 as printed, m_s W(|x_i - X|) with m_s = rho_l0 V, and eq 6 with P_s the Shepard average;
//     right only for R << h (0.78 of the buoyancy at R = dx, 0.42 at R = 2 dx, measured). Support 2h.
enum class SphereModel { finite_volume, point };

struct CouplingParameters {
  double liquid_rest_density = 0.0;  // rho_l0 [kg/m^3] (eq 15 mass, Tait rest density)
  double sound_speed = 0.0;          // c0 [m/s] of the Tait law that gives rho_s from P_s
  double kinematic_viscosity = 0.0;  // nu [m^2/s] in eq 7 (0 switches the drag off)
  double smoothing_length = 0.0;     // h [m]; cubic spline, support 2h, as the liquid
  DragLaw drag_law = DragLaw::kozeny_carman;
  SphereModel sphere_model = SphereModel::finite_volume;
  double viscous_multiplier = 1.0;   // k_visc [-]: the lone sphere's Stokes term (paper law: eq 7's multiplier,
                                     // ~3.08 for the paper's settling sphere)
  double kozeny_carman_multiplier = 1.0;  // c_KC [-] of the default law; 1 = Kozeny-Carman's 180 / d^2
  double darcy_constant = 0.0;       // C [m^2] of eq 19, paper law only (paper: 8.07e-7 with R = 0.5 m)
  bool clamp_negative_pressure = true;  // P_s >= 0, as the liquid's clamp

  // Throws ParameterError naming the parameter.
  void validate() const;
  // rho0, c0, nu, h and the pressure clamp of the liquid; default drag law, k_visc = c_KC = 1, C = 0.
  static CouplingParameters from_fluid(const FluidModel& fluid);
};

class SphDemCoupling : public ExternalTerm {
 public:
  // domain: only its periodic axes matter (minimum-image separations, sphere positions wrapped); a
  // periodic axis must be at least 4h long so a pair has one image within the support.
  explicit SphDemCoupling(const CouplingParameters& parameters, const Domain& domain = Domain{});

  std::string name() const override;
  void add_density(const ParticleArrays& particles, double* density) override;
  void add_acceleration(const ParticleArrays& particles, const double* viscous_velocity,
                        double* acceleration) override;
  double stable_time_step() const override { return stable_dt_; }
  // Particle shifting: the spheres' share of each liquid particle's concentration gradient, sum_s grad_i
  // B_is (point: V_s grad W_is), and of its divergence of position, taken as 3 B_is (the liquid's bulk
  // value weighted by the kernel share the sphere fills; exact when the ball covers the support), so
  // the liquid is neither shifted into a sphere nor taken for a free surface beside one.
  void add_shifting_sums(const ParticleArrays& particles, double* sums) override;
  // The step an explicit drag would be held to, 0.5 / max_i sum_j |drag rate| [s], also when the drag is
  // implicit (then it does not bound the step): what the implicit solve buys, reported by the runs.
  double explicit_drag_limit() const { return explicit_drag_limit_; }
  // Implicit drag (the core integrates it with its implicit viscosity): add_acceleration then applies
  // the pressure part only, the drag rates go to the solve, and the spheres' drag reaction is booked
  // with the solved velocities, so momentum is still exchanged exactly.
  void set_implicit_drag(bool enabled) override { implicit_drag_ = enabled; }
  void add_implicit_drag(const ParticleArrays& particles, double* rate, double* target) const override;
  void finish_implicit_drag(const ParticleArrays& particles, const double* velocity) override;

  // The solids of this step: position and velocity 3 per sphere (xyz interleaved), radius 1 per sphere,
  // and optionally the DEM mass 1 per sphere [kg] (nullptr, 0 or inf: a sphere the DEM does not move,
  // whose drag needs no relaxation factor); SI. Copied; the grid is rebuilt here. Throws ParameterError
  // for a non-finite value, radius <= 0 or a negative mass.
  void set_spheres(const double* position, const double* velocity, const double* radius, std::size_t count,
                   const double* mass = nullptr);
  // The DEM step [s] over which the DEM integrates the drag (0: no relaxation factor, the drag as is).
  void set_dem_time_step(double dt);
  // The DEM's other forces on each sphere this step [N], 3 per sphere, for the relaxation (CoupledLiquid
  // hands the weight; sphdem/coupling/coupled_liquid.py says why not the contacts). nullptr: zero. Call after
  // set_spheres().
  void set_sphere_other_forces(const double* force, std::size_t count);
  double dem_time_step() const { return dem_dt_; }
  void set_domain(const Domain& domain);

  const CouplingParameters& parameters() const { return params_; }
  const Domain& domain() const { return domain_; }
  std::size_t sphere_count() const { return radius_.size(); }
  // Force of the liquid on each sphere from the last add_acceleration() [N], 3 per sphere.
  const std::vector<double>& sphere_forces() const { return force_; }
  // Phi (eq 20) per particle from the last add_density() [-]; 0 for boundary particles and liquid
  // without a sphere within 2h. Sized to the particle count.
  const std::vector<double>& solid_fraction() const { return phi_; }
  // P_s [Pa] and rho_s [kg/m^3] of each sphere from the last add_acceleration().
  const std::vector<double>& sphere_pressure() const { return sphere_pressure_; }
  // G_s [Pa/m], 3 per sphere: the liquid's pressure gradient at the sphere (finite_volume; 0 for point).
  const std::vector<double>& sphere_pressure_gradient() const { return sphere_gradient_; }
  const std::vector<double>& sphere_density() const { return sphere_density_; }
  // Drag coefficient K of each sphere from the last add_acceleration() [kg/s]: the sum over its pairs of
  // m_i x (drag rate), so its drag is K (u - U) for a uniform liquid velocity u; the relaxation factor,
  // when set, is included. A DEM that integrates K explicitly over dt is stable only for K dt / M < 2;
  // with the factor, K dt / M = 1 - exp(-x) < 1 always.
  const std::vector<double>& sphere_drag_coefficients() const { return sphere_drag_; }
  // Phi_s of each sphere (default drag law; 0 for the paper law) from the last add_acceleration() [-].
  const std::vector<double>& sphere_solid_fraction() const { return sphere_phi_; }
  // The relaxation factor phi(x) of each sphere from the last add_acceleration() (1 without masses/dt).
  const std::vector<double>& sphere_relaxation() const { return sphere_relaxation_; }
  // Liquid-sphere pairs within 2h found at the last add_density() (or add_acceleration() rebuild).
  std::size_t pair_count() const { return pair_sphere_.size(); }

 private:
  struct ThreadPairs {
    std::vector<std::int32_t> liquid_count;  // pairs of each touched liquid particle
    std::vector<std::size_t> liquid;
    std::vector<std::int32_t> sphere;
    std::vector<double> w, f, ma, mb;
  };

  void assign_volume_kernels();
  void fit_sphere_pressures(const ParticleArrays& particles);
  void balance_uniform_pressure(const ParticleArrays& particles, double* acceleration);
  void build_grid();
  void find_pairs(const ParticleArrays& particles);
  void reset_solid_fraction(std::size_t count);
  template <class Visit>
  void for_each_candidate(const double* x, Visit&& visit) const;

  CouplingParameters params_;
  Domain domain_;
  CubicSplineKernel kernel_;
  TaitEquationOfState eos_;
  double support2_;

  // Spheres (positions wrapped on periodic axes). Their kernel weight enters eq 15 and eq 6 times rho_l0:
  // the sphere stands for the liquid its volume holds at rest density; in a column compressed by
  // delta rho / rho (<= 1 % by WCSPH's design) its buoyancy is short by the same fraction: measured -0.6 %
  // at 0.24 m depth, c0 = 20 m/s. Taking the density from the previous step's pressures removed that, but
  // made every evaluation depend on the last one's pressures: not kept.
  std::vector<double> position_, velocity_, radius_, dem_mass_;
  std::vector<double> sphere_gradient_;          // G_s [Pa/m], 3 per sphere
  // finite_volume: one tabulated kernel per distinct radius (radii equal to 1e-4 share one), and the
  // index of each sphere's.
  std::vector<SphereVolumeKernel> volume_kernels_;
  std::unordered_map<long long, std::int32_t> volume_kernel_index_;  // key: round(ln R / ln(1 + 1e-4))
  std::vector<std::int32_t> kernel_of_;
  double max_reach_ = 0.0;                      // largest pair distance: 2h (+ largest R, finite_volume)
  std::vector<double> force_, sphere_pressure_, sphere_density_, sphere_drag_, sphere_relaxation_;
  std::vector<double> other_force_;   // F_other, 3 per sphere (empty: zero)
  std::vector<double> sphere_phi_;    // Phi_s of the default drag law
  std::vector<double> transfer_;      // (1 - phi)(F_p + F_other) / K [m/s^2 per 1/s], 3 per sphere
  double dem_dt_ = 0.0;

  // Linked cells over the spheres; non-periodic axes span the spheres' bounding box.
  double cell_origin_[3] = {0, 0, 0}, cell_width_[3] = {1, 1, 1}, inv_cell_width_[3] = {1, 1, 1};
  double reach_lo_[3] = {0, 0, 0}, reach_hi_[3] = {0, 0, 0};  // sphere box +- 2h (non-periodic axes)
  int cells_[3] = {0, 0, 0};
  int reach_cells_[3] = {1, 1, 1};
  bool all_cells_[3] = {false, false, false};
  std::vector<std::int64_t> cell_start_;
  std::vector<std::int32_t> cell_sphere_;      // sphere of each cell-sorted slot
  std::vector<std::uint8_t> near_cell_;        // 1: a sphere lies within reach_cells_ of the cell
  std::vector<double> sorted_position_;        // their positions, 3 per slot

  // Pairs grouped by liquid particle (ascending index) and, transposed, by sphere.
  std::vector<std::size_t> touched_;         // liquid particles with at least one sphere in range
  std::vector<std::int64_t> touched_start_;  // their pairs: [touched_start_[t], touched_start_[t+1])
  std::vector<std::size_t> pair_liquid_;
  std::vector<std::int32_t> pair_sphere_;
  std::vector<double> pair_w_, pair_f_;      // B and (dB/dr)/r (point: V W and V (dW/dr)/r)
  std::vector<double> pair_ma_, pair_mb_;    // the first moment's a = m/r and b = (m' - m/r)/r^2 (finite_volume)
  std::vector<double> pair_force_;           // force on the sphere [N], 3 per pair
  std::vector<double> pair_gamma_;           // implicit drag: gamma of the pair [1/s]
  bool implicit_drag_ = false;
  std::vector<std::int64_t> sphere_start_;
  std::vector<std::int64_t> sphere_pair_;
  std::vector<ThreadPairs> thread_;

  std::vector<double> phi_;
  bool shifting_pairs_current_ = false;  // the pairs of the last add_acceleration, for add_shifting_sums
  std::size_t pairs_for_count_ = 0;
  bool pairs_valid_ = false;
  double stable_dt_;
  double explicit_drag_limit_ = std::numeric_limits<double>::infinity();
};

}  // namespace sphdem::coupling
