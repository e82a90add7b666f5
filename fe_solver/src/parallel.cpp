#include "obm/fe/parallel.hpp"

#include <cstdlib>
#include <string>

#include "obm/errors.hpp"

#ifdef OBM_HAVE_PETSC
#include <petscsys.h>
#endif

namespace obm::fe::parallel {
namespace {
bool initialized_here = false;
}

int launchedRanks() {
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (!size) return 1;
  const int ranks = std::atoi(size);
  return ranks > 0 ? ranks : 1;
}

#ifdef OBM_HAVE_PETSC

bool available() { return true; }

void initialize() {
  if (initialized()) return;
  if (!std::getenv("OMPI_COMM_WORLD_SIZE")) {
    // A singleton: keep MPI off the host's network interfaces.
    setenv("OMPI_MCA_btl", "self,vader", 1);
    setenv("OMPI_MCA_oob_tcp_if_include", "lo", 1);
    setenv("OMPI_MCA_btl_tcp_if_include", "lo", 1);
  }
  // PETSC_OPTIONS in the environment still applies (e.g. -log_view).
  if (PetscInitializeNoArguments() != 0) throw NumericalError("PETSc could not be initialized");
  initialized_here = true;
}

bool initialized() {
  PetscBool done = PETSC_FALSE;
  PetscInitialized(&done);
  return done == PETSC_TRUE;
}

void finalize() {
  if (!initialized_here) return;
  initialized_here = false;
  PetscFinalize();
}

int rank() {
  if (!initialized()) return 0;
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r;
}

int size() {
  if (!initialized()) return 1;
  int s = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &s);
  return s;
}

void sumOverRanks(double* values, long long count) {
  if (size() == 1 || count == 0) return;
  MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(count), MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
}

std::vector<double> gatherToRoot(double value) {
  if (!initialized()) return {value};
  std::vector<double> all(rank() == 0 ? size() : 0);
  MPI_Gather(&value, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, 0, PETSC_COMM_WORLD);
  return all;
}

#else

bool available() { return false; }
void initialize() { throw ConfigError("this fe_solver was built without PETSc and MPI"); }
bool initialized() { return false; }
void finalize() {}
int rank() { return 0; }
int size() { return 1; }
void sumOverRanks(double*, long long) {}
std::vector<double> gatherToRoot(double value) { return {value}; }

#endif

}  // namespace obm::fe::parallel
