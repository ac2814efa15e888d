// One liquid simulation: the ordered step, read top to bottom in Simulation::compute_rates():
// neighbours -> density (summed, or its rate for continuity; then external terms) -> equation of state -> boundary particles ->
// pair forces -> walls -> external accelerations -> body force -> time-step bounds.
// Time integration is kick-drift-kick leapfrog (velocity Verlet), symplectic for the conservative part.
#pragma once
#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "sphdem/density_continuity.hpp"
#include "sphdem/domain.hpp"
#include "sphdem/dummy_boundary.hpp"
#include "sphdem/external_term.hpp"
#include "sphdem/fluid_forces.hpp"
#include "sphdem/scatter_buffers.hpp"
#include "sphdem/fluid_model.hpp"
#include "sphdem/implicit_viscosity.hpp"
#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"
#include "sphdem/particle_shifting.hpp"
#include "sphdem/stability_check.hpp"
#include "sphdem/time_step_control.hpp"
#include "sphdem/wall_contact.hpp"
#include "sphdem/wall_primitives.hpp"

namespace sphdem {

struct SimulationConfig {
  FluidModel fluid;
  Domain domain;
  std::array<double, 3> gravity{0, 0, 0};     // [m/s^2], counted in the potential energy
  std::array<double, 3> body_force{0, 0, 0};  // extra body force per unit mass [m/s^2]
  std::vector<WallPrimitive> walls;
  WallContactLaw wall_contact;
  TimeStepSettings time;
  StabilityLimits limits;
  double neighbour_skin = -1.0;  // [m]; < 0 means h/4
  // Backward-Euler viscosity and drag (implicit_viscosity.hpp): the viscous and drag step bounds go away.
  ImplicitViscositySettings implicit_viscosity;
  // Particle shifting in each drift (particle_shifting.hpp); off unless the scene turns it on.
  ParticleShiftingSettings shifting;
  // Summation (eq 3, the paper's and the coupling's) or continuity with delta-SPH diffusion.
  DensitySettings density;
};

struct Diagnostics {
  double time, dt, kinetic_energy, potential_energy, max_speed, max_density_error,
      mean_density_error, neighbours_per_particle;
  std::array<double, 3> momentum;
  std::string dt_bound;  // which bound sets the step
  int implicit_iterations;  // CG iterations of the last implicit viscosity solve (0 = explicit)
  double explicit_viscous_limit;  // 0.125 h^2 / nu [s], the step an explicit viscosity would be held to
};

class Simulation {
 public:
  Simulation(ParticleArrays particles, SimulationConfig config);

  // Advances until time >= end_time or max_steps steps were taken; returns steps taken. On an
  // instability the last good state is restored and InstabilityError is thrown.
  long advance(double end_time, long max_steps);
  void step() { begin_step(); end_step(); }
  // The step in two halves, for coupled runs: begin_step() kicks and drifts the liquid to t + dt;
  // the DEM side may then update its state (external terms see it); end_step() evaluates the rates
  // at t + dt, kicks, checks the invariants and chooses the next dt.
  void begin_step();
  void end_step();
  // Re-evaluates density, pressure and accelerations at the current state (after an external term
  // changed, e.g. new sphere positions before the first coupled step). With the implicit viscosity the
  // terms' drag reaction is booked at the current velocities (no solve happens here).
  void refresh_rates();
  // Imposes the next step size (a coupled run follows the DEM's step); refused above the stable limit.
  void set_time_step(double dt);
  // Moves wall `index` (a moving blade): its pose and rigid velocity take effect from the next force
  // evaluation. The shape must stay the same; axes must be orthonormal.
  void set_wall(std::size_t index, const WallPrimitive& wall);
  // Checkpoint support. rebuild_neighbours() sorts and rebuilds now, as a new Simulation built from the
  // saved arrays will: a run that checkpoints and one restarted from the checkpoint then share their
  // neighbour lists and particle order, and stay bitwise identical (one thread; with more, the runs
  // differ at round-off as any two multi-threaded runs do).
  // restore_clock() sets time [s], next dt [s] and step count of a restarted run.
  void rebuild_neighbours();
  void restore_clock(double time, double dt, long steps);
  std::vector<double>& viscous_velocity() { return viscous_velocity_; }

