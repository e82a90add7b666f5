#pragma once
#include <optional>
// The optimization problem of docs/design.md §2 (paper eq. 9, 12) seen from the
// coordinator: J(ν) = ½ (d_n − d_l)ᵀ W (d_n − d_l) with d_n, d_l answered by
// the two black-box participants, and its gradient [adjoint_n(r); −adjoint_l(r)]
// with r = W (d_n − d_l).
//
// NLopt works on scaled controls x = ν / U and a scaled objective J / J0,
// where U is a displacement scale taken from the data and J0 = J at the
// start, so that the same scene in mm–MPa and in m–Pa takes the same steps.
#include <cmath>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "obm/coordinator_link.hpp"
#include "obm/timing.hpp"
#include "settings.hpp"

namespace obm::coordinator {

inline double norm(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x * x;
  return std::sqrt(sum);
}

inline double rms(const std::vector<double>& v) {
  return v.empty() ? 0.0 : norm(v) / std::sqrt(static_cast<double>(v.size()));
}

struct Evaluation {
  double J = 0;
  std::vector<double> gradient;  // dJ/dν, physical units; empty when not asked
  sdk::Diagnostics diagnostics;  // "nonlocal.error_l2", ...
  double displacement_scale = 0;  // rms of the overlap values of both sides
  std::vector<double> d_nonlocal, d_local;  // the overlap values themselves
};

class CouplingProblem {
 public:
  CouplingProblem(protocol::CoordinatorLink& link, const protocol::PeerInfo& nonlocal,
                  const protocol::PeerInfo& local, GradientSource gradient_source);

  size_t controlCount() const { return n_nonlocal_ + n_local_; }
  size_t nonlocalControlCount() const { return n_nonlocal_; }
  GradientSource gradientSource() const { return gradient_source_; }

  // One evaluation: both forwards in flight at once, then (if asked) both adjoints.
  Evaluation evaluate(const std::vector<double>& controls, bool with_gradient);
  protocol::PerRole split(const std::vector<double>& controls) const;
  // Forward only: the overlap values of the roles listed in `controls`, all in flight at once.
  protocol::PerRole overlapValues(const protocol::PerRole& controls);
  // Several control vectors per role in one batched request each.
  protocol::CoordinatorLink::Batch overlapValuesBatch(const protocol::CoordinatorLink::Batch& controls);
  // Forward of both sides: J, the overlap values and the diagnostics, no gradient.
  Evaluation forwardOnly(const std::vector<double>& controls) { return evaluate(controls, false); }
  // dJ/dν for the weighted mismatch r = W (d_n − d_l) of the last forward (adjoints, or differences).
  std::vector<double> gradientFor(const std::vector<double>& controls, const std::vector<double>& r);
  // Each side's field (of its last forward) at the other side's control
  // sites, as a control vector: [u_l at the nonlocal sites, u_n at the local sites].
  std::vector<double> substitutionControls();
  // The six rigid motions (translations along x, y, z, rotations about axes
  // through the sites' centroid) of every control site of both sides, as
  // control vectors of unit rms; empty unless both sides announced one site
  // per three controls.
  std::vector<std::vector<double>> rigidMotionControls() const;
  bool canSubstitute() const;
  const std::vector<double>& weights() const { return weights_; }  // Ṽ_i, one per overlap point
  // W of J, one per overlap value (Ṽ_i three times): J = ½ Σ_k W_k (d_n − d_l)_k².
  const std::vector<double>& valueWeights() const { return value_weights_; }
  // λ_k of the Tikhonov term ½ Σ_k λ_k ν_k², for weight α (see Settings::regularization).
  std::vector<double> regularizationWeights(double alpha) const;
  // Solves requested so far, per side (the larger of the two sides).
  long forwardSolves() const { return std::max(forward_solves_[0], forward_solves_[1]); }
  long adjointSolves() const { return std::max(adjoint_solves_[0], adjoint_solves_[1]); }

 private:
  std::vector<double> finiteDifferenceGradient(sdk::Role role, const std::vector<double>& controls,
                                               const std::vector<double>& residual_weighted);

  std::map<sdk::Role, sdk::ForwardResult> forward(const protocol::PerRole& controls);
  protocol::PerRole adjoint(const protocol::PerRole& seeds);

