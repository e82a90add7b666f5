// Methods that use what both solvers being linear means: J is a quadratic
// of the controls, J(ν) = ½ ‖W^½ (d_n(ν_n) − d_l(ν_l))‖², with
// d_n, d_l affine. The coordinator still sees no matrix: it only asks for
// forward solves, adjoint solves and each field at points.
//
// method = "subspace" (and the substitution start of cgls and lbfgs): J is
// minimized over the affine span of every point evaluated so far, which
// needs no solve because everything is affine. New points are substitution
// from the best combination (the controls each model would get from the
// other, ν_n = u_l at η_c's sites and ν_l = u_n at Γ_c's nodes) and, every
// gradient_every-th, a gradient step. Substitution carries the large-scale
// field (the notch's bending, the far field) that gradient methods from zero
// controls take hundreds of iterations to find.
//
// method = "cgls": conjugate gradients on the normal equations (CGLS,
// Hestenes–Stiefel) of ½ ‖A ν − b‖² + ½ Σ λ_k ν_k². Per iteration one
// forward solve per side at a trial point gives A p, and one adjoint per side
// the gradient; the step is exact because J is quadratic.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "coupling.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {
namespace {

using Vector = Eigen::VectorXd;

Vector toVector(const std::vector<double>& v) {
  return Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<double> toStd(const Vector& v) { return {v.data(), v.data() + v.size()}; }

// One evaluated point of the subspace method: its controls, both sides'
// overlap values, and G of it (each model's field at the other's control
// sites; empty when the participants cannot evaluate). All are affine in the
// controls, so every combination of points is known without a solve.
struct Point {
  Vector x, d_n, d_l, G;
};

// The step from `from` to `to`, and a point moved by a step: exact, since
// the controls, the overlap values and G are all affine in the controls.
Point stepBetween(const Point& from, const Point& to) {
  return Point{to.x - from.x, to.d_n - from.d_n, to.d_l - from.d_l, to.G.size() > 0 ? Vector(to.G - from.G) : Vector()};
}

Point movedBy(const Point& p, const Point& step) {
  return Point{p.x + step.x, p.d_n + step.d_n, p.d_l + step.d_l, p.G.size() > 0 ? Vector(p.G + step.G) : Vector()};
}

Point combine(const std::vector<Point>& points, const Vector& c) {
  Point result = points[0];
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    const Point& p = points[static_cast<size_t>(i + 1)];
    result.x += c[i] * (p.x - points[0].x);
    result.d_n += c[i] * (p.d_n - points[0].d_n);
    result.d_l += c[i] * (p.d_l - points[0].d_l);
    if (result.G.size() > 0) result.G += c[i] * (p.G - points[0].G);
  }
  return result;
}

}  // namespace

std::string Optimizer::settledReason() const {
  return "the coupled field settled (overlap values and J within change_tolerance = " +
         (std::ostringstream() << settings_.change_tolerance).str() + " of the iterate " +
         std::to_string(settings_.change_window) + " back)";
}

