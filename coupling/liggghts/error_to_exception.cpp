// LIGGGHTS' Error::all finalises MPI and calls exit(); Error::one calls MPI_Abort without flushing. Either
// way a Python front end would lose the message and its own output. These definitions take the place of
// the library's (the dynamic linker binds libliggghts' calls to the first definition in the lookup scope,
// and this module comes before the library it depends on; the library is not linked -Bsymbolic):
//  - Error::all (every rank calls it together) throws LiggghtsError, which the binding turns into a Python
//    exception, so the front end can close its files and exit non-zero with the message;
//  - Error::one (one rank) throws as well in a 1-rank run; with more ranks the others could be waiting in a
//    collective, so it prints the message, flushed, and aborts the job with exit code 1.
#include <cstdio>
#include <string>

#include <mpi.h>

// Error's members must be exported, or the library's calls would not find ours: the Python module is built
// with -fvisibility=hidden, and a class takes its visibility where it is declared.
#pragma GCC visibility push(default)
#include "compute.h"
#include "error.h"
#include "fix.h"
#pragma GCC visibility pop
#include "style_registry.hpp"

namespace {

std::string where(const char* file, int line) {
  std::string f = file ? file : "?";
  const auto slash = f.find_last_of('/');
  if (slash != std::string::npos) f = f.substr(slash + 1);
  return " (LIGGGHTS " + f + ":" + std::to_string(line) + ")";
}

[[noreturn]] void raise_all(const char* file, int line, const char* message) {
  throw sphdem::liggghts::LiggghtsError(std::string("LIGGGHTS error: ") + (message ? message : "?") +
                                         where(file, line));
}

[[noreturn]] void raise_one(const char* file, int line, const char* message) {
  int ranks = 1, initialised = 0;
  MPI_Initialized(&initialised);
  if (initialised) MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  if (ranks == 1) raise_all(file, line, message);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  std::fprintf(stderr, "LIGGGHTS error on rank %d: %s%s\n", rank, message ? message : "?",
               where(file, line).c_str());
  std::fflush(stdout);
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, 1);
  throw sphdem::liggghts::LiggghtsError("unreachable: MPI_Abort returned");
}

}  // namespace

namespace LAMMPS_NS {

void Error::all(const char* file, int line, const char* str) { raise_all(file, line, str); }
void Error::one(const char* file, int line, const char* str) { raise_one(file, line, str); }
void Error::universe_all(const char* file, int line, const char* str) { raise_all(file, line, str); }
void Error::universe_one(const char* file, int line, const char* str) { raise_one(file, line, str); }
// The library calls all() from these within its own file, which the linker may bind directly.
void Error::fix_error(const char* file, int line, Fix* fix, const char* str) {
  raise_all(file, line, (std::string("fix ") + fix->style + " (id " + fix->id + "): " + str).c_str());
}
void Error::fix_error(const char* file, int line, Fix* fix, const char* prefix, const char* str) {
  raise_all(file, line, (std::string("fix ") + fix->style + " (id " + fix->id + "): " + prefix + str).c_str());
}
void Error::compute_error(const char* file, int line, Compute* compute, const char* str) {
  raise_all(file, line, (std::string("compute ") + compute->style + " (id " + compute->id + "): " + str).c_str());
}

}  // namespace LAMMPS_NS
