// Fluid side of YADE's FoamCoupling serial point-mode protocol (Debian yade 2023.02a).
//
// Protocol as measured in docs/yade_foamcoupling_protocol.md. YADE is world
// rank 0; fluid ranks are 1..P. One exchange, in this order (YADE's FoamCoupling::action()):
//   receive_bodies()      1. MPI_Bcast(int sz)            sz < 0: terminate (see below)
//                         2. MPI_Bcast(double[10*sz])     x y z vx vy vz wx wy wz radius per body
//                         3. sz x MPI_Allreduce(int, MAX) which fluid rank owns body i
//   send_forces()         4. per owned body MPI_Send(double[6], dest 0, tag 1005)  Fx Fy Fz Tx Ty Tz
//   exchange_time_step()  5. rank 1: MPI_Send(double fluid dt, dest 0, tag 1050); MPI_Bcast(yade dt)
// YADE then applies the received force/torque on every DEM step until the next exchange, which
// happens every `data_exchange_interval()` DEM steps.
//
// Termination: a negative sz (the YADE side sends -1; see sphdem/yade/attach.py finish()). YADE's
// own fc.killMPI() sends sz = 10, which looks like "10 bodies": if sz == 10 and no body data
// follows within PeerOptions::killmpi_grace_s, it is taken as killMPI's terminate marker.
//
// Waiting: YADE uses blocking collectives, and Open MPI's non-blocking collectives (MPI_Ibcast,
// MPI_Iallreduce) do NOT match blocking ones (the MPI standard says so, and it deadlocks here).
// So the peer must call the blocking collectives, and it only calls them once YADE's first
// message is already there: it polls Open MPI's MPI_T performance variable
// `pml_ob1_unexpected_msgq_length` (plus MPI_Iprobe to drive progress) with short sleeps.
// Where that variable is missing (non-ob1 PML, other MPI), it falls back to a blocking call that
// spins. Every blocking call is covered by a watchdog thread that ends the process (and so the
// mpirun job) with a message naming what it waited for, after the silence timeout.
//
// Fluid ranks must not use MPI_COMM_WORLD for their own traffic (it would look like YADE
// traffic to the waiting logic); use fluid_comm().
#pragma once

// the C API only (skips Open MPI's / MPICH's deprecated C++ bindings header)
#ifndef OMPI_SKIP_MPICXX
#define OMPI_SKIP_MPICXX 1
#endif
#ifndef MPICH_SKIP_MPICXX
#define MPICH_SKIP_MPICXX 1
#endif
#include <mpi.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace sphdem::yade {

inline constexpr int kYadeRank = 0;         // YADE is world rank 0
inline constexpr int kLeadFluidRank = 1;    // sends the fluid dt
inline constexpr int kTagForce = 1005;      // TAG_FORCE
inline constexpr int kTagFluidDt = 1050;    // TAG_FLUID_DT
inline constexpr int kStateStride = 10;     // doubles per body from YADE
inline constexpr int kForceStride = 6;      // doubles per body to YADE
inline constexpr int kUnclaimed = -5;       // YADE's "not found in FOAM" value
inline constexpr int kKillMpiMarker = 10;   // what fc.killMPI() broadcasts
inline constexpr int kWatchdogExitCode = 3; // exit code when the watchdog fires

// Errors of the coupling (timeouts, invalid data, wrong call order). After one of these the
// peer is out of step with YADE: the job can only be aborted (the destructor does that).
class CouplingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bodies of one exchange, in YADE's id-list order (the order forces must be given in).
struct CoupledBodies {
  std::vector<double> state;  // kStateStride per body: x y z vx vy vz wx wy wz radius (SI)
  std::vector<int> owner;     // world rank of the fluid rank that returns body i's force
  int count() const { return static_cast<int>(state.size() / kStateStride); }
  const double* body(int i) const { return state.data() + kStateStride * i; }
  const double* position(int i) const { return body(i); }
  const double* velocity(int i) const { return body(i) + 3; }
  const double* angular_velocity(int i) const { return body(i) + 6; }
  double radius(int i) const { return body(i)[9]; }
};

struct PeerOptions {
  // Limit for the first contact (MPI_Init, the Comm_split and the first exchange): YADE's start-up
  // and scene set-up happen in it. <= 0: use max(silence_timeout_s, 120).
  double startup_timeout_s = 0.0;
  // YADE's utils.initMPI() does MPI_Comm_split(WORLD, 2, rank); the peer must match it. Set false
  // when the YADE script initialises MPI with plain `from mpi4py import MPI` (no split).
  bool yade_splits_comm = true;
  // sz == 10 with no body data within this time = fc.killMPI()'s terminate. <= 0 disables.
  double killmpi_grace_s = 2.0;
  // Waiting: poll without sleeping for spin_us, then sleep with doubling steps up to max_sleep_us.
  double spin_us = 20.0;
  double max_sleep_us = 100.0;
  // Reject an exchange announcing more bodies than this (protects against garbage sizes).
  int max_bodies = 10'000'000;
  // Which bodies this rank claims (point mode: each body must be claimed by exactly one fluid
  // rank, else YADE aborts in MPI_Recv from rank -5). Empty: world rank 1 claims every body.
  // Arguments: index in the list, pointer to its kStateStride doubles.
  std::function<bool(int, const double*)> claims;
  // Print progress/warnings on stderr.
  bool verbose = true;
};

