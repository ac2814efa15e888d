// Errors the engine raises. Every message names the parameter (or particle) and the limit it broke,
// so that a user reading it knows what to change without opening the source.
#pragma once
#include <sstream>
#include <stdexcept>
#include <string>

namespace sphdem {

// A scene or run parameter outside its valid range. Raised before any time step is taken.
class ParameterError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The run became unstable; the message says which particle, where and which limit.
class InstabilityError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

template <class T>
[[noreturn]] inline void throw_parameter(const std::string& name, const T& value,
                                         const std::string& requirement) {
  std::ostringstream os;
  os << "parameter '" << name << "' = " << value << ": " << requirement;
  throw ParameterError(os.str());
}

inline void require_positive(const std::string& name, double value, const std::string& unit) {
  if (!(value > 0.0)) throw_parameter(name, value, "must be > 0 " + unit);
}

}  // namespace sphdem
