#pragma once
// method = "subspace" (the default), and the substitution start that cgls
// and lbfgs begin with (subspace.cpp).
#include <string>
#include <utility>
#include <vector>

#include "method.hpp"

namespace obm::coordinator {

struct SubspaceOptions : MethodOptions {
  long gradient_every = 3;    // every n-th new point by a gradient step, the others by substitution (0: never)
  long diagnose_every = 5;    // solve at the best combination every n iterations for its diagnostics (0: at the end only)
  long memory = 80;           // at most this many points in the span
  // The six rigid motions of all control sites together (both sides moved
  // alike) kept in the span from the start (6 forward solves): for bodies
  // whose overlap is short against them (docs/coupled_solve.md).
  bool rigid_motions = false;
};

struct SubspaceOutcome {
  std::vector<double> controls;
  Evaluation at_controls;  // the solve at the controls (the participants' last forward)
  std::string stop_reason;
  bool converged = false;
};

// The subspace iterations from `start` (solved: `at_start`), until the
// stopping rule or `forward_budget` forward solves in all; the result is
// solved once more for its diagnostics.
SubspaceOutcome subspaceIterations(CoupledRun& run, const SubspaceOptions& options, const std::vector<double>& start,
                                   const Evaluation& at_start, long forward_budget);

// The substitution start of cgls and lbfgs: `sweeps` forward solves of the
// subspace iterations (default options) from `start`. Returns the controls
// reached and their solve; the stopping rule starts afresh after it.
std::pair<std::vector<double>, Evaluation> substitutionStart(CoupledRun& run, long sweeps,
                                                             const std::vector<double>& start,
                                                             const Evaluation& at_start);

}  // namespace obm::coordinator
