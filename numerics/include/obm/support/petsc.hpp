#pragma once
// What both solvers' distributed paths share on PETSc: turning an error code
// into an exception, and a MUMPS Cholesky factorization that survives
// MUMPS's own workspace estimate being too small.
#include <petscksp.h>

#include <functional>
#include <string>

namespace obm::support::petsc {

// Throws obm::NumericalError naming `call` and PETSc's message when status ≠ 0.
void check(PetscErrorCode status, const char* call);

// MUMPS sizes its workspace at analysis, plus ICNTL(14) per cent. Its
// parallel factorization hands work to ranks by their load at run time, so
// on a loaded or oversubscribed machine the same matrix may need more than
// that (INFOG(1) = −8, −9: "workspace too small"). The first attempt adds
// this margin; each retry doubles it (a margin of zero or less, too small on
// purpose, goes to this one).
constexpr int kMumpsFirstWorkspaceMarginPercent = 50;
constexpr int kMumpsAttempts = 4;

struct MumpsFactorization {
  KSP ksp = nullptr;        // KSPPREONLY + PCCHOLESKY on MUMPS, set up; the caller destroys it
  int attempts = 0;         // factorizations made (1 unless the workspace was too small)
  int workspace_margin = 0; // ICNTL(14) of the one that succeeded
};

// Factors the symmetric positive definite `matrix` on `communicator` with
// MUMPS. `configure` (may be empty) is called on each new KSP before its set
// up (e.g. KSPSetFromOptions). Throws obm::NumericalError naming `what` and
// MUMPS's INFOG(1)/INFOG(2) when the factorization fails for any other reason
// or still runs out of workspace after `attempts`.
MumpsFactorization mumpsCholesky(MPI_Comm communicator, Mat matrix, const std::string& what,
                                 const std::function<void(KSP)>& configure = {},
                                 int first_margin_percent = kMumpsFirstWorkspaceMarginPercent,
                                 int attempts = kMumpsAttempts);

}  // namespace obm::support::petsc
