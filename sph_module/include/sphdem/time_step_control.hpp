// Stable time step: eq 22 (force), eq 23 (acoustic + velocity divergence), eq 24 (Courant factor),
// the explicit viscous limit dt <= 0.125 h^2 / nu, and, for spring-dashpot walls, a tenth of the
// undamped contact time so a wall contact is resolved by at least ten steps.
#pragma once
#include <limits>
#include <string>

namespace sphdem {

struct TimeStepSettings {
  double courant = 0.25;        // C of eq 24, used for the automatic step
  double courant_max = 0.3;     // the paper's upper end; a fixed dt is checked against this
  double viscous_factor = 0.125;
  double wall_contact_fraction = 0.1;
  double fixed_dt = 0.0;        // [s]; 0 = automatic
  double max_dt = std::numeric_limits<double>::infinity();  // [s] cap on the automatic step
};

struct TimeStepBounds {
  double force = std::numeric_limits<double>::infinity();     // t1 of eq 22 [s]
  double acoustic = std::numeric_limits<double>::infinity();  // t2 of eq 23 [s]
  double viscous = std::numeric_limits<double>::infinity();   // 0.125 h^2 / nu [s]
  double wall_contact = std::numeric_limits<double>::infinity();
  double external = std::numeric_limits<double>::infinity();  // from coupling terms
  std::string external_name;

  // The largest stable dt with Courant factor C, and the name of the bound that sets it.
  double limit(double courant, std::string* which = nullptr) const;
};

}  // namespace sphdem
