#include "foam_coupling_peer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#ifdef __linux__
#include <sys/prctl.h>
#endif

namespace sphdem::yade {
namespace {

using Clock = std::chrono::steady_clock;

double now_s() {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}
std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

constexpr const char* kPvarName = "pml_ob1_unexpected_msgq_length";

std::string fmt_double(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
double CommStats::us_per_body_exchange(bool steady) const {
  if (steady && exchanges > 1 && body_exchanges - first_bodies > 0)
    return (comm_s() - first_comm_s) / double(body_exchanges - first_bodies) * 1e6;
  return body_exchanges > 0 ? comm_s() / double(body_exchanges) * 1e6 : 0.0;
}

std::string CommStats::summary() const {
  std::ostringstream s;
  const double n = exchanges > 0 ? double(exchanges) : 1.0;
  s << "exchanges=" << exchanges << " body_exchanges=" << body_exchanges
    << " us_per_body_exchange=" << fmt_double(us_per_body_exchange(true))
    << " us_per_body_exchange_all=" << fmt_double(us_per_body_exchange(false))
    << " comm_us_per_exchange=" << fmt_double(comm_s() / n * 1e6)
    << " bcast_us=" << fmt_double(bcast_s / n * 1e6) << " claim_us=" << fmt_double(claim_s / n * 1e6)
    << " forces_us=" << fmt_double(forces_s / n * 1e6) << " dt_us=" << fmt_double(dt_s / n * 1e6)
    << " wait_us_per_exchange=" << fmt_double(wait_s / n * 1e6) << " polls=" << polls;
  return s.str();
}

// ---------------------------------------------------------------------------------------------
FoamCouplingPeer::FoamCouplingPeer(int* argc, char*** argv, double silence_timeout_s,
                                   PeerOptions options)
    : opt_(std::move(options)), silence_s_(silence_timeout_s) {
  if (!(silence_s_ > 0)) silence_s_ = 30.0;
  if (!(opt_.startup_timeout_s > 0)) opt_.startup_timeout_s = std::max(silence_s_, 120.0);
  // Environment overrides (for measurements): SPHDEM_YADE_PEER_WAIT=spin (blocking calls only),
  // SPHDEM_YADE_PEER_SPIN_US, SPHDEM_YADE_PEER_MAX_SLEEP_US.
  if (const char* v = std::getenv("SPHDEM_YADE_PEER_SPIN_US")) opt_.spin_us = std::atof(v);
  if (const char* v = std::getenv("SPHDEM_YADE_PEER_MAX_SLEEP_US")) opt_.max_sleep_us = std::atof(v);
  if (opt_.spin_us < 0) opt_.spin_us = 0;
  if (const char* w = std::getenv("SPHDEM_YADE_PEER_WAIT"); w && std::strcmp(w, "spin") == 0)
    opt_.spin_us = -1;  // marker: do not use the MPI_T variable
#ifdef __linux__
  // Sleeps of a few tens of us are otherwise rounded up by the default 50 us timer slack.
  prctl(PR_SET_TIMERSLACK, 1000UL, 0, 0, 0);
#endif
  watchdog_ = std::thread([this] { watchdog_loop(); });

  int provided = 0;
  arm("MPI_Init: YADE (world rank 0) to initialise MPI (yade.utils.initMPI() in its script)",
      opt_.startup_timeout_s);
  int already = 0;
  MPI_Initialized(&already);
  if (already) {
    MPI_Query_thread(&provided);  // a host (e.g. mpi4py) did it; it also finalizes
  } else {
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    owns_mpi_ = true;
  }
  disarm();
  MPI_Comm_rank(MPI_COMM_WORLD, &world_rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &world_size_);
  if (world_rank_ == kYadeRank || world_size_ < 2)
    abort("FoamCouplingPeer is world rank " + std::to_string(world_rank_) + " of " +
          std::to_string(world_size_) +
          "; YADE must be world rank 0 and the fluid ranks 1..P: launch as "
          "`mpirun -n 1 yade -j1 -n -x script.py : -n P <fluid program>`");
  if (opt_.spin_us >= 0) init_pvar();
  if (opt_.spin_us < 0) opt_.spin_us = 0;

  try {
    if (opt_.yade_splits_comm) {
      // yade.utils.initMPI(): MPI_Comm_split(MPI_COMM_WORLD, 2, rank). Colour 1 here, so the
      // result is a communicator of the fluid ranks only.
      const char* what = "the MPI_Comm_split collective of yade.utils.initMPI()";
      wait_incoming(what, opt_.startup_timeout_s, 0);
      arm(what, opt_.startup_timeout_s);
      MPI_Comm_split(MPI_COMM_WORLD, 1, world_rank_, &fluid_comm_);
      disarm();
    } else {
      MPI_Group world_group, fluid_group;
      MPI_Comm_group(MPI_COMM_WORLD, &world_group);
      int range[1][3] = {{1, world_size_ - 1, 1}};
      MPI_Group_range_incl(world_group, 1, range, &fluid_group);
      MPI_Comm_create_group(MPI_COMM_WORLD, fluid_group, 0, &fluid_comm_);
      MPI_Group_free(&fluid_group);
      MPI_Group_free(&world_group);
    }
  } catch (const std::exception& e) {
    abort(e.what());
  }
  if (opt_.verbose && world_rank_ == kLeadFluidRank)
    std::fprintf(stderr,
                 "[yade-peer] world rank %d of %d, fluid ranks %d, MPI thread level %d, "
                 "waiting: %s\n",
                 world_rank_, world_size_, world_size_ - 1, provided,
                 pvar_ok_ ? "sleep (MPI_T unexpected-queue counter)"
                          : "blocking MPI calls (spin; MPI_T counter not available)");
}

FoamCouplingPeer::~FoamCouplingPeer() {
  if (!terminated_) {
    std::fprintf(stderr,
                 "[yade-peer] rank %d: FoamCouplingPeer destroyed before YADE's terminate "
                 "(error or early exit) after %ld exchanges: aborting the MPI job so YADE stops "
                 "too\n",
                 world_rank_, stats_.exchanges);
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 2);
  }
  finish_pvar();
  if (fluid_comm_ != MPI_COMM_NULL) MPI_Comm_free(&fluid_comm_);
  if (owns_mpi_) {
    arm("MPI_Finalize (YADE should call MPI.Finalize() after broadcasting the terminate)",
        silence_s_);
    MPI_Finalize();
    disarm();
  }
  stop_ = true;
  if (watchdog_.joinable()) watchdog_.join();
}

// ---------------------------------------------------------------------------------------------
void FoamCouplingPeer::abort(const std::string& why, int code) {
  std::fprintf(stderr, "[yade-peer] rank %d FATAL: %s\n[yade-peer] %s\n", world_rank_,
               why.c_str(), stats_.summary().c_str());
  std::fflush(stderr);
  int initialized = 0, finalized = 0;
  MPI_Initialized(&initialized);
  MPI_Finalized(&finalized);
  if (initialized && !finalized) MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

void FoamCouplingPeer::fail(const std::string& msg) {
  throw CouplingError("yade-peer rank " + std::to_string(world_rank_) + ", exchange " +
                      std::to_string(stats_.exchanges + 1) + ": " + msg);
}

// ---------------------------------------------------------------------------------------------
// Watchdog: ends the process when a blocking MPI call does not return in time.
void FoamCouplingPeer::arm(const char* what, double timeout_s) {
  waiting_for_.store(what);
  armed_timeout_.store(timeout_s);
  deadline_ns_.store(now_ns() + static_cast<std::int64_t>(timeout_s * 1e9));
}

void FoamCouplingPeer::disarm() { deadline_ns_.store(0); }

void FoamCouplingPeer::watchdog_loop() {
  while (!stop_.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::int64_t d = deadline_ns_.load();
    if (d != 0 && now_ns() > d) {
      std::fprintf(stderr,
                   "[yade-peer] rank %d FATAL: nothing from YADE for %.1f s while waiting for "
                   "%s (YADE died, hangs or is out of step with the protocol; exchanges done: "
                   "%ld). Ending the job.\n",
                   world_rank_, armed_timeout_.load(), waiting_for_.load(), exchanges_done_.load());
      std::fflush(stderr);
      std::_Exit(kWatchdogExitCode);  // mpirun then kills the other ranks
    }
  }
}

// ---------------------------------------------------------------------------------------------
// MPI_T: Open MPI ob1's count of unexpected messages on MPI_COMM_WORLD. A message from YADE's
// collective shows up there before the matching blocking collective is called.
void FoamCouplingPeer::init_pvar() {
  int provided = 0;
  if (MPI_T_init_thread(MPI_THREAD_SINGLE, &provided) != MPI_SUCCESS) return;
  int n = 0;
  MPI_T_pvar_get_num(&n);
  for (int i = 0; i < n && !pvar_ok_; ++i) {
    char name[256], desc[1024];
    int name_len = sizeof name, desc_len = sizeof desc, verbosity, var_class, bind, readonly,
        continuous, atomic;
    MPI_Datatype type;
    MPI_T_enum enumtype;
    if (MPI_T_pvar_get_info(i, name, &name_len, &verbosity, &var_class, &type, &enumtype, desc,
                            &desc_len, &bind, &readonly, &continuous, &atomic) != MPI_SUCCESS)
      continue;
    if (std::strcmp(name, kPvarName) != 0 || bind != MPI_T_BIND_MPI_COMM) continue;
    if (type != MPI_UNSIGNED && type != MPI_INT && type != MPI_UNSIGNED_LONG &&
        type != MPI_UNSIGNED_LONG_LONG)
      continue;
    if (MPI_T_pvar_session_create(&pvar_session_) != MPI_SUCCESS) break;
    MPI_Comm world = MPI_COMM_WORLD;
    if (MPI_T_pvar_handle_alloc(pvar_session_, i, &world, &pvar_handle_, &pvar_count_) !=
            MPI_SUCCESS ||
        pvar_count_ <= 0) {
      MPI_T_pvar_session_free(&pvar_session_);
      break;
    }
    if (!continuous) MPI_T_pvar_start(pvar_session_, pvar_handle_);
    int tsize = 0;
    MPI_Type_size(type, &tsize);
    pvar_type_ = type;
    pvar_buf_.assign(static_cast<size_t>(tsize) * pvar_count_, 0);
    pvar_ok_ = MPI_T_pvar_read(pvar_session_, pvar_handle_, pvar_buf_.data()) == MPI_SUCCESS;
    if (!pvar_ok_) {
      MPI_T_pvar_handle_free(pvar_session_, &pvar_handle_);
      MPI_T_pvar_session_free(&pvar_session_);
    }
  }
  if (!pvar_ok_) MPI_T_finalize();
}

void FoamCouplingPeer::finish_pvar() {
  if (!pvar_ok_) return;
  MPI_T_pvar_handle_free(pvar_session_, &pvar_handle_);
  MPI_T_pvar_session_free(&pvar_session_);
  MPI_T_finalize();
  pvar_ok_ = false;
}

int FoamCouplingPeer::pending_messages() {
  int flag = 0;
  MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);  // progress
  if (MPI_T_pvar_read(pvar_session_, pvar_handle_, pvar_buf_.data()) != MPI_SUCCESS) return 1;
  long long sum = 0;
  for (int i = 0; i < pvar_count_; ++i) {
    const unsigned char* p = pvar_buf_.data();
    if (pvar_type_ == MPI_UNSIGNED) sum += reinterpret_cast<const unsigned*>(p)[i];
    else if (pvar_type_ == MPI_INT) sum += reinterpret_cast<const int*>(p)[i];
    else if (pvar_type_ == MPI_UNSIGNED_LONG) sum += reinterpret_cast<const unsigned long*>(p)[i];
    else sum += static_cast<long long>(reinterpret_cast<const unsigned long long*>(p)[i]);
  }
  return static_cast<int>(std::min<long long>(sum, 1 << 30));
}

// true: a message is waiting (or no MPI_T counter: the caller's blocking call will wait, under
// the watchdog). false: grace_s > 0 ran out. Throws CouplingError after timeout_s.
bool FoamCouplingPeer::wait_incoming(const char* what, double timeout_s, double grace_s) {
  if (!pvar_ok_) return true;
  const double t0 = now_s();
  double sleep_us = 1.0;
  arm(what, timeout_s + 5.0);  // backstop, in case MPI_Iprobe itself blocks
  for (;;) {
    if (pending_messages() > 0) break;
    const double el = now_s() - t0;
    if (grace_s > 0 && el > grace_s) {
      disarm();
      return false;
    }
    if (el > timeout_s) {
      disarm();
      fail("nothing from YADE for " + fmt_double(timeout_s) + " s while waiting for " + what +
           " (YADE died, hangs, or is out of step with the protocol)");
    }
    ++stats_.polls;
    if (el * 1e6 < opt_.spin_us) continue;
    std::this_thread::sleep_for(std::chrono::duration<double, std::micro>(sleep_us));
    sleep_us = std::min(2.0 * sleep_us, std::max(1.0, opt_.max_sleep_us));
  }
  disarm();
  return true;
}

// ---------------------------------------------------------------------------------------------
void FoamCouplingPeer::validate(const CoupledBodies& b) const {
  for (int i = 0; i < b.count(); ++i) {
    const double* s = b.body(i);
    for (int k = 0; k < kStateStride; ++k)
      if (!std::isfinite(s[k])) {
        static const char* names[kStateStride] = {"x", "y", "z", "vx", "vy",
                                                  "vz", "wx", "wy", "wz", "radius"};
        throw CouplingError("yade-peer: body " + std::to_string(i) + " of " +
                            std::to_string(b.count()) + " (list order) has non-finite " +
                            names[k] + " = " + fmt_double(s[k]) +
                            " (DEM blew up, or the exchange is out of step)");
      }
    if (!(s[9] > 0))
      throw CouplingError("yade-peer: body " + std::to_string(i) + " has radius " +
                          fmt_double(s[9]) +
                          " <= 0 (only spheres may be coupled, or the data is out of step)");
  }
}

bool FoamCouplingPeer::receive_bodies(CoupledBodies& out) {
  if (terminated_) return false;
  if (phase_ != Phase::kReceive)
    fail(phase_ == Phase::kForces ? "receive_bodies() called before send_forces()"
                                  : "receive_bodies() called before exchange_time_step()");
  const double timeout = first_exchange_ ? opt_.startup_timeout_s : silence_s_;
  const double t0 = now_s();
  const char* what_sz = first_exchange_
                            ? "the first exchange (body count MPI_Bcast) from YADE's FoamCoupling "
                              "engine: is it in O.engines and O.run() called?"
                            : "the next exchange (body count MPI_Bcast) from YADE";
  wait_incoming(what_sz, timeout, 0);
  const double t1 = now_s();
  stats_.wait_s += t1 - t0;

  int sz = 0;
  arm(what_sz, timeout);
  MPI_Bcast(&sz, 1, MPI_INT, kYadeRank, MPI_COMM_WORLD);
  disarm();
  if (sz < 0) {
    terminated_ = true;
    phase_ = Phase::kDone;
    if (opt_.verbose && world_rank_ == kLeadFluidRank)
      std::fprintf(stderr, "[yade-peer] terminate (sz=%d) after %ld exchanges\n", sz,
                   stats_.exchanges);
    return false;
  }
  if (sz > opt_.max_bodies || sz > (1 << 30) / kStateStride)
    fail("YADE announced " + std::to_string(sz) + " bodies (more than max_bodies=" +
         std::to_string(opt_.max_bodies) + "): garbage or out-of-step message");

  const char* what_data =
      sz == kKillMpiMarker
          ? "YADE's body data after sz=10 (MPI_Bcast of 100 doubles); sz=10 without data is "
            "what fc.killMPI() sends: end the YADE script with sphdem.yade.attach.finish()"
          : "YADE's body data (MPI_Bcast of 10*sz doubles right after sz)";
  if (sz == kKillMpiMarker && opt_.killmpi_grace_s > 0) {
    if (!wait_incoming(what_data, silence_s_, opt_.killmpi_grace_s)) {
      terminated_ = killmpi_ = true;
      phase_ = Phase::kDone;
      if (world_rank_ == kLeadFluidRank)
        std::fprintf(stderr,
                     "[yade-peer] WARNING: sz=10 and no body data within %.1f s: taking it as "
                     "fc.killMPI()'s terminate marker after %ld exchanges (use "
                     "sphdem.yade.attach.finish() for an unambiguous terminate)\n",
                     opt_.killmpi_grace_s, stats_.exchanges);
      return false;
    }
  } else if (sz > 0) {
    wait_incoming(what_data, silence_s_, 0);
  }
  out.state.resize(static_cast<size_t>(kStateStride) * sz);
  double dummy = 0;
  arm(what_data, silence_s_);
  MPI_Bcast(sz > 0 ? out.state.data() : &dummy, kStateStride * sz, MPI_DOUBLE, kYadeRank,
            MPI_COMM_WORLD);
  disarm();
  const double t2 = now_s();
  stats_.bcast_s += t2 - t1;
  validate(out);

  // Step 3: which fluid rank owns body i (YADE contributes -5, MAX wins).
  owner_.assign(sz, kUnclaimed);
  arm("the per-body MPI_Allreduce(owner) of YADE's updateProcList()", silence_s_);
  for (int i = 0; i < sz; ++i) {
    const bool mine = opt_.claims ? opt_.claims(i, out.body(i)) : world_rank_ == kLeadFluidRank;
    int v = mine ? world_rank_ : kUnclaimed;
    MPI_Allreduce(&v, &owner_[i], 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  }
  disarm();
  const double t3 = now_s();
  stats_.claim_s += t3 - t2;
  for (int i = 0; i < sz; ++i)
    if (owner_[i] < 1)
      fail("body " + std::to_string(i) + " of " + std::to_string(sz) +
           " was claimed by no fluid rank (YADE would abort in MPI_Recv from rank -5)");
  out.owner = owner_;
  last_count_ = sz;
  current_comm_s_ = t3 - t1;
  phase_ = Phase::kForces;
  return true;
}

void FoamCouplingPeer::send_forces(const double* f6, int count) {
  if (phase_ != Phase::kForces)
    fail(phase_ == Phase::kDone ? "send_forces() after YADE's terminate"
         : phase_ == Phase::kReceive ? "send_forces() called before receive_bodies()"
                                     : "send_forces() called twice in one exchange");
  if (count != last_count_)
    fail("send_forces() got " + std::to_string(count) + " bodies, the exchange has " +
         std::to_string(last_count_));
  if (count > 0 && f6 == nullptr) fail("send_forces(): null force array");
  for (int i = 0; i < count; ++i)
    if (owner_[i] == world_rank_)
      for (int k = 0; k < kForceStride; ++k)
        if (!std::isfinite(f6[kForceStride * i + k]))
          fail("non-finite force/torque component " + std::to_string(k) + " for body " +
               std::to_string(i) + ": " + fmt_double(f6[kForceStride * i + k]));
  const double t0 = now_s();
  arm("YADE to receive the forces (MPI_Send tag 1005)", silence_s_);
  for (int i = 0; i < count; ++i)
    if (owner_[i] == world_rank_)
      MPI_Send(f6 + kForceStride * i, kForceStride, MPI_DOUBLE, kYadeRank, kTagForce,
               MPI_COMM_WORLD);
  disarm();
  const double dt = now_s() - t0;
  stats_.forces_s += dt;
  current_comm_s_ += dt;
  phase_ = Phase::kDt;
}

double FoamCouplingPeer::exchange_time_step(double fluid_dt_s) {
  if (phase_ != Phase::kDt)
    fail(phase_ == Phase::kDone ? "exchange_time_step() after YADE's terminate"
                                : "exchange_time_step() called before send_forces()");
  if (!(std::isfinite(fluid_dt_s) && fluid_dt_s > 0))
    fail("fluid dt must be finite and > 0, got " + fmt_double(fluid_dt_s));
  const double t0 = now_s();
  if (world_rank_ == kLeadFluidRank) {
    arm("YADE to receive the fluid dt (MPI_Send tag 1050)", silence_s_);
    MPI_Send(&fluid_dt_s, 1, MPI_DOUBLE, kYadeRank, kTagFluidDt, MPI_COMM_WORLD);
    disarm();
  }
  const char* what = "YADE's dt (MPI_Bcast after it received the fluid dt; if this times out "
                     "YADE may be in gauss mode: set fc.isGaussianInterp=False)";
  wait_incoming(what, silence_s_, 0);
  double ydt = 0;
  arm(what, silence_s_);
  MPI_Bcast(&ydt, 1, MPI_DOUBLE, kYadeRank, MPI_COMM_WORLD);
  disarm();
  const double dt = now_s() - t0;
  if (!(std::isfinite(ydt) && ydt > 0)) fail("YADE sent dt = " + fmt_double(ydt));
  yade_dt_ = ydt;
  interval_ = ydt < fluid_dt_s ? static_cast<long>(fluid_dt_s / ydt) : 1;
  stats_.dt_s += dt;
  current_comm_s_ += dt;
  ++stats_.exchanges;
  exchanges_done_.store(stats_.exchanges);
  stats_.body_exchanges += last_count_;
  if (first_exchange_) {
    stats_.first_comm_s = current_comm_s_;
    stats_.first_bodies = last_count_;
    first_exchange_ = false;
  }
  phase_ = Phase::kReceive;
  return ydt;
}

}  // namespace sphdem::yade