Optimizer::SubspaceOutcome Optimizer::subspaceIterations(const std::vector<double>& start, const Evaluation& at_start,
                                                         long forward_budget, bool with_rigid_motions) {
  const Vector lambda = toVector(lambda_);
  const Vector sqrt_lambda = lambda.cwiseSqrt();
  const Vector w = toVector(problem_.valueWeights());
  const Vector sqrt_w = w.cwiseSqrt();
  const bool substitute = useSubstitution();
  const bool gradients = problem_.gradientSource() != GradientSource::kNone;
  if (!substitute && !gradients)
    throw ConfigError("coordinator.method = 'subspace' needs gradients or participants that evaluate their fields");
  const long every = substitute ? (gradients ? settings_.gradient_every : 0) : 1;  // 1: gradient steps only
  const size_t memory = static_cast<size_t>(settings_.subspace_memory);

  auto pointFrom = [&](const Vector& x, const Evaluation& e) {
    return Point{x, toVector(e.d_nonlocal), toVector(e.d_local),
                 substitute ? toVector(problem_.substitutionControls()) : Vector()};
  };
  std::vector<Point> points{pointFrom(toVector(start), at_start)};
  // The rigid motions of all control sites, kept in the span for good: each
  // as its step (scale_U_ long per control, rms), re-based on the best
  // combination when the memory is cut.
  std::vector<Point> rigid_steps;
  if (with_rigid_motions) {
    const auto motions = problem_.rigidMotionControls();
    if (motions.empty())
      obm::log::info() << "subspace iterations: no rigid motions in the span (a participant announced no control "
                          "sites, or not one per three controls)";
    for (const auto& motion : motions) {
      if (problem_.forwardSolves() + 2 > forward_budget) break;
      const Vector moved = toVector(start) + scale_U_ * toVector(motion);
      Evaluation at_moved = problem_.forwardOnly(toStd(moved));
      points.push_back(pointFrom(moved, at_moved));
      rigid_steps.push_back(stepBetween(points[0], points.back()));
    }
    if (!rigid_steps.empty())
      obm::log::info() << "subspace iterations: " << rigid_steps.size()
                       << " rigid motions of all control sites kept in the span (" << rigid_steps.size()
                       << " forward solves)";
  }
  obm::log::info() << "subspace iterations: J minimized over the span of every evaluated point; new points by "
                   << (substitute ? "substitution (each model's field at the other's control sites)" : "")
                   << (substitute && every > 0 ? ", every " + std::to_string(every) + "th by " : "")
                   << (every > 0 ? "a gradient step" : "") << "; at most " << forward_budget << " forward solves";
  SubspaceOutcome outcome;
  Point best = points[0];
  Evaluation best_evaluation = at_start;
  Evaluation measured = at_start;  // the last solve at a best combination
  bool diagnosed = true;           // the last history row has the solvers' diagnostics
  for (long iteration = 1;; ++iteration) {
    // min over the affine hull p_0 + Σ c_i (p_i − p_0) of ½ |W^½ (d_n − d_l)|² + ½ Σ λ x²:
    // a small dense least-squares problem, one column per point.
    const Eigen::Index k = static_cast<Eigen::Index>(points.size()) - 1;
    Vector c = Vector::Zero(k);
    if (k > 0) {
      const Eigen::Index m = sqrt_w.size(), n = points[0].x.size();
      Eigen::MatrixXd B(m + n, k);
      for (Eigen::Index i = 0; i < k; ++i) {
        const Point& p = points[static_cast<size_t>(i + 1)];
        B.col(i).head(m) = sqrt_w.cwiseProduct((p.d_n - p.d_l) - (points[0].d_n - points[0].d_l));
        B.col(i).tail(n) = sqrt_lambda.cwiseProduct(p.x - points[0].x);
      }
      Vector rhs(m + n);
      rhs.head(m) = -sqrt_w.cwiseProduct(points[0].d_n - points[0].d_l);
      rhs.tail(n) = -sqrt_lambda.cwiseProduct(points[0].x);
      // Unit columns: a substitution step near the fixed point is small next
      // to a gradient step, and must not look dependent for being small.
      Vector column_norm = B.colwise().norm().transpose();
      for (auto& v : column_norm) v = v > 0 ? v : 1.0;
      B = B * column_norm.cwiseInverse().asDiagonal();
      Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> qr(B);
      qr.setThreshold(1e-12);  // a point that adds no new direction is left out
      c = qr.solve(rhs).cwiseQuotient(column_norm);
    }
    best = combine(points, c);
    Evaluation e;
    {
      const Vector diff = best.d_n - best.d_l;
      e.J = 0.5 * diff.dot(w.cwiseProduct(diff));
      e.d_nonlocal = toStd(best.d_n);
      e.d_local = toStd(best.d_l);
      e.diagnostics = at_start.diagnostics;
      for (auto& [name, value] : e.diagnostics) value = std::nan("");  // measured only where a solve ran
    }
    const bool budget_left = problem_.forwardSolves() + 2 <= forward_budget;
    const bool field_settled = settled(e);
    const bool diagnose = settings_.diagnose_every > 0 && iteration % settings_.diagnose_every == 0;
    diagnosed = diagnose || field_settled || !budget_left;
    if (diagnosed) {
      // The combination's own solve: its fields, the solvers' diagnostics,
      // and a check that the participants are affine as assumed.
      measured = problem_.forwardOnly(toStd(best.x));
      const double misfit = (toVector(measured.d_nonlocal) - best.d_n).norm() + (toVector(measured.d_local) - best.d_l).norm();
      const double size = best.d_n.norm() + best.d_l.norm();
      if (!(misfit <= 1e-6 * size))
        throw NumericalError("coordinator.method = 'subspace': a combination of evaluated points misses its own solve by " +
                             std::to_string(misfit / size) +
                             " relative: the participants are not affine in their controls; use method = 'lbfgs'");
      e.diagnostics = measured.diagnostics;  // the change measure keeps using the combination's values
      if (substitute) best.G = toVector(problem_.substitutionControls());
    }
    std::vector<double> g;
    const bool gradient_step = every > 0 && iteration % every == 0;
    if (gradient_step && budget_left && !field_settled) {
      const Vector r = w.cwiseProduct(best.d_n - best.d_l);
      g = toStd(toVector(problem_.gradientFor(toStd(best.x), toStd(r))) + lambda.cwiseProduct(best.x));
    }
    // With the start as the only point, the best combination is the start
    // itself: row 0 already holds it.
    if (k > 0) {
      ++evaluations_;
      writeHistoryRow(e, g.empty() ? -1 : scaledGradientNorm(g));
    }
    best_evaluation = e;
    // The combination minimizes J (+ the Tikhonov term) over a growing span: never worse than before.
    best_J_ = e.J;
    best_controls_ = toStd(best.x);
    writeCheckpoint(best_controls_);
    if (field_settled) {
      outcome.stop_reason = settledReason();
      outcome.converged = true;
      break;
    }
    if (!g.empty() && g0_ > 0 && scaledGradientNorm(g) / g0_ <= settings_.gradient_tolerance) {
      outcome.stop_reason = "|g|/|g0| below gradient_tolerance";
      outcome.converged = true;
      break;
    }
    if (e.J / J0_ <= settings_.objective_tolerance) {
      outcome.stop_reason = "J/J0 below objective_tolerance";
      outcome.converged = true;
      break;
    }
    if (!budget_left) {
      outcome.stop_reason = "forward-solve budget reached (" + std::to_string(forward_budget) + ")";
      break;
    }
    // The next point: substitution from the best combination, or a gradient
    // step from it, which adds the direction J itself prefers (its length is
    // set by the next combination). Measured on the prenotched bar at
    // h = 0.5 after 30 forward solves: PD error 6.79 % with substitution
    // only, 7.96 % alternating, 6.54 % with every third a gradient step
    // (exact minimizer: 6.09 %).
    Vector next = g.empty() ? best.G
                            : Vector(best.x - (std::sqrt(static_cast<double>(g.size())) * scale_U_ /
                                               std::max(toVector(g).norm(), 1e-300)) * toVector(g));
    Evaluation at_next = problem_.forwardOnly(toStd(next));
    // Limited memory: the best combination, exact by affinity, becomes the
    // base point and the oldest points go.
    if (points.size() >= memory) {
      std::vector<Point> kept{best};
      for (const Point& step : rigid_steps) kept.push_back(movedBy(best, step));
      kept.insert(kept.end(), points.end() - static_cast<long>(memory / 2), points.end());
      points = std::move(kept);
    }
    points.push_back(pointFrom(next, at_next));
  }
  if (!diagnosed) {
    // Stopped on the gradient or on J: the result's own solve, for its diagnostics.
    measured = problem_.forwardOnly(toStd(best.x));
    best_evaluation.diagnostics = measured.diagnostics;
    ++evaluations_;
    writeHistoryRow(best_evaluation, -1);
  }
  // The participants' last forward is at the result: what a continuation
  // (cgls, lbfgs) starts from, with the solved overlap values.
  outcome.controls = toStd(best.x);
  outcome.at_controls = measured;
  return outcome;
}

