// The coupled DEM steps between two Python visits, taken without entering Python (issue 13 item 1).
//
// CoupledLiquid (sphdem/coupling/coupled_liquid.py) arms this loop after each step it handles itself:
// with the spheres' state at the end of that step (the next step's start), their masses, and the limits
// of the loop: the simulated time from which something is due in Python (a series row, a snapshot, a
// driver's record), the end time from which a diagnostic is due (the mixer's overlap sample), and the
// wall-clock seconds until the next progress line. Until then the DEM backend's adapter calls step()
// through a plain C entry (step_entry.h), and each call is exactly what CoupledLiquid's per-step path does
// (CoupledStepper::step with the same arrays), so the numbers do not depend on which path took a step.
// On its next visit Python reads the state back (sync) and emits the log lines the loop queued.
//
// No DEM code here: the adapter hands over arrays.
#pragma once

#include <chrono>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "sphdem/coupling/coupled_step.hpp"
#include "sphdem/coupling/step_entry.h"

namespace sphdem::coupling {

// A change in the liquid's sub-steps per DEM step that CoupledLiquid would have logged (its
// _log_substeps rule: a new bound, or a change by more than 25 %).
struct SubstepLogEvent {
  double time = 0.0;        // simulated time after the step [s]
  int substeps = 0;
  double limit = 0.0;       // the liquid's step [s]
  double dem_dt = 0.0;      // [s]
  std::string bound;
};

class CoupledStepLoop {
 public:
  static constexpr int kRow = 7;     // x y z vx vy vz R
  static constexpr int kStride = 10;  // rows the adapter hands over: + fx fy fz

  explicit CoupledStepLoop(CoupledStepper& stepper);

  // Arms the loop: n spheres at the start of the next step (rows of 7, SI), the DEM's other forces on
  // them then (n x 3 [N]), their masses (n [kg]); Python is due once the liquid's time reaches
  // python_at [s] or a step would end at or after diagnostic_at [s], or after progress_in_s [s] of wall time.
  // logged_substeps / logged_bound: what CoupledLiquid's log said last.
  void arm(const double* start, const double* start_other, const double* mass, std::size_t n, double python_at,
           double diagnostic_at, double progress_in_s, int logged_substeps, const std::string& logged_bound);
  void disarm() { armed_ = false; }
  // Disarms and clears what the steps since arm() did, once Python has read it.
  void mark_read();
  bool armed() const { return armed_; }

  // One DEM step (see step_entry.h for the rows and the return value).
  int step(const double* rows, std::size_t n, int stride, double dem_dt, double* forces);

  // What Python reads back on its next visit: the spheres at the last step's end (rows of 7), the DEM's
  // other forces then, the last forces on them; and what the steps since the last arm() did.
  const std::vector<double>& bodies() const { return start_; }
  const std::vector<double>& other_forces() const { return start_other_; }
  const std::vector<double>& forces() const { return forces_; }
  std::size_t spheres() const { return n_; }
  long steps() const { return steps_; }
  long substeps() const { return substeps_; }
  int last_substeps() const { return last_substeps_; }
  double last_dem_dt() const { return last_dem_dt_; }
  double explicit_drag_min() const { return explicit_drag_min_; }
  double seconds() const { return seconds_; }  // wall time inside step() [s]
  const std::vector<SubstepLogEvent>& log_events() const { return events_; }
  const std::string& error() const { return error_; }
  bool error_is_instability() const { return error_is_instability_; }

  // The C entry for the adapter (valid as long as this object lives).
  const sphdem_step_entry* entry() const { return &entry_; }

 private:
  CoupledStepper& stepper_;
  sphdem_step_entry entry_{};
  bool armed_ = false;
  std::size_t n_ = 0;
  double python_at_ = 0.0, diagnostic_at_ = 0.0;
  std::chrono::steady_clock::time_point deadline_{};
  std::vector<double> start_, start_other_, end_, end_other_, mass_, forces_;
  long steps_ = 0, substeps_ = 0;
  int last_substeps_ = 0, logged_substeps_ = 0;
  std::string logged_bound_;
  double last_dem_dt_ = 0.0, seconds_ = 0.0;
  double explicit_drag_min_ = std::numeric_limits<double>::infinity();
  std::vector<SubstepLogEvent> events_;
  std::string error_;
  bool error_is_instability_ = false;
};

}  // namespace sphdem::coupling
