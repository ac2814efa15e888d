#include "sphdem/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <omp.h>

#include "sphdem/density_summation.hpp"
#include "sphdem/dummy_boundary.hpp"
#include "sphdem/errors.hpp"
#include "sphdem/fluid_forces.hpp"

namespace sphdem {

namespace {
// Adds the wall time since construction to one stage's total when it goes out of scope.
class StageTimer {
 public:
  StageTimer(std::map<std::string, double>& totals, const char* stage)
      : total_(totals[stage]), start_(omp_get_wtime()) {}
  ~StageTimer() { total_ += omp_get_wtime() - start_; }

 private:
  double& total_;
  double start_;
};

double default_skin(const SimulationConfig& c) {
  // A quarter of h: fast flows (dam break, mixer) then rebuild every ~10-15 steps instead of every
  // 5, for 7 % longer lists.
  return c.neighbour_skin >= 0 ? c.neighbour_skin : 0.25 * c.fluid.smoothing_length;
}
}  // namespace

Simulation::Simulation(ParticleArrays particles, SimulationConfig config)
    : particles_(std::move(particles)),
      config_(std::move(config)),
      neighbours_((config_.fluid.validate(), 2.0 * config_.fluid.smoothing_length), default_skin(config_)) {
  validate();
  viscous_velocity_ = particles_.velocity;
  // Boundary particles start at rest density until the first extrapolation; with continuity the liquid
  // starts there too (a caller may then set a hydrostatic profile and refresh_rates()).
  const bool continuity = config_.density.continuity();
  for (std::size_t i = 0; i < particles_.count; ++i)
    if (continuity || !particles_.is_fluid(i)) particles_.density[i] = config_.fluid.rest_density;
  if (continuity) density_rate_.assign(particles_.count, 0.0);
  compute_rates();
  if (config_.time.fixed_dt > 0.0) {
    const std::string why = beyond_stable_limit(config_.time.fixed_dt);
    if (!why.empty()) throw_parameter("dt", config_.time.fixed_dt, why);
  }
  dt_ = choose_dt();
  save_state();
}

void Simulation::validate() const {
  const auto& p = particles_;
  const auto& c = config_;
  if (p.count == 0) throw ParameterError("the scene has no particles");
  std::size_t fluid = 0;
  for (std::size_t i = 0; i < p.count; ++i) {
    if (!(p.mass[i] > 0.0)) throw_parameter("mass of particle " + std::to_string(p.id[i]), p.mass[i], "must be > 0 kg");
    const double* x = &p.position[3 * i];
    if (!std::isfinite(x[0] + x[1] + x[2]))
      throw_parameter("position of particle " + std::to_string(p.id[i]), "non-finite", "must be finite");
    if (!c.domain.contains(x)) {
      std::ostringstream os;
      os << "(" << x[0] << ", " << x[1] << ", " << x[2] << ")";
      throw_parameter("position of particle " + std::to_string(p.id[i]), os.str(), "is outside the domain box");
    }
    if (!p.is_fluid(i)) continue;
    ++fluid;
    const Eigen::Vector3d xi(x[0], x[1], x[2]);
    Eigen::Vector3d n;
    for (std::size_t w = 0; w < c.walls.size(); ++w)
      if (c.walls[w].signed_distance(xi, n, c.fluid.smoothing_length) < 0.0) {  // only the side matters
        std::ostringstream os;
        os << "(" << x[0] << ", " << x[1] << ", " << x[2] << ") m";
        throw_parameter("position of liquid particle " + std::to_string(p.id[i]), os.str(),
                        "is behind wall '" + c.walls[w].name + "' (outside the liquid region)");
      }
  }
  if (fluid == 0) throw ParameterError("the scene has no liquid particles");
  for (int a = 0; a < 3; ++a)
    if (!(c.domain.hi[a] > c.domain.lo[a]))
      throw_parameter("domain.hi[" + std::to_string(a) + "]", c.domain.hi[a], "must exceed domain.lo");
  if (c.wall_contact.enabled()) {
    if (!(c.wall_contact.contact_radius > 0))
      throw_parameter("wall_contact.contact_radius", c.wall_contact.contact_radius, "must be > 0 m");
    if (c.wall_contact.damping < 0) throw_parameter("wall_contact.damping", c.wall_contact.damping, "must be >= 0 N s/m");
  }
  const auto& t = c.time;
  if (!(t.courant > 0 && t.courant <= t.courant_max))
    throw_parameter("courant", t.courant, "must be in (0, " + std::to_string(t.courant_max) + "] (eq 24)");
  if (t.fixed_dt < 0) throw_parameter("dt", t.fixed_dt, "must be > 0 s, or 0 for automatic");
  if (!(t.max_dt > 0)) throw_parameter("max_dt", t.max_dt, "must be > 0 s");
  c.shifting.validate();
  c.density.validate();
}

void Simulation::add_external_term(std::shared_ptr<ExternalTerm> term) {
  if (config_.density.continuity())
    throw_parameter("density.method", "continuity",
                    "is not available with an external term ('" + term->name() +
                        "'): the SPH-DEM coupling adds the solids to a summed density (eq 15); use summation");
  term->set_implicit_drag(config_.implicit_viscosity.enabled);
  external_terms_.push_back(std::move(term));
  compute_rates();
  dt_ = choose_dt();
}

void Simulation::compute_rates() {
  ParticleArrays& p = particles_;
  const SimulationConfig& c = config_;
  const FluidModel& fluid = c.fluid;
  const std::size_t n = p.count;

  {
    StageTimer t(stage_seconds_, "neighbours");
    if (neighbours_.is_stale(p, c.domain)) rebuild_neighbours();
  }

  std::array<double, 3> body;
  for (int a = 0; a < 3; ++a) body[a] = c.gravity[a] + c.body_force[a];
  {
    StageTimer t(stage_seconds_, "density");
    if (c.density.continuity())  // the density is state; here only its rate
      continuity_density_rate(p, neighbours_, c.domain, fluid, c.density, body, viscous_velocity_.data(),
                              density_rate_.data(), pair_gradient_, density_scatter_, pair_value_);
    else
      sum_density(p, neighbours_, c.domain, fluid.kernel(), p.density.data(), pair_gradient_, density_scatter_,
                  pair_value_);
  }
  {
    StageTimer t(stage_seconds_, "external");
    for (auto& term : external_terms_) term->add_density(p, p.density.data());
  }

  {
    StageTimer t(stage_seconds_, "eos");
    const TaitEquationOfState eos = fluid.eos();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i)
      if (p.is_fluid(i)) p.pressure[i] = eos.pressure(p.density[i]);
  }

