// The cubic-spline kernel convolved with a solid ball: how a sphere of finite radius R enters the liquid's
// kernel sums, so that it displaces exactly its volume (buoyancy rho_l g V for any R / h).
//
// Eq 15 adds a sphere to the liquid density as one kernel-smoothed point, m_s W(|x_i - X|). That is the
// liquid its volume would hold only when W is nearly constant over the ball (R << h). For R ~ h most of
// the kernel falls inside the sphere, where no liquid is, and the liquid moves into the sphere's volume
// until its own density deficit matches: it makes less room than V, and the buoyancy is rho_l g times
// that room (measured 0.78 at R = dx, 0.42 at R = 2 dx in a liquid at rest). The consistent form is the
// liquid the ball would hold, seen through the kernel:
//   B(d) = integral over the ball |z| < R of W(|d - z|) dz     [-], 0 <= B <= 1, integral of B over d = V,
// the fraction of particle i's kernel that the sphere fills (d = x_i - X). B -> V W(|d|) as R -> 0, so a
// small sphere is eq 15 again. The liquid's pressure force on the missing ball, written the same way,
// needs the pressure inside the ball; taking it linear, P(X + z) = P_s + G . z, adds the first moment
//   M(d) = integral over the ball of z W(|d - z|) dz = d_hat m(r),
// whose gradient T_ab = dM_b/dd_a = delta_ab m/r + d_a d_b (m' - m/r)/r^2 carries that pressure slope.
// Without it a large sphere gets only about half its buoyancy: the uniform part P_s pushes equally all
// round, and it is the slope across the ball that lifts it.
//
// Both are 1-D integrals over the kernel radius s of W(s) times the part of the shell |w| = s around d
// that lies inside the ball (a spherical cap: cos(theta) > c0 = (r^2 + s^2 - R^2) / (2 r s)):
//   area 2 pi s^2 (1 - c0), first moment (along d_hat) pi s^3 (1 - c0^2), c0 clamped to [-1, 1];
// polynomials in s on each piece between the breakpoints h, 2h, |r - R|, r + R, so Gauss-Legendre with 5
// points per piece integrates them exactly. The table holds, at N nodes over r in [0, R + 2h]:
//   B, B'(r)/r [1/m^2] (grad B = (B'/r) d), a = m/r [m] and b = (m' - m/r)/r^2 [1/m],
// so T G = a G + b d (d . G). Linear interpolation between nodes (relative error <= ~4e-5 at N = 1024,
// largest where the kernel's kinks at s = h and 2h pass; 32 KB per table).
#pragma once
#include <cstddef>
#include <vector>

namespace sphdem::coupling {

class SphereVolumeKernel {
 public:
  struct Values {
    double fraction = 0.0;       // B [-]
    double gradient_over_r = 0.0;  // B'(r) / r [1/m^2]
    double moment_a = 0.0;       // m / r [m]
    double moment_b = 0.0;       // (m' - m/r) / r^2 [1/m]
  };

  // radius R [m] of the sphere, smoothing length h [m] of the cubic spline (support 2h); both > 0.
  SphereVolumeKernel(double radius, double smoothing_length, std::size_t nodes = 1024);

  double radius() const { return radius_; }
  double support() const { return support_; }  // R + 2h [m]: B = 0 beyond it

  // Interpolated from the table; zero for r >= R + 2h.
  Values at(double r) const {
    if (!(r < support_)) return Values{};
    const double u = r * inv_step_;
    std::size_t k = std::size_t(u);
    if (k + 1 >= nodes_) k = nodes_ - 2;
    const double t = u - double(k);
    const double* lo = &table_[4 * k];
    const double* hi = lo + 4;
    return Values{lo[0] + t * (hi[0] - lo[0]), lo[1] + t * (hi[1] - lo[1]), lo[2] + t * (hi[2] - lo[2]),
                  lo[3] + t * (hi[3] - lo[3])};
  }

  // The integrals themselves at distance r [m] (r > 0), by exact quadrature: B, B' [1/m], m [m], m' [-].
  static void exact(double r, double radius, double smoothing_length, double& B, double& dB, double& m,
                    double& dm);

 private:
  double radius_, support_, inv_step_;
  std::size_t nodes_;
  std::vector<double> table_;  // 4 per node: B, B'/r, m/r, (m' - m/r)/r^2
};

}  // namespace sphdem::coupling