  void add_external_term(std::shared_ptr<ExternalTerm> term);
  Diagnostics diagnostics() const;

  ParticleArrays& particles() { return particles_; }
  const SimulationConfig& config() const { return config_; }
  double time() const { return time_; }
  long step_count() const { return steps_; }
  double dt() const { return dt_; }
  const TimeStepBounds& bounds() const { return bounds_; }
  const NeighbourList& neighbours() const { return neighbours_; }
  // Particle shifting's grad C [1/m] and div r [-] per particle at the current positions (4 each;
  // empty with shifting off), for diagnostics and tests.
  const std::vector<double>& shifting_sums() const { return shifting_sums_.values; }
  // A restart restores the sums its checkpoint saved (the next drift uses them before any evaluation).
  void set_shifting_sums(const std::vector<double>& sums);
  // With continuity density: d rho/dt [kg/m^3/s] per particle at the last evaluation (the next step's
  // first half-kick of the density uses it; a checkpoint saves it). Empty with summation.
  std::vector<double>& density_rate() { return density_rate_; }
  // The largest step the current state allows with courant_max, and the bound that sets it.
  double stable_limit(std::string* which = nullptr) const;
  // The one test of a step against that limit (a fixed dt, an imposed one): "" if dt fits, else why not.
  std::string beyond_stable_limit(double dt) const;
  // Accumulated wall time per stage of the step [s], for benchmarks ("where the time goes").
  const std::map<std::string, double>& stage_seconds() const { return stage_seconds_; }

 private:
  void validate() const;
  void compute_rates();
  double choose_dt() const;
  void save_state();
  // Reorders every per-particle array (and the saved state) by `order`; particle ids travel along.
  void sort_particles(const std::vector<std::int32_t>& order);
  void restore_state();

  ParticleArrays particles_;
  SimulationConfig config_;
  NeighbourList neighbours_;
  std::vector<std::shared_ptr<ExternalTerm>> external_terms_;
  ScatterBuffers density_scatter_;  // the density pass: summed density or, with continuity, its rate
  ImplicitViscositySolver implicit_solver_;
  ImplicitSolveStats implicit_stats_;
  std::vector<double> drag_rate_, drag_target_;
  PairForceWorkspace pair_workspace_;
  std::vector<double> pair_gradient_;    // (dW/dr)/r per neighbour-list entry, this step
  std::vector<double> pair_value_;       // W per entry (the dummies' extrapolation, shifting's clustering weight)
  BoundaryWorkspace boundary_work_;
  std::vector<double> viscous_velocity_;  // velocity shown to viscous terms (estimate of v(n+1))
  ShiftingSums shifting_sums_;           // grad C and div r at the current positions (shifting on)
  std::vector<double> shift_;            // this drift's shift per particle [m]
  std::vector<double> density_rate_;     // continuity: d rho/dt at the last evaluation [kg/m^3/s]
  std::vector<double> density_half_;     // continuity: rho(n+1/2) during a step [kg/m^3]
  TimeStepBounds bounds_;
  double time_ = 0.0, dt_ = 0.0;
  double step_dt_ = 0.0;  // dt of the step begun by begin_step()
  long steps_ = 0;
  std::map<std::string, double> stage_seconds_;
  // Last good state, restored when a step breaks an invariant.
  std::vector<double> saved_x_, saved_v_, saved_a_, saved_rho_, saved_p_, saved_rate_;
  double saved_time_ = 0.0, saved_dt_ = 0.0;
};

}  // namespace sphdem