  {
    StageTimer t(stage_seconds_, "boundary");
    update_boundary_particles(p, neighbours_, c.domain, fluid, body, pair_value_.data(), viscous_velocity_.data(),
                              boundary_work_);
  }

  std::fill(p.acceleration.begin(), p.acceleration.end(), 0.0);
  bounds_ = TimeStepBounds{};
  {
    StageTimer t(stage_seconds_, "pair_forces");
    // With implicit viscosity the pair loop leaves eq 7 out; end_step() integrates it.
    FluidModel explicit_part = fluid;
    if (c.implicit_viscosity.enabled) explicit_part.kinematic_viscosity = 0.0;
    bounds_.acoustic = add_fluid_pair_forces(p, neighbours_, c.domain, explicit_part, pair_gradient_.data(),
                                             viscous_velocity_.data(), p.acceleration.data(),
                                             pair_workspace_);
  }
  {
    StageTimer t(stage_seconds_, "walls");
    add_wall_contact_forces(p, c.walls, c.wall_contact, viscous_velocity_.data(), p.acceleration.data());
  }
  {
    StageTimer t(stage_seconds_, "external");
    for (auto& term : external_terms_) {
      term->add_acceleration(p, viscous_velocity_.data(), p.acceleration.data());
      const double dt = term->stable_time_step();
      if (dt < bounds_.external) {
        bounds_.external = dt;
        bounds_.external_name = term->name();
      }
    }
  }

  if (c.shifting.enabled) {
    StageTimer t(stage_seconds_, "shifting");
    sum_shifting_terms(p, neighbours_, c.domain, fluid.kernel(), c.shifting, pair_gradient_.data(),
                       pair_value_.data(), shifting_sums_);
    for (auto& term : external_terms_) term->add_shifting_sums(p, shifting_sums_.values.data());
  }

