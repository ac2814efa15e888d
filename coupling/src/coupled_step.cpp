#include "sphdem/coupling/coupled_step.hpp"

#include <algorithm>
#include <cmath>

#include "sphdem/errors.hpp"

namespace sphdem::coupling {
namespace {

constexpr int kRow = 7;  // x y z vx vy vz R

// Rodrigues, written out as sphdem/liquid/wall_motion.py writes it (the same rounding).
Eigen::Matrix3d rotation(const Eigen::Vector3d& a, double angle) {
  const double c = std::cos(angle), s = std::sin(angle), t = 1.0 - c;
  const double x = a[0], y = a[1], z = a[2];
  Eigen::Matrix3d m;
  m << c + t * x * x, t * x * y - s * z, t * x * z + s * y,
       t * x * y + s * z, c + t * y * y, t * y * z - s * x,
       t * x * z - s * y, t * y * z + s * x, c + t * z * z;
  return m;
}

}  // namespace

void rows_near_liquid(const ParticleArrays& p, const double* rows, std::size_t n, std::size_t stride, double reach,
                      std::vector<std::size_t>& out) {
  out.clear();
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  bool any = false;
  for (std::size_t i = 0; i < p.count; ++i) {
    if (p.kind[i] != 0) continue;
    any = true;
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], p.position[3 * i + c]);
      hi[c] = std::max(hi[c], p.position[3 * i + c]);
    }
  }
  if (!any) return;
  for (std::size_t k = 0; k < n; ++k) {
    const double* x = rows + k * stride;
    if (x[0] >= lo[0] - reach && x[0] <= hi[0] + reach && x[1] >= lo[1] - reach && x[1] <= hi[1] + reach &&
        x[2] >= lo[2] - reach && x[2] <= hi[2] + reach)
      out.push_back(k);
  }
}

double TurnSchedule::angular_velocity(double t) const {
  if (t >= stop_time) return 0.0;
  const double s = t - start_time;
  if (s <= 0) return 0.0;
  if (ramp_time > 0 && s < ramp_time) return omega * s / ramp_time;
  return omega;
}

double TurnSchedule::angle(double t) const {
  if (t >= stop_time) t = stop_time;
  const double s = t - start_time;
  if (s <= 0) return initial_angle;
  if (ramp_time > 0 && s < ramp_time) return initial_angle + 0.5 * omega * s * s / ramp_time;
  return initial_angle + (0.5 * omega * ramp_time + omega * (s - ramp_time));
}

CoupledStepper::CoupledStepper(Simulation& simulation, std::shared_ptr<SphDemCoupling> coupling,
                               CoupledStepOptions options)
    : sim_(simulation), coupling_(std::move(coupling)), options_(options) {
  if (!coupling_) throw ParameterError("CoupledStepper: no coupling");
  if (!(options_.courant_ratio > 0)) throw ParameterError("CoupledStepper: courant_ratio must be > 0");
}

void CoupledStepper::place_walls(double t) {
  for (const TurningWall& w : walls_) {
    const Eigen::Matrix3d turn = rotation(w.axis, w.schedule.angle(t) - w.angle0);
    WallPrimitive placed = w.wall;
    placed.point = w.pivot + turn * w.arm;
    placed.axes = turn * w.wall.axes;
    placed.rotation_centre = w.pivot;
    placed.angular_velocity = w.axis * w.schedule.angular_velocity(t);
    sim_.set_wall(w.index, placed);
  }
}

void CoupledStepper::begin_substep(double tau) {
  sim_.set_time_step(tau);
  const double t_new = sim_.time() + tau;
  sim_.begin_step();
  place_walls(t_new);
}

