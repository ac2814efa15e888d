#include "sphdem/fluid_model.hpp"

#include "sphdem/errors.hpp"

namespace sphdem {

void FluidModel::validate() const {
  require_positive("rest_density", rest_density, "kg/m^3");
  require_positive("sound_speed", sound_speed, "m/s");
  require_positive("kinematic_viscosity", kinematic_viscosity, "m^2/s");
  require_positive("smoothing_length", smoothing_length, "m");
  if (artificial_viscosity < 0.0) throw_parameter("artificial_viscosity", artificial_viscosity, "must be >= 0");
}

}  // namespace sphdem
