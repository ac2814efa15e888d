#include "sphdem/fluid_model.hpp"

#include <sstream>

#include "sphdem/errors.hpp"

namespace sphdem {

void FluidModel::validate() const {
  require_positive("rest_density", rest_density, "kg/m^3");
  require_positive("sound_speed", sound_speed, "m/s");
  require_positive("kinematic_viscosity", kinematic_viscosity, "m^2/s");
  require_positive("smoothing_length", smoothing_length, "m");
  for (const PairTermParameter& parameter : kPairTermParameters) {
    const double value = this->*parameter.member;
    if (!(value >= parameter.minimum)) {  // also refuses NaN
      std::ostringstream limit;
      limit << "must be >= " << parameter.minimum << " [" << parameter.unit << "]";
      throw_parameter(parameter.name, value, limit.str());
    }
  }
}

}  // namespace sphdem
