// The extension point for physics that lives outside the SPH core (SPH-DEM coupling): a term may add
// to the liquid density after summation, add accelerations after the liquid forces, and bound the step.
// Called once per step per term (never per particle), so a virtual interface costs nothing measurable.
#pragma once
#include <limits>
#include <string>

#include "sphdem/neighbour_list.hpp"
#include "sphdem/particle_arrays.hpp"

namespace sphdem {

class ExternalTerm {
 public:
  virtual ~ExternalTerm() = default;
  virtual std::string name() const = 0;
  virtual void add_density(const ParticleArrays&, double* /*density*/) {}
  virtual void add_acceleration(const ParticleArrays&, const double* /*viscous_velocity*/,
                                double* /*acceleration*/) {}
  // Particle shifting (particle_shifting.hpp): the term's share of each liquid particle's concentration
  // gradient and divergence of position, 4 values per particle (grad C x, y, z; div r), so that the
  // liquid is not shifted into the volume the term occupies.
  virtual void add_shifting_sums(const ParticleArrays&, double* /*sums*/) {}
  virtual double stable_time_step() const { return std::numeric_limits<double>::infinity(); }

  // Implicit drag, for a simulation that integrates viscosity implicitly (ImplicitViscositySolver): the
  // term then leaves its linear drag out of add_acceleration (and out of its stable_time_step) and
  // instead adds, per liquid particle, the drag rate gamma_i [1/s] and sum_s gamma_is U_s [m/s^2] of the
  // bodies it drags towards; after the solve it receives the new velocities to book the reaction.
  virtual void set_implicit_drag(bool /*enabled*/) {}
  virtual void add_implicit_drag(const ParticleArrays&, double* /*rate*/, double* /*target*/) const {}
  virtual void finish_implicit_drag(const ParticleArrays&, const double* /*velocity*/) {}
};

}  // namespace sphdem
