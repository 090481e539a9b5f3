// MPI_CHECK: every MPI call goes through it. A failing call throws MpiError naming the call,
// the MPI error string and this rank; the driver prints it and MPI_Abort()s every rank.
#pragma once

#include <mpi.h>

#include <stdexcept>
#include <string>

namespace sph {

class MpiError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline int mpiRank(MPI_Comm comm = MPI_COMM_WORLD) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

inline int mpiSize(MPI_Comm comm = MPI_COMM_WORLD) {
  int n = 1;
  MPI_Comm_size(comm, &n);
  return n;
}

[[noreturn]] inline void mpiFail(int code, const char* call, const char* file, int line) {
  char text[MPI_MAX_ERROR_STRING] = {0};
  int len = 0;
  MPI_Error_string(code, text, &len);
  throw MpiError("rank " + std::to_string(mpiRank()) + ": " + call + " failed (" + text +
                 ") at " + file + ":" + std::to_string(line));
}

}  // namespace sph

// Errors come back (rather than abort inside MPI) only on communicators with MPI_ERRORS_RETURN;
// Domain (src/dist/domain.h) sets that on its private duplicate so that the message carries the rank.
#define MPI_CHECK(call)                                              \
  do {                                                               \
    const int sph_mpi_rc_ = (call);                                  \
    if (sph_mpi_rc_ != MPI_SUCCESS) ::sph::mpiFail(sph_mpi_rc_, #call, __FILE__, __LINE__); \
  } while (0)
