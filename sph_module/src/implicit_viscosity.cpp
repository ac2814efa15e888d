#include "sphdem/implicit_viscosity.hpp"

#include <cmath>
#include <sstream>

#include "sphdem/errors.hpp"
#include "sphdem/pair_terms.hpp"

namespace sphdem {

namespace {

double dot(const ParticleArrays& p, const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  const std::size_t n = p.count;
#pragma omp parallel for schedule(static) reduction(+ : s)
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i))
      for (int k = 0; k < 3; ++k) s += a[3 * i + k] * b[3 * i + k];
  return s;
}

}  // namespace

// y = A x on the liquid rows: y_i = D_i x_i - sum_j c_ij x_j (liquid j; boundary terms are in D and b).
void ImplicitViscositySolver::apply(const ParticleArrays& p, const NeighbourList& nl, const double* x, double* y) {
  const std::size_t n = p.count;
  const auto& off = nl.offsets();
  const auto& mid = nl.boundary_begin();
  const auto& idx = nl.indices();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) y[3 * i + k] = p.is_fluid(i) ? diag_[i] * x[3 * i + k] : 0.0;
  scatter_.prepare(y, 3 * n, 0.0);
#pragma omp parallel
  {
    double* out = scatter_.target(omp_get_thread_num());
#pragma omp for schedule(dynamic, 256)
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      double yi[3] = {0, 0, 0};
      for (std::int64_t e = off[i]; e < mid[i]; ++e) {
        const double c = coef_[e];
        if (c == 0.0) continue;
        const std::size_t j = std::size_t(idx[e]);
        for (int k = 0; k < 3; ++k) {
          yi[k] -= c * x[3 * j + k];
          out[3 * j + k] -= c * x[3 * i + k];
        }
      }
      for (int k = 0; k < 3; ++k) out[3 * i + k] += yi[k];
    }
  }
  scatter_.reduce_sum();
}

ImplicitSolveStats ImplicitViscositySolver::solve(const ParticleArrays& p, const NeighbourList& nl,
                                                  const Domain& domain, const FluidModel& fluid, const double* grad,
                                                  const double* boundary_velocity, const double* drag_rate,
                                                  const double* drag_target, double dt,
                                                  const ImplicitViscositySettings& settings, double* velocity) {
  const std::size_t n = p.count;
  const auto& off = nl.offsets();
  const auto& mid = nl.boundary_begin();
  const auto& idx = nl.indices();
  const double h = fluid.smoothing_length, nu = fluid.kinematic_viscosity, eta2 = 0.01 * h * h;
  const double* x = p.position.data();
  const double* m = p.mass.data();
  const double* rho = p.density.data();
  coef_.assign(idx.size(), 0.0);
  diag_.assign(n, 0.0);
  b_.assign(3 * n, 0.0);

  // Pair coefficients, and the parts of D and b that belong to i alone (its mass, drag and walls).
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t i = 0; i < n; ++i) {
    if (!p.is_fluid(i)) continue;
    const double gamma = drag_rate ? drag_rate[i] : 0.0;
    double d = m[i] * (1.0 + dt * gamma);
    double bi[3];
    for (int k = 0; k < 3; ++k) bi[k] = m[i] * (velocity[3 * i + k] + dt * (drag_target ? drag_target[3 * i + k] : 0.0));
    for (std::int64_t e = off[i]; e < off[i + 1]; ++e) {
      const double F = grad[e];
      if (F == 0.0) continue;
      const std::size_t j = std::size_t(idx[e]);
      double r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        const double s = domain.separation(a, x[3 * i + a] - x[3 * j + a]);
        r2 += s * s;
      }
      const double g = pair_terms::laminar_viscosity(nu, r2, F, 1.0 / (rho[i] + rho[j]), 1.0 / (r2 + eta2));
      const double c = dt * m[i] * m[j] * std::abs(g);
      coef_[e] = c;
      d += c;
      if (e >= mid[i])  // a wall particle: its velocity is a known source
        for (int k = 0; k < 3; ++k) bi[k] += c * boundary_velocity[3 * j + k];
    }
    diag_[i] = d;
    for (int k = 0; k < 3; ++k) b_[3 * i + k] = bi[k];
  }
  // The liquid half list holds each pair once: j's diagonal gets the pair too.
  {
    scatter_.prepare(diag_.data(), n, 0.0);
#pragma omp parallel
    {
      double* out = scatter_.target(omp_get_thread_num());
#pragma omp for schedule(dynamic, 256)
      for (std::size_t i = 0; i < n; ++i) {
        if (!p.is_fluid(i)) continue;
        for (std::int64_t e = off[i]; e < mid[i]; ++e) out[idx[e]] += coef_[e];
      }
    }
    scatter_.reduce_sum();
  }

  std::vector<double>& r = r_;
  std::vector<double>& z = z_;
  std::vector<double>& d = d_;
  std::vector<double>& q = q_;
  // Sized only: apply() and the residual loop below write every entry.
  r.resize(3 * n);
  z.resize(3 * n);
  q.resize(3 * n);
  // Preconditioned conjugate gradients from x0 = v*.
  apply(p, nl, velocity, q.data());
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const std::size_t a = 3 * i + k;
      r[a] = p.is_fluid(i) ? b_[a] - q[a] : 0.0;
      z[a] = p.is_fluid(i) ? r[a] / diag_[i] : 0.0;
    }
  // Scale of the problem: b in the same norm (|b|_{D^-1}); a zero right-hand side is already solved.
  double b_norm2 = 0.0;
#pragma omp parallel for schedule(static) reduction(+ : b_norm2)
  for (std::size_t i = 0; i < n; ++i)
    if (p.is_fluid(i))
      for (int k = 0; k < 3; ++k) b_norm2 += b_[3 * i + k] * b_[3 * i + k] / diag_[i];
  d = z;
  double rz = dot(p, r, z);
  ImplicitSolveStats stats;
  const double tol2 = settings.tolerance * settings.tolerance * b_norm2;
  while (rz > tol2 && b_norm2 > 0.0) {
    if (stats.iterations >= settings.max_iterations) {
      std::ostringstream os;
      os << "implicit viscosity solve did not converge in max_iterations = " << settings.max_iterations
         << " (relative residual " << std::sqrt(rz / b_norm2) << " > tolerance " << settings.tolerance
         << " at dt = " << dt << " s)";
      throw InstabilityError(os.str());
    }
    apply(p, nl, d.data(), q.data());
    const double alpha = rz / dot(p, d, q);
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (!p.is_fluid(i)) continue;
      for (int k = 0; k < 3; ++k) {
        const std::size_t a = 3 * i + k;
        velocity[a] += alpha * d[a];
        r[a] -= alpha * q[a];
        z[a] = r[a] / diag_[i];
      }
    }
    const double rz_new = dot(p, r, z);
    const double beta = rz_new / rz;
    rz = rz_new;
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < 3 * n; ++a) d[a] = z[a] + beta * d[a];
    ++stats.iterations;
  }
  stats.relative_residual = b_norm2 > 0.0 ? std::sqrt(rz / b_norm2) : 0.0;
  return stats;
}

}  // namespace sphdem
