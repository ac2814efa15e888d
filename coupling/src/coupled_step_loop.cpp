#include "sphdem/coupling/coupled_step_loop.hpp"

#include <algorithm>
#include <cmath>

#include "sphdem/errors.hpp"

namespace sphdem::coupling {
namespace {

int step_entry(void* context, const double* rows, int n, int stride, double dem_dt, double* forces) {
  if (n < 0) return 0;
  return static_cast<CoupledStepLoop*>(context)->step(rows, std::size_t(n), stride, dem_dt, forces);
}

}  // namespace

CoupledStepLoop::CoupledStepLoop(CoupledStepper& stepper) : stepper_(stepper) {
  entry_.version = SPHDEM_STEP_ENTRY_VERSION;
  entry_.context = this;
  entry_.step = &step_entry;
}

void CoupledStepLoop::arm(const double* start, const double* start_other, const double* mass, std::size_t n,
                          double python_at, double diagnostic_at, double progress_in_s, int logged_substeps,
                          const std::string& logged_bound) {
  n_ = n;
  start_.assign(start, start + n * kRow);
  start_other_.assign(start_other, start_other + n * 3);
  mass_.assign(mass, mass + n);
  end_.resize(n * kRow);
  end_other_.resize(n * 3);
  forces_.assign(n * 3, 0.0);
  python_at_ = python_at;
  diagnostic_at_ = diagnostic_at;
  const double wait = std::isfinite(progress_in_s) ? std::clamp(progress_in_s, 0.0, 1e7) : 1e7;
  deadline_ = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                      std::chrono::duration<double>(wait));
  logged_substeps_ = logged_substeps;
  logged_bound_ = logged_bound;
  mark_read();
  error_.clear();
  error_is_instability_ = false;
  armed_ = true;
}

void CoupledStepLoop::mark_read() {
  armed_ = false;
  steps_ = substeps_ = 0;
  last_substeps_ = 0;
  seconds_ = 0.0;
  explicit_drag_min_ = std::numeric_limits<double>::infinity();
  events_.clear();
}

int CoupledStepLoop::step(const double* rows, std::size_t n, int stride, double dem_dt, double* forces) {
  if (!armed_ || n != n_ || stride != kStride) return 0;
  const double t = stepper_.simulation().time();
  // The same tests as CoupledLiquid's (t >= threshold: Python is due); the diagnostic is sampled after a
  // step by its end time, so a step that may end there goes to Python (the margin covers the sub-steps'
  // round-off in the end time).
  if (!(t < python_at_) || t + dem_dt * (1 + 1e-6) >= diagnostic_at_) return 0;
  const auto entered = std::chrono::steady_clock::now();
  if (entered >= deadline_) return 0;
  // Element loops, not std::copy_n: a memmove call per row costs more than its 80 bytes.
  for (std::size_t k = 0; k < n; ++k) {
    const double* row = rows + k * kStride;
    for (int c = 0; c < kRow; ++c) end_[k * kRow + c] = row[c];
    for (int c = 0; c < 3; ++c) end_other_[k * 3 + c] = row[kRow + c];
  }
  CoupledStepReport report;
  try {
    report = stepper_.step(start_.data(), start_other_.data(), end_.data(), end_other_.data(), mass_.data(), n,
                           dem_dt, forces_.data());
  } catch (const InstabilityError& e) {
    error_ = e.what(), error_is_instability_ = true, armed_ = false;
    return -1;
  } catch (const std::exception& e) {
    error_ = e.what(), error_is_instability_ = false, armed_ = false;
    return -1;
  }
  // CoupledLiquid._log_substeps' rule, on what CoupledLiquid._fast_step hands it.
  const int n_sub = std::max(1, int(std::ceil(dem_dt / report.first_limit * (1 - 1e-12))));
  if (report.bound != logged_bound_ || !(0.8 * logged_substeps_ <= n_sub && n_sub <= 1.25 * logged_substeps_)) {
    events_.push_back({stepper_.simulation().time(), n_sub, report.first_limit, dem_dt, report.bound});
    logged_substeps_ = n_sub;
    logged_bound_ = report.bound;
  }
  start_.swap(end_);
  start_other_.swap(end_other_);
  std::copy(forces_.begin(), forces_.end(), forces);
  ++steps_;
  substeps_ += report.substeps;
  last_substeps_ = report.substeps;
  last_dem_dt_ = dem_dt;
  explicit_drag_min_ = std::min(explicit_drag_min_, report.explicit_drag_limit);
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - entered).count();
  return 1;
}

}  // namespace sphdem::coupling
