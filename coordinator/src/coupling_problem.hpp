#pragma once
// The optimization problem of docs/design.md §2 (paper eq. 9, 12) seen from the
// coordinator: J(ν) = ½ (d_n − d_l)ᵀ W (d_n − d_l) with d_n, d_l answered by
// the two black-box participants, and its gradient [adjoint_n(r); −adjoint_l(r)]
// with r = W (d_n − d_l). Every method (method.hpp) asks its questions here;
// none of them talks to the bus.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "obm/coordinator_link.hpp"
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
  // Solves requested so far, per side (the larger of the two sides),
  // those of the run a resumed run continues included.
  long forwardSolves() const { return std::max(forward_solves_[0], forward_solves_[1]); }
  long adjointSolves() const { return std::max(adjoint_solves_[0], adjoint_solves_[1]); }
  // A resumed run continues the counts of the run it resumes (Recorder::Spent).
  void countEarlierSolves(long forward, long adjoint);
  // An accepted iterate (the Recorder's rows): its mismatch sets the
  // tolerance of the inexact solves that follow.
  void noteIterate(const Evaluation& iterate);
  // Inexact solves (Settings::solve_tolerance_factor); factor 0: off.
  void setInexactSolves(double factor, double loosest) {
    solve_tolerance_factor_ = factor;
    loosest_solve_tolerance_ = loosest;
  }

 private:
  std::vector<double> finiteDifferenceGradient(sdk::Role role, const std::vector<double>& controls,
                                               const std::vector<double>& residual_weighted);

  std::map<sdk::Role, sdk::ForwardResult> forward(const protocol::PerRole& controls);
  protocol::PerRole adjoint(const protocol::PerRole& seeds);
  // Before every forward and adjoint request: asks the participants for the
  // solve tolerance the best mismatch so far calls for, when it moved a decade.
  void adaptSolveTolerance();

  protocol::CoordinatorLink& link_;
  std::vector<double> weights_;  // Ṽ_i, one per overlap point
  std::vector<double> value_weights_;  // Ṽ_i per overlap value
  long forward_solves_[2] = {0, 0}, adjoint_solves_[2] = {0, 0};  // nonlocal, local
  size_t n_nonlocal_, n_local_;
  bool nonlocal_adjoint_, local_adjoint_;
  GradientSource gradient_source_;
  sdk::OverlapCloud nonlocal_sites_, local_sites_;  // may be empty
  bool can_substitute_ = false;
  double solve_tolerance_factor_ = 0, loosest_solve_tolerance_ = 0;
  double best_mismatch_ = 1;        // rms(d_n − d_l) / displacement scale, the least so far
  double requested_tolerance_ = 0;  // what the participants were last asked for (0: their own)
};

// Central finite differences of J against the assembled gradient along a few
// random directions; throws NumericalError when they disagree beyond 1e-6.
double checkGradient(CouplingProblem& problem, const std::vector<double>& controls);

}  // namespace obm::coordinator