// Communication counters. "comm" excludes the time spent waiting for YADE to start an exchange
// (that is YADE's DEM time, not communication).
struct CommStats {
  long exchanges = 0;
  long body_exchanges = 0;  // sum of body counts over exchanges
  double wait_s = 0;        // waiting for YADE's sz (idle; includes DEM time on YADE's side)
  double bcast_s = 0;       // sz + body-data broadcasts, after the first message was there
  double claim_s = 0;       // sz x Allreduce(owner)
  double forces_s = 0;      // force sends
  double dt_s = 0;          // fluid dt send + YADE dt broadcast
  double first_comm_s = 0;  // comm time of the first exchange (warm-up)
  long first_bodies = 0;
  long polls = 0;           // wake-ups while waiting
  double comm_s() const { return bcast_s + claim_s + forces_s + dt_s; }
  // Mean communication time per body per exchange, in microseconds. steady = without the first
  // exchange (when there was more than one).
  double us_per_body_exchange(bool steady = true) const;
  std::string summary() const;  // one line, key=value
};

class FoamCouplingPeer {
 public:
  // MPI_Init_thread(FUNNELED) (skipped if MPI is already initialised, e.g. by mpi4py in a Python
  // host; then the host finalizes) + the collective MPI_Comm_split that yade.utils.initMPI()
  // does, which must be the first collective on MPI_COMM_WORLD. argc/argv may be nullptr.
  // silence_timeout_s: longest wait for YADE between exchanges before giving up.
  // Also sets the calling thread's timer slack to 1 us (Linux) so that the short sleeps while
  // waiting are short.
  FoamCouplingPeer(int* argc, char*** argv, double silence_timeout_s, PeerOptions options = {});
  FoamCouplingPeer(const FoamCouplingPeer&) = delete;
  FoamCouplingPeer& operator=(const FoamCouplingPeer&) = delete;
  // After YADE's terminate: MPI_Finalize. Otherwise (error, early exit): MPI_Abort of the job,
  // because YADE would wait forever in its next collective.
  ~FoamCouplingPeer();

  // Steps 1-3. false when YADE says terminate (then no further calls are needed).
  bool receive_bodies(CoupledBodies& out);
  // Step 4 (point mode). f6: kForceStride doubles per body, for ALL `count` bodies of the last
  // receive_bodies() in list order; only the bodies owned by this rank are sent.
  void send_forces(const double* f6, int count);
  // Step 5. Sends the fluid dt (rank 1 only) and returns YADE's dt. YADE then exchanges every
  // data_exchange_interval() DEM steps = floor(fluid_dt / yade_dt) if yade_dt < fluid_dt else 1.
  double exchange_time_step(double fluid_dt_s);

  // Ends the whole MPI job now (message on stderr). Never returns.
  [[noreturn]] void abort(const std::string& why, int code = 2);

  int world_rank() const { return world_rank_; }
  int world_size() const { return world_size_; }
  int fluid_rank() const { return world_rank_ - 1; }
  int fluid_size() const { return world_size_ - 1; }
  MPI_Comm fluid_comm() const { return fluid_comm_; }  // fluid ranks only
  bool terminated() const { return terminated_; }
  bool terminated_by_killmpi() const { return killmpi_; }
  long data_exchange_interval() const { return interval_; }
  double yade_dt() const { return yade_dt_; }
  // True when waiting sleeps (MPI_T variable found); false when it falls back to spinning.
  bool sleeping_wait() const { return pvar_ok_; }
  const CommStats& stats() const { return stats_; }

 private:
  enum class Phase { kReceive, kForces, kDt, kDone };
  bool wait_incoming(const char* what, double timeout_s, double grace_s);
  int pending_messages();
  void arm(const char* what, double timeout_s);
  void disarm();
  void watchdog_loop();
  void init_pvar();
  void finish_pvar();
  void validate(const CoupledBodies& b) const;
  [[noreturn]] void fail(const std::string& msg);

  PeerOptions opt_;
  double silence_s_;
  int world_rank_ = -1, world_size_ = 0;
  MPI_Comm fluid_comm_ = MPI_COMM_NULL;
  Phase phase_ = Phase::kReceive;
  bool terminated_ = false, killmpi_ = false, first_exchange_ = true, owns_mpi_ = false;
  int last_count_ = 0;
  std::vector<int> owner_;
  long interval_ = 0;
  double yade_dt_ = 0;
  double current_comm_s_ = 0;
  CommStats stats_;

  // MPI_T (unexpected-message counter of MPI_COMM_WORLD)
  bool pvar_ok_ = false;
  MPI_T_pvar_session pvar_session_{};
  MPI_T_pvar_handle pvar_handle_{};
  MPI_Datatype pvar_type_ = MPI_DATATYPE_NULL;
  int pvar_count_ = 0;
  std::vector<unsigned char> pvar_buf_;

  // watchdog
  std::thread watchdog_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> deadline_ns_{0};  // 0 = disarmed
  std::atomic<const char*> waiting_for_{""};
  std::atomic<double> armed_timeout_{0};
  std::atomic<long> exchanges_done_{0};  // copy of stats_.exchanges for the watchdog
};

}  // namespace sphdem::yade
