// The simulation box: particles must stay inside it; periodic axes wrap.
#pragma once
#include <array>
#include <cmath>
#include <cstddef>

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

  // x_i - x_j of particles i and j of an xyz-interleaved position array, minimum image on the periodic
  // axes when Periodic (pair loops are compiled once per case, so a closed box pays nothing for it).
  template <bool Periodic>
  void pair_separation(const double* x, std::size_t i, std::size_t j, double& dx, double& dy, double& dz) const {
    dx = x[3 * i] - x[3 * j];
    dy = x[3 * i + 1] - x[3 * j + 1];
    dz = x[3 * i + 2] - x[3 * j + 2];
    if constexpr (Periodic) {
      dx = separation(0, dx);
      dy = separation(1, dy);
      dz = separation(2, dz);
    }
  }

  // Whether any axis wraps: the pair loops then take the minimum-image separation (a template switch).
  bool any_periodic() const { return periodic[0] || periodic[1] || periodic[2]; }

  bool contains(const double* x) const {
    for (int a = 0; a < 3; ++a)
      if (!periodic[a] && (x[a] < lo[a] || x[a] > hi[a])) return false;
    return true;
  }
};

}  // namespace sphdem
