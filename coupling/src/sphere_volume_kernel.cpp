#include "sphdem/coupling/sphere_volume_kernel.hpp"

#include <algorithm>
#include <cmath>

#include "sphdem/errors.hpp"

namespace sphdem::coupling {

namespace {

// 5-point Gauss-Legendre on [-1, 1]: exact for polynomials up to degree 9 (the integrands are <= 8).
constexpr double gl_node[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                               0.9061798459386640};
constexpr double gl_weight[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                                 0.2369268850561891};

// Cubic spline W(s) [1/m^3] (the core's kernel, written for s >= 0 here so this file stands alone).
inline double spline(double s, double h) {
  const double q = s / h, norm = 1.0 / (M_PI * h * h * h);
  if (q < 1.0) return norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
  if (q < 2.0) return norm * 0.25 * (2.0 - q) * (2.0 - q) * (2.0 - q);
  return 0.0;
}

}  // namespace

void SphereVolumeKernel::exact(double r, double R, double h, double& B, double& dB, double& m, double& dm) {
  // Breakpoints of the integrand in s: the kernel's (h, 2h) and the cap's (|r - R|, r + R).
  double cuts[6] = {0.0, h, 2.0 * h, std::abs(r - R), r + R, 2.0 * h};
  std::sort(cuts, cuts + 6);
  double sB = 0.0, sdB = 0.0, sQ = 0.0, sdQ = 0.0;
  for (int piece = 0; piece + 1 < 6; ++piece) {
    const double s0 = cuts[piece], s1 = std::min(cuts[piece + 1], 2.0 * h);
    if (!(s1 > s0)) continue;
    const double mid = 0.5 * (s0 + s1), half = 0.5 * (s1 - s0);
    for (int g = 0; g < 5; ++g) {
      const double s = mid + half * gl_node[g], wq = half * gl_weight[g] * spline(s, h);
      if (s + r <= R) {  // the whole shell lies inside the ball
        sB += wq * 4.0 * M_PI * s * s;
      } else if (s > std::abs(r - R) && s < r + R) {  // a cap (r > 0 here)
        const double u = r * r + s * s - R * R;
        sB += wq * (2.0 * M_PI * s * s - M_PI * s * u / r);
        sdB += wq * (-M_PI * s + M_PI * s * (s * s - R * R) / (r * r));
        sQ += wq * (M_PI * s * s * s - M_PI * s * u * u / (4.0 * r * r));
        sdQ += wq * (-M_PI * s * (u / r - u * u / (2.0 * r * r * r)));
      }
    }
  }
  B = sB;
  dB = sdB;
  m = r * sB - sQ;
  dm = sB + r * sdB - sdQ;
}

SphereVolumeKernel::SphereVolumeKernel(double radius, double smoothing_length, std::size_t nodes)
    : radius_(radius), support_(radius + 2.0 * smoothing_length), nodes_(std::max<std::size_t>(nodes, 8)) {
  if (!(std::isfinite(radius) && radius > 0.0)) throw_parameter("sphere radius", radius, "must be finite and > 0 m");
  if (!(std::isfinite(smoothing_length) && smoothing_length > 0.0))
    throw_parameter("coupling.smoothing_length", smoothing_length, "must be finite and > 0 m");
  const double step = support_ / double(nodes_ - 1);
  inv_step_ = 1.0 / step;
  table_.assign(4 * nodes_, 0.0);
  for (std::size_t k = 1; k + 1 < nodes_; ++k) {
    const double r = step * double(k);
    double B, dB, m, dm;
    exact(r, radius, smoothing_length, B, dB, m, dm);
    double* row = &table_[4 * k];
    row[0] = B;
    row[1] = dB / r;
    row[2] = m / r;
    row[3] = (dm - m / r) / (r * r);
  }
  // r = 0: all four are even in r (B, B'/r, m/r, (m' - m/r)/r^2), f = f0 + c r^2 near 0, so
  // f0 = (4 f(dr) - f(2 dr)) / 3; B(0) itself in closed form would differ only at round-off.
  for (int c = 0; c < 4; ++c) table_[c] = (4.0 * table_[4 + c] - table_[8 + c]) / 3.0;
}

}  // namespace sphdem::coupling
