// The simulation box: particles must stay inside it; periodic axes wrap.
#pragma once
#include <array>
#include <cmath>

namespace sphdem {

struct Domain {
  std::array<double, 3> lo{0, 0, 0};  // [m]
  std::array<double, 3> hi{1, 1, 1};  // [m]
  std::array<bool, 3> periodic{false, false, false};

  double length(int axis) const { return hi[axis] - lo[axis]; }

  // Shortest separation component along one axis (minimum image on periodic axes).
  double separation(int axis, double delta) const {
    if (periodic[axis]) {
      const double L = length(axis);
      delta -= L * std::nearbyint(delta / L);
    }
    return delta;
  }

  void wrap(double* x) const {
    for (int a = 0; a < 3; ++a)
      if (periodic[a]) {
        const double L = length(a);
        x[a] -= L * std::floor((x[a] - lo[a]) / L);
      }
  }

  bool contains(const double* x) const {
    for (int a = 0; a < 3; ++a)
      if (!periodic[a] && (x[a] < lo[a] || x[a] > hi[a])) return false;
    return true;
  }
};

}  // namespace sphdem