  double max_acc2 = 0.0, min_mass = std::numeric_limits<double>::infinity();
#pragma omp parallel for schedule(static) reduction(max : max_acc2) reduction(min : min_mass)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) {
      for (int a = 0; a < 3; ++a) p.acceleration[3 * i + a] = 0.0;  // boundaries move kinematically
      continue;
    }
    double a2 = 0;
    for (int a = 0; a < 3; ++a) {
      p.acceleration[3 * i + a] += body[a];
      a2 += p.acceleration[3 * i + a] * p.acceleration[3 * i + a];
    }
    max_acc2 = std::max(max_acc2, a2);
    min_mass = std::min(min_mass, p.mass[i]);
  }
  const double h = fluid.smoothing_length;
  if (max_acc2 > 0) bounds_.force = std::sqrt(h / std::sqrt(max_acc2));
  bounds_.viscous = c.time.viscous_factor * h * h / fluid.kinematic_viscosity;
  if (c.implicit_viscosity.enabled) bounds_.viscous = std::numeric_limits<double>::infinity();
  if (c.wall_contact.enabled() && !c.walls.empty())
    bounds_.wall_contact = c.time.wall_contact_fraction * c.wall_contact.contact_time(min_mass);
}

double Simulation::stable_limit(std::string* which) const {
  return bounds_.limit(config_.time.courant_max, which);
}

std::string Simulation::beyond_stable_limit(double dt) const {
  std::string which;
  const double limit = stable_limit(&which);
  if (dt <= limit) return "";
  std::ostringstream os;
  os << "above the stable limit " << limit << " s set by the " << which;
  return os.str();
}

double Simulation::choose_dt() const {
  if (config_.time.fixed_dt > 0.0) return config_.time.fixed_dt;
  return std::min(bounds_.limit(config_.time.courant), config_.time.max_dt);
}

void Simulation::begin_step() {
  ParticleArrays& p = particles_;
  const std::size_t n = p.count;
  const double dt = dt_, half = 0.5 * dt_;
  step_dt_ = dt;
  const Domain& domain = config_.domain;
  {
    StageTimer t(stage_seconds_, "save_state");
    save_state();
  }
  if (config_.shifting.enabled) {
    StageTimer t(stage_seconds_, "shifting");
    shifting_displacements(p, shifting_sums_, config_.shifting, config_.fluid.smoothing_length,
                           shifting_speed(p), dt, shift_);
  }
  const bool shifting = config_.shifting.enabled;
  const bool continuity = config_.density.continuity();
  if (continuity) density_half_.resize(n);
  StageTimer t(stage_seconds_, "integrate");
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (continuity && p.is_fluid(i)) {
      // The density is kicked like the velocity: rho(n+1/2) now, and the forces at t + dt see the
      // estimate rho(n) + dt drho(n), as they see u = v(n) + dt a(n); end_step() completes it.
      density_half_[i] = p.density[i] + half * density_rate_[i];
      p.density[i] = density_half_[i] + half * density_rate_[i];
    }
    double* x = &p.position[3 * i];
    double* v = &p.velocity[3 * i];
    double* u = &viscous_velocity_[3 * i];
    if (p.is_fluid(i)) {
      const double* a = &p.acceleration[3 * i];
      for (int k = 0; k < 3; ++k) {
        v[k] += half * a[k];        // kick to v(n+1/2)
        x[k] += dt * v[k];          // drift to x(n+1)
        if (shifting) x[k] += shift_[3 * i + k];
        u[k] = v[k] + half * a[k];  // v(n+1) estimate for the viscous terms
      }
    } else if (p.moves_with_its_velocity(i)) {
      for (int k = 0; k < 3; ++k) x[k] += dt * v[k];  // boundary: prescribed motion
    }
    domain.wrap(x);
  }
}

