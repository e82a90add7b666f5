#pragma once
// The MPI job fe_solver runs in, when it runs in one. A program started
// without mpirun stays a plain serial process unless a PETSc solver is
// chosen; then it becomes a one-rank MPI job (a singleton) whose MPI talks
// through shared memory and loopback only. Without PETSc in the build every
// function here answers for a single serial process.
#include <vector>

namespace obm::fe::parallel {

// Whether this fe_solver was built with PETSc (and MPI).
bool available();
// The number of ranks mpirun started (Open MPI's OMPI_COMM_WORLD_SIZE), 1
// without mpirun; known before MPI is initialized.
int launchedRanks();
// Initializes PETSc (and MPI) once; a ConfigError without PETSc in the build.
void initialize();
bool initialized();
// Finalizes what initialize() started; every PETSc object must be gone.
void finalize();
// This rank and the number of ranks of PETSC_COMM_WORLD; 0 and 1 before initialize().
int rank();
int size();
// Sums `values` over the ranks, the same result on every rank (in place).
void sumOverRanks(double* values, long long count);
// One value from every rank, in rank order, on rank 0 (empty elsewhere): for reports.
std::vector<double> gatherToRoot(double value);

}  // namespace obm::fe::parallel
