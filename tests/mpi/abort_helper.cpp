// Helper for the test mpi.failing_rank_aborts: rank 1 throws while the others wait in a
// collective; runOrAbort must end the whole job (non-zero exit) with rank 1's message.
#include <mpi.h>

#include <stdexcept>

#include "solver/solver.h"

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const int code = sph::runOrAbort(MPI_COMM_WORLD, [] {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 1) throw std::runtime_error("deliberate failure on rank 1");
    MPI_Barrier(MPI_COMM_WORLD);  // would hang forever without the abort
    return 0;
  });
  MPI_Finalize();
  return code;
}
