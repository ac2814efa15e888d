#include "sphdem/time_step_control.hpp"

#include <algorithm>

namespace sphdem {

double TimeStepBounds::limit(double courant, std::string* which) const {
  struct Candidate {
    double dt;
    const char* name;
  };
  const Candidate candidates[] = {
      {courant * force, "force bound C*sqrt(h/|a|) (eq 22)"},
      {courant * acoustic, "acoustic bound C*h/(c0 + h max u.x/x^2) (eq 23)"},
      {viscous, "viscous bound 0.125 h^2/nu"},
      {wall_contact, "wall contact bound 0.1 pi sqrt(m/k_n)"},
      {external, external_name.empty() ? "coupling bound" : external_name.c_str()},
  };
  const Candidate* best = std::min_element(std::begin(candidates), std::end(candidates),
                                           [](const Candidate& a, const Candidate& b) { return a.dt < b.dt; });
  if (which) *which = best->name;
  return best->dt;
}

}  // namespace sphdem
