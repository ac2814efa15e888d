// Makes our styles usable from ordinary LIGGGHTS input scripts in a running instance, without rebuilding
// the library, and turns LIGGGHTS' fatal errors into C++ exceptions (see error_to_exception.cpp).
#pragma once
#include <stdexcept>
#include <string>

namespace LAMMPS_NS {
class LAMMPS;
}

namespace sphdem::liggghts {

// A LIGGGHTS error (Error::all), with LIGGGHTS' message and the source location it named.
class LiggghtsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Adds `fix sphdem/coupling` to the instance's fix styles. Idempotent.
void register_styles(LAMMPS_NS::LAMMPS* lmp);

}  // namespace sphdem::liggghts
