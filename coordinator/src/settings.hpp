#pragma once
// What the coordinator and the launcher read from a scene: [scene],
// [coordinator], [bus] and [launcher]. The solvers read their own sections.
#include <string>
#include <vector>

#include "obm/scene.hpp"
#include "obm/transport.hpp"

namespace obm::coordinator {

enum class Mode { kCoupled, kNonlocalOnly, kLocalOnly };

// How the gradient of J is obtained.
enum class GradientSource { kAdjoint, kFiniteDifference, kNone /* derivative-free */ };

struct Settings {
  std::string scene_name;
  Mode mode = Mode::kCoupled;
  // [coordinator]
  // auto: subspace, or lbfgs (NLopt's derivative-free BOBYQA) when there
  // are neither gradients nor participants that evaluate their fields.
  std::string method = "auto";  // auto | subspace | cgls | lbfgs | least_squares
  long gradient_every = 3;     // subspace: every n-th new point by a gradient step, the others by substitution (0: never)
  long diagnose_every = 5;     // subspace: solve at the best combination every n iterations for its diagnostics (0: at the end only)
  long subspace_memory = 80;   // subspace: at most this many points in the span
  // subspace: the six rigid motions of all control sites together (both
  // sides moved alike) stay in the span from the start (6 forward solves).
  // J barely sees them where the overlap is short against the body: on the
  // long bar, whose clamped ends let its middle deflect like a beam, the
  // method otherwise settles with the PD region translated (31 % error at
  // h = 1/4 after 80 forward solves; 0.67 % after 36 with them). On the
  // prenotched bar, whose ends are on rollers, they cost their 6 solves and
  // the first 30 solves' accuracy (docs/coupled_solve.md): on request.
  bool rigid_motions = false;
  // Where the methods start: "substitution" (the subspace method's first
  // sweeps; needs participants that evaluate their fields) or "zero" (the
  // controls of the start, zero unless resumed). "auto": substitution when
  // both sides can evaluate. For subspace it decides whether substitution
  // points are used at all.
  std::string start = "auto";
  long substitution_sweeps = 29;         // cgls, lbfgs: forward solves of the substitution start
  // Tikhonov weight α: J + ½ α V_o Σ_sides Σ_j ŵ_j |ν_j|² with V_o the
  // overlap's volume and ŵ_j the control sites' measures normalized per
  // side, so α compares the mean square of the controls with the mean
  // square of the mismatch over the overlap (dimensionless, mesh- and
  // unit-independent). 0: the exact minimizer of J. cgls and least_squares.
  double regularization = 0;
  // The coupled field has settled when the overlap values of both sides
  // (relative to their size) and J (relative to J0) differ from those
  // change_window iterations before by less than change_tolerance.
  double change_tolerance = 1e-3;
  long change_window = 5;
  // cgls: one more forward solve per iteration at the iterate itself, so
  // that the history shows the solvers' diagnostics (errors) of every iterate.
  bool diagnose_iterates = true;
  double least_squares_memory_gib = 8;  // refuse a dense ∂d/∂ν larger than this
  double least_squares_rcond = 1e-13;
  long batch_size = 32;  // least_squares: control vectors per batched forward request   // directions of the column-scaled A weaker than this · σ_max are dropped
  std::string gradient = "auto";  // auto | adjoint | finite_difference | none
  std::string without_adjoint = "finite_difference";  // what "auto" falls back to
  double gradient_tolerance = 1e-10;  // |g| / |g0|
  double objective_tolerance = 1e-18;  // J / J0
  double step_tolerance = 1e-15;       // relative change of the scaled controls (NLopt xtol_rel)
  long max_evaluations = 2000;
  long lbfgs_memory = 20;
  bool check_gradient = false;
  bool write_checkpoint = true;
  // [bus]
  protocol::TransportOptions transport;
  // [launcher]
  std::string nonlocal_program = "pd_solver";
  std::string local_program = "fe_solver";
  std::vector<std::string> nonlocal_args, local_args;  // extra command-line arguments
  // [launcher] np_nonlocal / np_local: the solver runs under mpirun on that
  // many ranks; 0 (the key absent): started directly, one process.
  long long nonlocal_ranks = 0, local_ranks = 0;

  // Reads and validates the sections; unknown keys are errors. `check_solvers`
  // also requires the solver sections that the mode needs to be present.
  static Settings read(scene::Scene& scene);
};

const char* modeName(Mode mode);

}  // namespace obm::coordinator
