// Test fluid peer for YADE's FoamCoupling: every exchange it returns, for each body, the force
// F = (0, 0, scale * m * g) with m = density * 4/3 pi r^3 and zero torque. scale = 1 cancels
// gravity (spheres float in place), scale = 0 is the control (spheres fall freely).
// Ends with one summary line on stdout: "yade_constant_force_peer: ... key=value ...".
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "foam_coupling_peer.hpp"

namespace {

void usage(const char* prog) {
  std::fprintf(stderr,
               "usage: %s [--density RHO] [--gravity G] [--scale S] [--fluid-dt DT]\n"
               "          [--timeout S] [--startup-timeout S] [--killmpi-grace S] [--quiet]\n"
               "  --density RHO        particle density, kg/m^3 (default 2500; must match YADE)\n"
               "  --gravity G          |g|, m/s^2 (default 9.81)\n"
               "  --scale S            force = S * m * g upwards (default 1 = cancel gravity; "
               "0 = no force)\n"
               "  --fluid-dt DT        fluid dt sent to YADE, s (default 1e-12: exchange every "
               "DEM step)\n"
               "  --timeout S          silence timeout between exchanges (default 10)\n"
               "  --startup-timeout S  timeout for start-up and first exchange (default 120)\n"
               "  --killmpi-grace S    sz=10 without data for S s = fc.killMPI() (default 2)\n"
               "  --no-split           the YADE script uses plain mpi4py, not utils.initMPI()\n"
               "  --round-robin        with P fluid ranks, rank r returns bodies i %% P == r-1 "
               "(default: rank 1 returns all)\n"
               "launch: mpirun -n 1 yade -j1 -n -x script.py : -n 1 %s ...\n",
               prog, prog);
}

double cpu_seconds() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return r.ru_utime.tv_sec + r.ru_stime.tv_sec + 1e-6 * (r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  double density = 2500, gravity = 9.81, scale = 1.0, fluid_dt = 1e-12;
  double timeout = 10, startup = 120, grace = 2.0;
  bool quiet = false, round_robin = false, no_split = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](double& v) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: %s needs a value\n", argv[0], a.c_str());
        usage(argv[0]);
        std::exit(2);
      }
      char* end = nullptr;
      v = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0' || !std::isfinite(v)) {
        std::fprintf(stderr, "%s: bad number for %s: '%s'\n", argv[0], a.c_str(), argv[i]);
        std::exit(2);
      }
    };
    if (a == "--density") value(density);
    else if (a == "--gravity") value(gravity);
    else if (a == "--scale") value(scale);
    else if (a == "--fluid-dt") value(fluid_dt);
    else if (a == "--timeout") value(timeout);
    else if (a == "--startup-timeout") value(startup);
    else if (a == "--killmpi-grace") value(grace);
    else if (a == "--quiet") quiet = true;
    else if (a == "--round-robin") round_robin = true;
    else if (a == "--no-split") no_split = true;
    else if (a == "-h" || a == "--help") { usage(argv[0]); return 0; }
    else {
      std::fprintf(stderr, "%s: unknown argument '%s'\n", argv[0], a.c_str());
      usage(argv[0]);
      return 2;
    }
  }
  if (!(density > 0) || !(fluid_dt > 0) || !(timeout > 0)) {
    std::fprintf(stderr, "%s: density, fluid-dt and timeout must be > 0\n", argv[0]);
    return 2;
  }

  using sphdem::yade::FoamCouplingPeer;
  sphdem::yade::PeerOptions opt;
  opt.startup_timeout_s = startup;
  opt.killmpi_grace_s = grace;
  opt.verbose = !quiet;
  opt.yade_splits_comm = !no_split;
  int world_rank = -1, world_size = 0;  // filled in once MPI is up (used by the claim rule)
  if (round_robin)
    opt.claims = [&](int i, const double*) {
      return i % (world_size - 1) == world_rank - 1;
    };
  FoamCouplingPeer peer(&argc, &argv, timeout, opt);
  world_rank = peer.world_rank();
  world_size = peer.world_size();

  const auto t_start = std::chrono::steady_clock::now();
  const double cpu_start = cpu_seconds();
  sphdem::yade::CoupledBodies bodies;
  std::vector<double> f6;
  int max_bodies = 0;
  double yade_dt = 0;
  try {
    while (peer.receive_bodies(bodies)) {
      const int n = bodies.count();
      max_bodies = std::max(max_bodies, n);
      f6.assign(static_cast<size_t>(sphdem::yade::kForceStride) * n, 0.0);
      for (int i = 0; i < n; ++i) {
        const double r = bodies.radius(i);
        const double m = density * 4.0 / 3.0 * M_PI * r * r * r;
        f6[6 * i + 2] = scale * m * gravity;  // only the rows this rank owns are sent
      }
      peer.send_forces(f6.data(), n);
      yade_dt = peer.exchange_time_step(fluid_dt);
    }
  } catch (const std::exception& e) {
    peer.abort(e.what(), 2);
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  const double cpu = cpu_seconds() - cpu_start;
  if (peer.world_rank() == sphdem::yade::kLeadFluidRank) {
    std::printf(
        "yade_constant_force_peer: bodies=%d last_bodies=%d %s yade_dt=%g interval=%ld "
        "terminated_by=%s wait=%s wall_s=%.3f cpu_s=%.3f\n",
        max_bodies, bodies.count(), peer.stats().summary().c_str(), yade_dt,
        peer.data_exchange_interval(), peer.terminated_by_killmpi() ? "killMPI" : "sz<0",
        peer.sleeping_wait() ? "sleep" : "spin", wall, cpu);
    std::fflush(stdout);
  }
  return 0;
}