void CoupledStepper::set_spheres(const double* bodies, const double* other, const double* mass, std::size_t n) {
  if (options_.periodic) {
    selected_.resize(n);
    for (std::size_t k = 0; k < n; ++k) selected_[k] = k;
  } else {
    double reach = options_.reach;
    if (options_.add_radius_to_reach && n > 0) {
      double largest = bodies[6];
      for (std::size_t k = 1; k < n; ++k) largest = std::max(largest, bodies[k * kRow + 6]);
      reach += largest;
    }
    rows_near_liquid(sim_.particles(), bodies, n, kRow, reach, selected_);
  }
  const std::size_t m = selected_.size();
  position_.resize(3 * m), velocity_.resize(3 * m), radius_.resize(m);
  const bool held = options_.fixed || sim_.time() < options_.release_time;
  const bool moved = !held && mass != nullptr;
  if (moved) mass_.resize(m), other_.resize(3 * m);
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t k = selected_[j];
    const double* row = bodies + k * kRow;
    for (int c = 0; c < 3; ++c) position_[3 * j + c] = row[c], velocity_[3 * j + c] = row[3 + c];
    radius_[j] = row[6];
    if (moved) {
      mass_[j] = mass[k];
      for (int c = 0; c < 3; ++c) other_[3 * j + c] = other[3 * k + c];
    }
  }
  coupling_->set_spheres(position_.data(), velocity_.data(), radius_.data(), m, moved ? mass_.data() : nullptr);
  if (moved) coupling_->set_sphere_other_forces(other_.data(), m);
}

void CoupledStepper::gather_forces(std::size_t n, double* out) const {
  std::fill(out, out + 3 * n, 0.0);
  const std::vector<double>& f = coupling_->sphere_forces();
  for (std::size_t j = 0; j < selected_.size(); ++j)
    for (int c = 0; c < 3; ++c) out[3 * selected_[j] + c] = f[3 * j + c];
}

// The same sequence as CoupledLiquid._begin / _finish (sphdem/coupling/coupled_liquid.py), which says why.
CoupledStepReport CoupledStepper::step(const double* start, const double* start_other, const double* end,
                                       const double* end_other, const double* mass, std::size_t n, double dem_dt,
                                       double* forces) {
  if (!(dem_dt > 0) || !std::isfinite(dem_dt)) throw ParameterError("CoupledStepper.step: dem_dt must be > 0 s");
  CoupledStepReport report;
  const double limit = sim_.stable_limit(&report.bound) * options_.courant_ratio;
  report.first_limit = limit;
  const int n_sub = std::max(1, int(std::ceil(dem_dt / limit * (1 - 1e-12))));
  coupling_->set_dem_time_step(dem_dt);
  double tau = dem_dt / n_sub, remaining = dem_dt;
  int taken = 1;
  if (remaining > tau * (1 + 1e-9)) {  // more than one sub-step: the start rows move during them
    work_.assign(start, start + n * kRow);
    sum_.assign(3 * n, 0.0);
    step_forces_.resize(3 * n);
  }
  while (remaining > tau * (1 + 1e-9)) {
    begin_substep(tau);
    for (std::size_t k = 0; k < n; ++k)
      for (int c = 0; c < 3; ++c) work_[k * kRow + c] += tau * work_[k * kRow + 3 + c];
    set_spheres(work_.data(), start_other, mass, n);
    sim_.end_step();
    gather_forces(n, step_forces_.data());
    for (std::size_t i = 0; i < 3 * n; ++i) sum_[i] += tau * step_forces_[i];
    remaining -= tau;
    ++taken;
    const double now = sim_.stable_limit() * options_.courant_ratio;
    if (tau > now) tau = remaining / std::ceil(remaining / now * (1 - 1e-12));
  }
  begin_substep(remaining);
  set_spheres(end, end_other, mass, n);
  sim_.end_step();
  gather_forces(n, forces);
  if (taken > 1)
    for (std::size_t i = 0; i < 3 * n; ++i) forces[i] = (sum_[i] + remaining * forces[i]) / dem_dt;
  report.substeps = taken;
  report.explicit_drag_limit = coupling_->explicit_drag_limit();
  report.spheres_in_reach = selected_.size();
  return report;
}

}  // namespace sphdem::coupling