  protocol::CoordinatorLink& link_;
  std::vector<double> weights_;  // Ṽ_i, one per overlap point
  std::vector<double> value_weights_;  // Ṽ_i per overlap value
  long forward_solves_[2] = {0, 0}, adjoint_solves_[2] = {0, 0};  // nonlocal, local
  size_t n_nonlocal_, n_local_;
  bool nonlocal_adjoint_, local_adjoint_;
  GradientSource gradient_source_;
  sdk::OverlapCloud nonlocal_sites_, local_sites_;  // may be empty
  bool can_substitute_ = false;
};

struct OptimizationResult {
  std::vector<double> controls;  // physical units
  double J0 = 0, J = 0;
  long evaluations = 0;
  std::string stop_reason;
  double wall_time = 0;
  bool budget_exhausted = false;  // stopped on max_evaluations, not on a stopping rule
};

// Runs NLopt over the scaled controls and writes history.csv (one row per
// evaluation of J) and checkpoint.txt (the controls after every evaluation).
class Optimizer {
 public:
  Optimizer(CouplingProblem& problem, const Settings& settings, std::filesystem::path run_dir);
  OptimizationResult run(std::vector<double> initial_controls);
  // method = "least_squares": J is a quadratic of the controls when both
  // participants are linear, so its minimizer is one dense linear
  // least-squares solve. Builds ∂d/∂ν column by column from forward solves
  // only (no adjoint needed), checks that the maps are affine, solves with
  // LAPACK's rank-revealing QR (dgelsy) and evaluates J at the result.
  OptimizationResult runLeastSquares(std::vector<double> initial_controls);
  // method = "cgls": conjugate gradients on the normal equations of the
  // (regularized) least-squares problem, one forward and one adjoint per side
  // per iteration (coordinator/src/quadratic.cpp), after the substitution start.
  OptimizationResult runCgls(std::vector<double> initial_controls);
  // The substitution start of cgls and lbfgs: substitution_sweeps forward
  // solves of the subspace iterations from `start` (the participants' last
  // forward, `at_start`). Returns the controls reached and their solve.
  std::pair<std::vector<double>, Evaluation> substitutionStart(const std::vector<double>& start,
                                                               const Evaluation& at_start);
  // method = "subspace" (the default): J minimized over the affine span of
  // every evaluated point, new points by substitution and gradient steps.
  OptimizationResult runSubspace(std::vector<double> initial_controls);
  // A resumed run keeps the scales of the run it resumes (J0, the displacement
  // scale, |g0|), so that its relative tolerances mean the same thing.
  struct Scales {
    double J0 = 0, U = 0, g0 = 0;
  };
  void resumeWith(const Scales& scales) { resume_scales_ = scales; }
  // Central finite differences of J against the assembled gradient along a few
  // random directions; throws NumericalError when they disagree beyond 1e-6.
  double checkGradient(const std::vector<double>& controls);

 private:
  // The start both methods share: the first evaluation, the scales from it
  // (or those of a resumed run), the first history row.
  Evaluation begin(const std::vector<double>& initial_controls, bool with_gradient);
  OptimizationResult nothingToOptimize(const std::vector<double>& initial_controls) const;
  double scaledGradientNorm(const std::vector<double>& gradient) const;  // |g| of the scaled problem
  double objective(const std::vector<double>& x, std::vector<double>& grad);
  double evaluateScaled(const std::vector<double>& x, std::vector<double>& grad);
  static bool sameControls(const std::vector<double>& a, const std::vector<double>& b);
  void writeHistoryRow(const Evaluation& e, double grad_norm);
  struct SubspaceOutcome {
    std::vector<double> controls;
    Evaluation at_controls;  // the solve at the controls (the participants' last forward)
    std::string stop_reason;
    bool converged = false;
  };
  // The iterations of runSubspace, until a stopping rule or `forward_budget`
  // forward solves in all; the result is solved once more for its diagnostics.
  SubspaceOutcome subspaceIterations(const std::vector<double>& start, const Evaluation& at_start,
                                     long forward_budget, bool with_rigid_motions);
  std::string settledReason() const;  // the stop reason of settled()
  // The stopping rule a user reads: overlap values and J stopped changing.
  bool settled(const Evaluation& e);
  bool useSubstitution() const;
  void writeCheckpoint(const std::vector<double>& controls) const;

  CouplingProblem& problem_;
  const Settings& settings_;
  std::filesystem::path run_dir_;
  std::ofstream history_;
  std::vector<std::string> diagnostic_names_;
  Stopwatch run_time_;
  double scale_U_ = 1, J0_ = 1, g0_ = 0;
  double nlopt_scale_ = 1;  // factor on f and g as NLopt sees them (see run())
  long evaluations_ = 0;
  // The last solve and its controls (begin(), then every L-BFGS evaluation).
  std::vector<double> last_controls_;
  Evaluation last_evaluation_;
  double best_J_ = 0;
  double best_f_ = 0;            // J + the Tikhonov term at best_controls_
  std::vector<double> lambda_;   // Tikhonov weights per control (zero without regularization), from begin()
  std::vector<double> best_controls_;
  std::string stop_reason_;
  bool converged_ = false;
  std::exception_ptr pending_error_;
  std::optional<Scales> resume_scales_;
  // settled(): the last change_window + 1 iterates, and the change it measured.
  struct Snapshot {
    std::vector<double> d_n, d_l;
    double J = 0;
  };
  std::deque<Snapshot> recent_;
  double last_change_ = 0;
};

// Reads checkpoint.txt; `scales` gets the written run's scales when the file has them.
std::vector<double> readCheckpoint(const std::filesystem::path& file, size_t expected,
                                   std::optional<Optimizer::Scales>* scales = nullptr);

}  // namespace obm::coordinator
