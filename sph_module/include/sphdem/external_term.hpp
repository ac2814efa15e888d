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
  virtual double stable_time_step() const { return std::numeric_limits<double>::infinity(); }
};

}  // namespace sphdem
