// One coupled DEM step of the liquid, in C++: the per-step path of a coupled run (issue 13 item 1).
//
// sphdem/coupling/coupled_liquid.py (CoupledLiquid) orchestrates a coupled liquid: it records, writes,
// logs and moves what its drivers move. Between two records none of that is due, and what is left of a
// DEM step is this class's step(): the liquid's sub-steps within the DEM step (as many as its stable
// limit needs), the turning walls placed at each sub-step's end time, the spheres moved kinematically
// during the sub-steps and handed to the coupling (only those within reach of the liquid), and the
// forces on the spheres averaged over the sub-steps, so the DEM gets the momentum the liquid was given.
// CoupledLiquid takes this path whenever its drivers' motion is one this class can do (turning walls
// without dummy particles) and nothing is due in Python; it is the same arithmetic as its Python path
// (tests/test_coupled_step.py compares the two).
//
// No DEM code here: the backends hand over arrays.
#pragma once

#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "sphdem/coupling/sph_dem_coupling.hpp"
#include "sphdem/simulation.hpp"
#include "sphdem/wall_primitives.hpp"

namespace sphdem::coupling {

// At rest until start_time, the angular velocity ramped linearly to omega over ramp_time, constant until
// stop_time, then at rest (sphdem/scene/rotation_schedule.py, BladeSchedule: the same formulas).
struct TurnSchedule {
  double omega = 0.0;          // [rad/s]
  double ramp_time = 0.0;      // [s]
  double start_time = 0.0;     // [s]
  double stop_time = std::numeric_limits<double>::infinity();  // [s]
  double initial_angle = 0.0;  // [rad]

  double angular_velocity(double t) const;  // [rad/s]
  double angle(double t) const;             // [rad]
};

// A wall that turns rigidly about `axis` through `pivot` on a schedule: at the schedule's angle `angle0`
// its centre is pivot + arm and its axes are wall.axes.
struct TurningWall {
  std::size_t index = 0;  // the wall's index in the Simulation
  WallPrimitive wall;
  Eigen::Vector3d arm{0, 0, 0};    // its centre less the pivot at angle0 [m] (as the Python driver keeps it)
  Eigen::Vector3d pivot{0, 0, 0};  // [m]
  Eigen::Vector3d axis{0, 0, 1};   // unit
  TurnSchedule schedule;
  double angle0 = 0.0;  // [rad]
};

// The rows (n of them, `stride` doubles each, x y z first [m]) whose point lies within `reach` [m] of
// the bounding box of the liquid (kind 0) on every axis, as indices into `out`; none without liquid. A
// sphere farther out has no liquid particle within its reach, so it exerts and feels nothing.
void rows_near_liquid(const ParticleArrays& particles, const double* rows, std::size_t n, std::size_t stride,
                      double reach, std::vector<std::size_t>& out);

struct CoupledStepOptions {
  double courant_ratio = 1.0;  // sub-steps at this share of the liquid's stable limit
  double reach = 0.0;          // the kernel support 2h [m]; a finite-volume sphere adds its radius
  bool add_radius_to_reach = false;
  bool periodic = false;       // hand over every sphere (the reach box ignores images)
  bool fixed = false;          // solids held: the coupling gets no masses (no relaxation)
  double release_time = 0.0;   // [s] held before it
};

// What one step did, for CoupledLiquid's counters and log.
struct CoupledStepReport {
  int substeps = 0;
  double first_limit = 0.0;  // the liquid's step at the start [s] (stable limit x courant ratio)
  std::string bound;         // what set it
  double explicit_drag_limit = 0.0;  // [s], at the last evaluation
  std::size_t spheres_in_reach = 0;  // at the last evaluation
};

class CoupledStepper {
 public:
  CoupledStepper(Simulation& simulation, std::shared_ptr<SphDemCoupling> coupling, CoupledStepOptions options);

  void add_turning_wall(const TurningWall& wall) { walls_.push_back(wall); }
  std::size_t turning_walls() const { return walls_.size(); }
  const Simulation& simulation() const { return sim_; }

  // The spheres handed to the coupling at the last evaluation (indices into the step's rows).
  const std::vector<std::size_t>& selected() const { return selected_; }

  // The turning walls at their pose and rigid velocity at time t [s].
  void place_walls(double t);

  // One DEM step of dem_dt [s]. start: the spheres at the step's start, n rows of 7 (x y z vx vy vz R,
  // SI), moved kinematically during the sub-steps (a working copy); start_other: the DEM's other forces on
  // them then (n x 3 [N]); end, end_other: the same at the step's end, given by the DEM; mass: n [kg].
  // Writes the forces on the spheres (n x 3 [N]), averaged over the sub-steps, to `forces`.
  CoupledStepReport step(const double* start, const double* start_other, const double* end, const double* end_other,
                         const double* mass, std::size_t n, double dem_dt, double* forces);

 private:
  void begin_substep(double tau);
  // Hands the coupling the rows of `bodies` within reach of the liquid (all when periodic).
  void set_spheres(const double* bodies, const double* other, const double* mass, std::size_t n);
  // The coupling's forces scattered to all n spheres (zero for those out of reach).
  void gather_forces(std::size_t n, double* out) const;

  Simulation& sim_;
  std::shared_ptr<SphDemCoupling> coupling_;
  CoupledStepOptions options_;
  std::vector<TurningWall> walls_;
  std::vector<double> work_;  // the start rows, moved during the sub-steps
  std::vector<std::size_t> selected_;
  std::vector<double> position_, velocity_, radius_, mass_, other_;  // the selected spheres
  std::vector<double> sum_, step_forces_;  // sum of tau_k F_k over the sub-steps [N s]; one sub-step's F
};

}  // namespace sphdem::coupling
