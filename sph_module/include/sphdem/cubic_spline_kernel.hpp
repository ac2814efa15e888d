// Cubic spline (M4) kernel of the paper's eq 2 in 3-D: support radius 2h, A = 1/(pi h^3).
#pragma once
#include <cmath>

namespace sphdem {

struct CubicSplineKernel {
  double h;           // smoothing length [m]
  double inv_h;
  double norm;        // A = 1/(pi h^3) [1/m^3]
  double grad_norm;   // A/h, so that dW/dr = grad_norm * f'(q) [1/m^4]

  explicit CubicSplineKernel(double smoothing_length)
      : h(smoothing_length),
        inv_h(1.0 / smoothing_length),
        norm(1.0 / (M_PI * smoothing_length * smoothing_length * smoothing_length)),
        grad_norm(norm / smoothing_length) {}

  double support_radius() const { return 2.0 * h; }

  // W(r, h) [1/m^3]
  double value(double r) const {
    const double q = r * inv_h;
    if (q < 1.0) return norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return norm * 0.25 * t * t * t;
    }
    return 0.0;
  }

  // dW/dr [1/m^4]; negative inside the support. The gradient is dW/dr * r_vec / r.
  double derivative(double r) const {
    const double q = r * inv_h;
    if (q < 1.0) return grad_norm * (-3.0 * q + 2.25 * q * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return grad_norm * (-0.75 * t * t);
    }
    return 0.0;
  }

  // W and (dW/dr)/r together, sharing q and the branch (the density loop needs both per pair).
  void value_and_derivative_over_r(double r, double& w, double& f) const {
    const double q = r * inv_h;
    if (q < 1.0) {
      w = norm * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
      f = grad_norm * (-3.0 + 2.25 * q) * inv_h;  // (-3q + 2.25 q^2)/r with r = q h
    } else if (q < 2.0) {
      const double t = 2.0 - q;
      w = norm * 0.25 * t * t * t;
      f = grad_norm * (-0.75 * t * t) / r;
    } else {
      w = 0.0;
      f = 0.0;
    }
  }

  // (dW/dr)/r, the factor that multiplies the separation vector. Finite at r -> 0 only for
  // r > 0; callers never pass a particle's own position (self pairs are excluded from lists).
  double derivative_over_r(double r) const { return derivative(r) / r; }
};

}  // namespace sphdem
