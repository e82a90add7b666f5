#include "obm/support/petsc.hpp"

#include <petscmat.h>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::support::petsc {

void check(PetscErrorCode status, const char* call) {
  if (status == 0) return;
  const char* text = nullptr;
  PetscErrorMessage(status, &text, nullptr);
  throw NumericalError(std::string("PETSc ") + call + " failed: " + (text ? text : "unknown error"));
}

namespace {

// MUMPS's error codes that mean "give me more workspace" (MUMPS user guide,
// INFO(1)): −8, −9 main arrays too small, −11 and −14 too small for the
// solve or the integer work array.
bool workspaceTooSmall(PetscInt infog1) { return infog1 == -8 || infog1 == -9 || infog1 == -11 || infog1 == -14; }

// Doubles the margin; a margin of zero or less (too small on purpose, as in
// the tests) goes to the default first margin.
int nextMargin(int margin) { return margin > 0 ? 2 * margin : kMumpsFirstWorkspaceMarginPercent; }

}  // namespace

MumpsFactorization mumpsCholesky(MPI_Comm communicator, Mat matrix, const std::string& what,
                                 const std::function<void(KSP)>& configure, int first_margin_percent,
                                 int attempts) {
  int margin = first_margin_percent;
  for (int attempt = 1;; ++attempt, margin = nextMargin(margin)) {
    KSP ksp = nullptr;
    check(KSPCreate(communicator, &ksp), "KSPCreate");
    try {
      PC pc = nullptr;
      check(KSPSetOperators(ksp, matrix, matrix), "KSPSetOperators");
      check(KSPSetType(ksp, KSPPREONLY), "KSPSetType");
      check(KSPGetPC(ksp, &pc), "KSPGetPC");
      check(PCSetType(pc, PCCHOLESKY), "PCSetType");
      check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
      check(PCFactorSetUpMatSolverType(pc), "PCFactorSetUpMatSolverType");
      Mat factor = nullptr;
      check(PCFactorGetMatrix(pc, &factor), "PCFactorGetMatrix");
      check(MatMumpsSetIcntl(factor, 14, PetscInt(margin)), "MatMumpsSetIcntl(14)");
      if (configure) configure(ksp);
      check(KSPSetUp(ksp), ("KSPSetUp: " + what).c_str());  // sets up the PC: the factorization
      PCFailedReason reason = PC_NOERROR;
      check(PCGetFailedReason(pc, &reason), "PCGetFailedReason");
      // MUMPS reports its errors to every rank; the reduction makes sure every
      // rank takes the same branch (a retry is collective).
      int failed = reason != PC_NOERROR;
      MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, communicator);
      if (!failed) return {ksp, attempt, margin};
      PetscInt infog1 = 0, infog2 = 0;
      check(MatMumpsGetInfog(factor, 1, &infog1), "MatMumpsGetInfog(1)");
      check(MatMumpsGetInfog(factor, 2, &infog2), "MatMumpsGetInfog(2)");
      MPI_Allreduce(MPI_IN_PLACE, &infog1, 1, MPIU_INT, MPI_MIN, communicator);
      const std::string cause = "MUMPS INFOG(1) = " + std::to_string(infog1) + ", INFOG(2) = " + std::to_string(infog2);
      if (workspaceTooSmall(infog1) && attempt < attempts) {
        int rank = 0;
        MPI_Comm_rank(communicator, &rank);
        if (rank == 0)
          obm::log::warning() << what << ": MUMPS's workspace estimate was too small (" << cause
                         << ", workspace margin ICNTL(14) = " << margin << " %); factoring again with "
                         << nextMargin(margin) << " %";
        KSPDestroy(&ksp);
        continue;
      }
      std::string hint;
      if (infog1 == -10)
        hint = ": the matrix is numerically singular (rigid-body modes not removed, or points cut loose?)";
      else if (workspaceTooSmall(infog1))
        hint = ": the workspace was still too small with ICNTL(14) = " + std::to_string(margin) + " % after " +
               std::to_string(attempt) + " attempts (set -mat_mumps_icntl_14 in PETSC_OPTIONS)";
      else if (infog1 == -13)
        hint = ": a memory allocation failed (out of memory on some rank)";
      throw NumericalError(what + " failed (" + cause + ")" + hint);
    } catch (...) {
      KSPDestroy(&ksp);
      throw;
    }
  }
}

}  // namespace obm::support::petsc