void Simulation::end_step() {
  ParticleArrays& p = particles_;
  const std::size_t n = p.count;
  const double dt = step_dt_, half = 0.5 * step_dt_;
  compute_rates();
  {
    StageTimer t(stage_seconds_, "integrate");
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i)
      if (p.is_fluid(i))
        for (int k = 0; k < 3; ++k) p.velocity[3 * i + k] += half * p.acceleration[3 * i + k];
    if (config_.density.continuity()) {
      const TaitEquationOfState eos = config_.fluid.eos();
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < n; ++i)
        if (p.is_fluid(i)) {
          p.density[i] = density_half_[i] + half * density_rate_[i];
          p.pressure[i] = eos.pressure(p.density[i]);
        }
    }
  }
  if (config_.implicit_viscosity.enabled) {
    StageTimer t(stage_seconds_, "implicit_viscosity");
    drag_rate_.assign(n, 0.0);
    drag_target_.assign(3 * n, 0.0);
    for (const auto& term : external_terms_) term->add_implicit_drag(p, drag_rate_.data(), drag_target_.data());
    try {
      implicit_stats_ = implicit_solver_.solve(p, neighbours_, config_.domain, config_.fluid, pair_gradient_.data(),
                                               viscous_velocity_.data(), drag_rate_.data(), drag_target_.data(), dt,
                                               config_.implicit_viscosity, p.velocity.data());
    } catch (const InstabilityError& err) {
      restore_state();
      throw InstabilityError(std::string(err.what()) + " at t = " + std::to_string(time_) +
                             " s. Last good state restored.");
    }
    for (const auto& term : external_terms_) term->finish_implicit_drag(p, p.velocity.data());
  }
  time_ += dt;
  ++steps_;

  std::string problem;
  {
    StageTimer t(stage_seconds_, "stability_check");
    problem = check_stability(p, config_.domain, config_.fluid, config_.limits);
  }
  if (!problem.empty()) {
    std::ostringstream os;
    os << "unstable at step " << steps_ << ", t = " << time_ << " s (dt = " << dt << " s): " << problem;
    restore_state();
    --steps_;
    os << ". Last good state restored (t = " << time_ << " s).";
    throw InstabilityError(os.str());
  }
  if (config_.time.fixed_dt > 0.0) {
    const std::string why = beyond_stable_limit(config_.time.fixed_dt);
    if (!why.empty()) {
      std::ostringstream os;
      os << "fixed dt = " << config_.time.fixed_dt << " s is " << why << " at t = " << time_ << " s (step "
         << steps_ << ")";
      throw InstabilityError(os.str());
    }
  }
  dt_ = choose_dt();
}

void Simulation::refresh_rates() {
  compute_rates();
  // With the implicit solve the terms book their drag reaction from the solved velocities at the end of
  // a step; evaluated outside a step (a coupled run's first exchange), they book it at the current ones,
  // as an explicit evaluation would, so the first forces handed to the DEM include the drag.
  if (config_.implicit_viscosity.enabled)
    for (const auto& term : external_terms_) term->finish_implicit_drag(particles_, particles_.velocity.data());
}

void Simulation::set_time_step(double dt) {
  if (!(dt > 0.0)) throw_parameter("dt", dt, "must be > 0 s");
  const std::string why = beyond_stable_limit(dt);
  if (!why.empty()) throw_parameter("dt", dt, why + " at t = " + std::to_string(time_) + " s");
  dt_ = dt;
}

void Simulation::set_wall(std::size_t index, const WallPrimitive& wall) {
  if (index >= config_.walls.size())
    throw_parameter("wall index", double(index), "must be < the number of walls (" + std::to_string(config_.walls.size()) + ")");
  if (wall.shape != config_.walls[index].shape)
    throw_parameter("shape of wall '" + config_.walls[index].name + "'", "changed", "a moving wall keeps its shape");
  const double orthonormality = (wall.axes.transpose() * wall.axes - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orthonormality < 1e-9))
    throw_parameter("axes of wall '" + wall.name + "'", orthonormality, "must be orthonormal (deviation < 1e-9)");
  config_.walls[index] = wall;
}

void Simulation::rebuild_neighbours() {
  // Store particles cell by cell before each build: as the flow mixes them, memory order would
  // otherwise drift away from space order and the pair loops and builds slow down 2-3 fold.
  sort_particles(neighbours_.spatial_order(particles_, config_.domain));
  neighbours_.rebuild(particles_, config_.domain);
}

void Simulation::set_shifting_sums(const std::vector<double>& sums) {
  if (sums.size() != 4 * particles_.count)
    throw_parameter("shifting sums", double(sums.size()), "must hold 4 values per particle");
  shifting_sums_.values = sums;
}

void Simulation::restore_clock(double time, double dt, long steps) {
  if (!(dt > 0.0)) throw_parameter("restored dt", dt, "must be > 0 s");
  if (steps < 0) throw_parameter("restored step count", double(steps), "must be >= 0");
  time_ = time;
  dt_ = dt;
  steps_ = steps;
  save_state();
}

long Simulation::advance(double end_time, long max_steps) {
  long taken = 0;
  while (time_ < end_time * (1.0 - 1e-12) && taken < max_steps) {
    step();
    ++taken;
  }
  return taken;
}