std::pair<std::vector<double>, Evaluation> Optimizer::substitutionStart(const std::vector<double>& start,
                                                                        const Evaluation& at_start) {
  SubspaceOutcome outcome =
      subspaceIterations(start, at_start, problem_.forwardSolves() + settings_.substitution_sweeps + 1, false);
  return {outcome.controls, outcome.at_controls};
}

OptimizationResult Optimizer::runSubspace(std::vector<double> initial) {
  Evaluation first = begin(initial, problem_.gradientSource() != GradientSource::kNone);
  if (first.J == 0) return nothingToOptimize(initial);
  SubspaceOutcome outcome = subspaceIterations(initial, first, settings_.max_evaluations, settings_.rigid_motions);
  OptimizationResult result;
  result.J0 = resume_scales_ ? J0_ : first.J;
  result.controls = outcome.controls;
  result.J = outcome.at_controls.J;
  result.evaluations = evaluations_;
  result.stop_reason = outcome.stop_reason;
  result.budget_exhausted = !outcome.converged;
  result.wall_time = run_time_.seconds();
  best_controls_ = result.controls;
  return result;
}

OptimizationResult Optimizer::runCgls(std::vector<double> initial) {
  if (problem_.gradientSource() == GradientSource::kNone)
    throw ConfigError("coordinator.method = 'cgls' needs gradients (adjoints or finite differences); "
                      "with gradient = 'none' use method = 'lbfgs' (derivative-free)");
  const size_t n = problem_.controlCount();
  Evaluation first = begin(initial, true);
  if (first.J == 0) return nothingToOptimize(initial);
  OptimizationResult result;
  result.J0 = resume_scales_ ? J0_ : first.J;
  const Vector lambda = toVector(lambda_);
  const Vector w = toVector(problem_.valueWeights());
  const Vector sqrt_w = w.cwiseSqrt();
  auto penalty = [&](const Vector& nu) { return 0.5 * nu.dot(lambda.cwiseProduct(nu)); };

  std::vector<double> controls = initial;
  Evaluation current = first;
  const bool substitute = useSubstitution();
  if (substitute) std::tie(controls, current) = substitutionStart(initial, first);
  recent_.clear();  // the minimizer must settle by itself
  obm::log::info() << "CGLS over " << n << " controls" << (substitute ? " from the substitution start" : "")
                   << (settings_.regularization > 0 ? ", Tikhonov weight " + std::to_string(settings_.regularization) : "")
                   << "; scales U=" << scale_U_ << ", J0=" << J0_;

  Vector nu = toVector(controls);
  Vector d_n = toVector(current.d_nonlocal), d_l = toVector(current.d_local);
  auto gradientAt = [&](const Evaluation& e, const Vector& at) {
    // r = W (d_n − d_l) is the adjoint seed (CouplingProblem::evaluate).
    const Vector r = w.cwiseProduct(toVector(e.d_nonlocal) - toVector(e.d_local));
    return Vector(toVector(problem_.gradientFor(toStd(at), toStd(r))) + lambda.cwiseProduct(at));
  };
  Vector g = (!substitute && !first.gradient.empty()) ? Vector(toVector(first.gradient) + lambda.cwiseProduct(nu))
                                                      : gradientAt(current, nu);
  // CG in the scaled controls y = ν / U: ∇_y f = U g.
  Vector s = -scale_U_ * g, p;
  double gamma = s.squaredNorm(), gamma_before = 0;
  double f = current.J + penalty(nu);
  bool converged = false;
  stop_reason_.clear();
  for (long iteration = 0;; ++iteration) {
    const double g_norm = scaledGradientNorm(toStd(g));
    if (g0_ > 0 && g_norm / g0_ <= settings_.gradient_tolerance) {
      stop_reason_ = "|g|/|g0| below gradient_tolerance";
      converged = true;
      break;
    }
    if (current.J / J0_ <= settings_.objective_tolerance) {
      stop_reason_ = "J/J0 below objective_tolerance";
      converged = true;
      break;
    }
    if (problem_.forwardSolves() + (settings_.diagnose_iterates ? 2 : 1) > settings_.max_evaluations) {
      stop_reason_ = "max_evaluations reached (" + std::to_string(settings_.max_evaluations) + " forward solves)";
      break;
    }
    p = iteration == 0 ? s : Vector(s + (gamma / gamma_before) * p);
    // A p from a forward solve at a trial point whose controls are of the
    // overlap's size: far enough from ν that the difference is well above round-off.
    const double tau = std::sqrt(static_cast<double>(n)) / std::max(p.norm(), 1e-300);
    Evaluation trial = problem_.forwardOnly(toStd(nu + tau * scale_U_ * p));
    const Vector q_n = (toVector(trial.d_nonlocal) - d_n) / tau, q_l = (toVector(trial.d_local) - d_l) / tau;
    const Vector q = sqrt_w.cwiseProduct(q_n - q_l);
    const double curvature = q.squaredNorm() + scale_U_ * scale_U_ * p.dot(lambda.cwiseProduct(p));
    if (!(curvature > 0)) {
      stop_reason_ = "no curvature along the search direction (round-off)";
      converged = true;
      break;
    }
    const double step = gamma / curvature;
    nu += step * scale_U_ * p;
    if (settings_.diagnose_iterates) {
      current = problem_.forwardOnly(toStd(nu));
      d_n = toVector(current.d_nonlocal);
      d_l = toVector(current.d_local);
    } else {
      // Affine maps: the overlap values follow from the trial without a solve.
      d_n += step * q_n;
      d_l += step * q_l;
      current.d_nonlocal = toStd(d_n);
      current.d_local = toStd(d_l);
      const Vector diff = d_n - d_l;
      current.J = 0.5 * diff.dot(w.cwiseProduct(diff));
      current.diagnostics = trial.diagnostics;
      for (auto& [name, value] : current.diagnostics) value = std::nan("");  // the trial's, not the iterate's
    }
    g = gradientAt(current, nu);
    s = -scale_U_ * g;
    gamma_before = gamma;
    gamma = s.squaredNorm();
    const double f_new = current.J + penalty(nu);
    ++evaluations_;
    const bool field_settled = settled(current);
    writeHistoryRow(current, scaledGradientNorm(toStd(g)));
    if (f_new < f) {
      best_J_ = current.J;
      best_controls_ = toStd(nu);
      writeCheckpoint(best_controls_);
    }
    f = f_new;
    if (field_settled) {
      stop_reason_ = settledReason();
      converged = true;
      break;
    }
  }
  result.controls = toStd(nu);
  best_controls_ = result.controls;
  result.J = current.J;
  result.evaluations = evaluations_;
  result.stop_reason = stop_reason_;
  result.budget_exhausted = !converged;
  result.wall_time = run_time_.seconds();
  if (settings_.regularization > 0)
    obm::log::info() << "Tikhonov term at the result " << std::scientific << std::setprecision(4)
                     << penalty(nu) << " against J = " << current.J << std::defaultfloat;
  return result;
}

}  // namespace obm::coordinator