namespace {
template <class T>
void permute(std::vector<T>& data, const std::vector<std::int32_t>& order, std::size_t stride, std::vector<T>& scratch) {
  if (data.size() != order.size() * stride) return;  // not in use (e.g. no saved state yet)
  scratch.resize(data.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    for (std::size_t c = 0; c < stride; ++c) scratch[stride * k + c] = data[stride * std::size_t(order[k]) + c];
  std::copy(scratch.begin(), scratch.end(), data.begin());  // copy, not swap: numpy views stay valid
}
}  // namespace

void Simulation::sort_particles(const std::vector<std::int32_t>& order) {
  ParticleArrays& p = particles_;
  std::vector<double> d;
  std::vector<std::uint8_t> u8;
  std::vector<std::int64_t> i64;
  for (auto* v : {&p.position, &p.velocity, &p.acceleration, &viscous_velocity_, &saved_x_, &saved_v_, &saved_a_})
    permute(*v, order, 3, d);
  for (auto* v : {&p.mass, &p.density, &p.pressure, &saved_rho_, &saved_p_, &density_rate_, &density_half_, &saved_rate_})
    permute(*v, order, 1, d);
  permute(shifting_sums_.values, order, 4, d);  // used by the next drift, before the rates are evaluated
  permute(p.kind, order, 1, u8);
  permute(p.id, order, 1, i64);
}

void Simulation::save_state() {
  saved_x_ = particles_.position;
  saved_v_ = particles_.velocity;
  saved_a_ = particles_.acceleration;
  saved_rho_ = particles_.density;
  saved_p_ = particles_.pressure;
  saved_rate_ = density_rate_;
  saved_time_ = time_;
  saved_dt_ = dt_;
}

void Simulation::restore_state() {
  // Copy (not swap) so the numpy views onto the particle arrays stay valid.
  std::copy(saved_x_.begin(), saved_x_.end(), particles_.position.begin());
  std::copy(saved_v_.begin(), saved_v_.end(), particles_.velocity.begin());
  std::copy(saved_a_.begin(), saved_a_.end(), particles_.acceleration.begin());
  std::copy(saved_rho_.begin(), saved_rho_.end(), particles_.density.begin());
  std::copy(saved_p_.begin(), saved_p_.end(), particles_.pressure.begin());
  std::copy(saved_rate_.begin(), saved_rate_.end(), density_rate_.begin());
  time_ = saved_time_;
  dt_ = saved_dt_;
  neighbours_.update(particles_, config_.domain, true);
}

Diagnostics Simulation::diagnostics() const {
  const ParticleArrays& p = particles_;
  const SimulationConfig& c = config_;
  double ke = 0, pe = 0, vmax2 = 0, max_err = 0, sum_err = 0, px = 0, py = 0, pz = 0;
  long fluid = 0;
  const std::size_t n = p.count;
#pragma omp parallel for reduction(+ : ke, pe, sum_err, px, py, pz, fluid) reduction(max : vmax2, max_err)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    const double* x = &p.position[3 * i];
    const double* v = &p.velocity[3 * i];
    const double m = p.mass[i];
    const double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    ke += 0.5 * m * v2;
    pe -= m * (c.gravity[0] * x[0] + c.gravity[1] * x[1] + c.gravity[2] * x[2]);
    vmax2 = std::max(vmax2, v2);
    // Compression is the error of weak compressibility; the kernel deficit of free-surface particles
    // (rho < rho0, P clamped to 0) is not, so the maximum counts compression only.
    const double err = p.density[i] / c.fluid.rest_density - 1.0;
    max_err = std::max(max_err, err);
    sum_err += std::abs(err);
    px += m * v[0];
    py += m * v[1];
    pz += m * v[2];
    ++fluid;
  }
  Diagnostics d{};
  d.implicit_iterations = implicit_stats_.iterations;
  d.explicit_viscous_limit = c.time.viscous_factor * c.fluid.smoothing_length * c.fluid.smoothing_length /
                             c.fluid.kinematic_viscosity;
  d.time = time_;
  d.dt = dt_;
  d.kinetic_energy = ke;
  d.potential_energy = pe;
  d.max_speed = std::sqrt(vmax2);
  d.max_density_error = max_err;
  d.mean_density_error = fluid ? sum_err / fluid : 0.0;
  d.neighbours_per_particle = neighbours_.mean_neighbours();
  d.momentum = {px, py, pz};
  if (config_.time.fixed_dt > 0.0)
    d.dt_bound = "fixed by the user";
  else
    bounds_.limit(config_.time.courant, &d.dt_bound);
  return d;
}

}  // namespace sphdem
