// method = "subspace" (and the substitution start of cgls and lbfgs): J is
// minimized over the affine span of every point evaluated so far, which
// needs no solve because both participants are linear (J is a quadratic of
// the controls, d_n and d_l affine). New points are substitution from the
// best combination (the controls each model would get from the other,
// ν_n = u_l at η_c's sites and ν_l = u_n at Γ_c's nodes) and, every
// gradient_every-th, a gradient step. Substitution carries the large-scale
// field (the notch's bending, the far field) that gradient methods from zero
// controls take hundreds of iterations to find (docs/coupled_solve.md).
#include "obm/numbers.hpp"
#include "subspace.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <functional>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {
namespace {

// 1st, 2nd, 3rd, 4th, ..., 11th, 12th, 13th, 21st, ...
std::string ordinal(long n) {
  const long tens = n % 100, units = n % 10;
  const char* suffix = tens >= 11 && tens <= 13 ? "th" : units == 1 ? "st" : units == 2 ? "nd" : units == 3 ? "rd" : "th";
  return std::to_string(n) + suffix;
}

using Vector = Eigen::VectorXd;

Vector toVector(const std::vector<double>& v) {
  return Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<double> toStd(const Vector& v) { return {v.data(), v.data() + v.size()}; }

// One evaluated point: its controls, both sides' overlap values, and G of it
// (each model's field at the other's control sites; empty when the
// participants cannot evaluate). All are affine in the controls, so every
// combination of points is known without a solve.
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

// min over the affine hull p_0 + Σ c_i (p_i − p_0) of ½ |W^½ (d_n − d_l)|² + ½ Σ λ x²:
// a small dense least-squares problem, one column per point.
Point bestCombination(const std::vector<Point>& points, const Vector& sqrt_w, const Vector& sqrt_lambda) {
  const Eigen::Index k = static_cast<Eigen::Index>(points.size()) - 1;
  if (k == 0) return points[0];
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
  return combine(points, qr.solve(rhs).cwiseQuotient(column_norm));
}

// The rigid motions of all control sites, each as a point solved once at the
// start moved by it (scale U long per control, rms).
std::vector<Point> rigidMotionPoints(CoupledRun& run, const Point& start, long forward_budget,
                                     const std::function<Point(const Vector&, const Evaluation&)>& pointFrom) {
  std::vector<Point> moved_points;
  const auto motions = run.problem().rigidMotionControls();
  if (motions.empty())
    obm::log::info() << "subspace iterations: no rigid motions in the span (a participant announced no control "
                        "sites, or not one per three controls)";
  for (const auto& motion : motions) {
    if (run.problem().forwardSolves() + 2 > forward_budget) break;
    const Vector moved = start.x + run.U() * toVector(motion);
    moved_points.push_back(pointFrom(moved, run.problem().forwardOnly(toStd(moved))));
  }
  if (!moved_points.empty())
    obm::log::info() << "subspace iterations: " << moved_points.size()
                     << " rigid motions of all control sites kept in the span (" << moved_points.size()
                     << " forward solves)";
  return moved_points;
}

// The combination's own solve: its diagnostics, and a check that the
// participants are affine as the method assumes.
Evaluation solveAt(CoupledRun& run, const Point& best) {
  Evaluation measured = run.problem().forwardOnly(toStd(best.x));
  const double misfit =
      (toVector(measured.d_nonlocal) - best.d_n).norm() + (toVector(measured.d_local) - best.d_l).norm();
  const double size = best.d_n.norm() + best.d_l.norm();
  if (!(misfit <= 1e-6 * size))
    throw NumericalError("coordinator.method = 'subspace': a combination of evaluated points misses its own solve by " +
                         std::to_string(misfit / size) +
                         " relative: the participants are not affine in their controls; use method = 'lbfgs'");
  return measured;
}

class SubspaceMethod : public MethodWithOptions<SubspaceOptions> {
 public:
  using MethodWithOptions::MethodWithOptions;
  OptimizationResult run(CoupledRun& run, const std::vector<double>& initial) override {
    Evaluation first = run.begin(initial, run.problem().gradientSource() != GradientSource::kNone);
    if (first.J == 0) return run.nothingToOptimize(initial);
    SubspaceOutcome outcome = subspaceIterations(run, options_, initial, first, run.settings().max_evaluations);
    return run.result(outcome.controls, outcome.at_controls.J, outcome.stop_reason, outcome.converged);
  }
};

}  // namespace

SubspaceOutcome subspaceIterations(CoupledRun& run, const SubspaceOptions& options, const std::vector<double>& start,
                                   const Evaluation& at_start, long forward_budget) {
  CouplingProblem& problem = run.problem();
  Recorder& recorder = run.recorder();
  const Settings& settings = run.settings();
  const Vector lambda = toVector(run.tikhonovWeights());
  const Vector sqrt_lambda = lambda.cwiseSqrt();
  const Vector w = toVector(problem.valueWeights());
  const Vector sqrt_w = w.cwiseSqrt();
  const bool substitute = run.useSubstitution();
  const bool gradients = problem.gradientSource() != GradientSource::kNone;
  if (!substitute && !gradients)
    throw ConfigError("coordinator.method = 'subspace' needs gradients or participants that evaluate their fields");
  const long every = substitute ? (gradients ? options.gradient_every : 0) : 1;  // 1: gradient steps only
  const size_t memory = static_cast<size_t>(options.memory);

  auto pointFrom = [&](const Vector& x, const Evaluation& e) {
    return Point{x, toVector(e.d_nonlocal), toVector(e.d_local),
                 substitute ? toVector(problem.substitutionControls()) : Vector()};
  };
  std::vector<Point> points{pointFrom(toVector(start), at_start)};
  // The rigid motions stay in the span for good: kept as steps, re-based on
  // the best combination whenever the memory is cut.
  std::vector<Point> rigid_steps;
  if (options.rigid_motions)
    for (Point& moved : rigidMotionPoints(run, points[0], forward_budget, pointFrom)) {
      rigid_steps.push_back(stepBetween(points[0], moved));
      points.push_back(std::move(moved));
    }
  obm::log::info() << "subspace iterations: J minimized over the span of every evaluated point; new points by "
                   << (substitute ? "substitution (each model's field at the other's control sites)" : "")
                   << (substitute && every > 0 ? ", every " + ordinal(every) + " by " : "")
                   << (every > 0 ? "a gradient step" : "") << "; at most " << forward_budget << " forward solves";
  SubspaceOutcome outcome;
  Point best = points[0];
  Evaluation best_evaluation = at_start;
  Evaluation measured = at_start;  // the last solve at a best combination
  bool diagnosed = true;           // the last history row has the solvers' diagnostics
  for (long iteration = 1;; ++iteration) {
    best = bestCombination(points, sqrt_w, sqrt_lambda);
    Evaluation e;
    {
      const Vector diff = best.d_n - best.d_l;
      e.J = 0.5 * diff.dot(w.cwiseProduct(diff));
      e.d_nonlocal = toStd(best.d_n);
      e.d_local = toStd(best.d_l);
      e.diagnostics = at_start.diagnostics;
      for (auto& [name, value] : e.diagnostics) value = std::nan("");  // measured only where a solve ran
    }
    const bool budget_left = problem.forwardSolves() + 2 <= forward_budget;
    const bool field_settled = recorder.changeRule().settled(e, run.J0());
    const bool diagnose = options.diagnose_every > 0 && iteration % options.diagnose_every == 0;
    diagnosed = diagnose || field_settled || !budget_left;
    if (diagnosed) {
      measured = solveAt(run, best);
      e.diagnostics = measured.diagnostics;  // the change measure keeps using the combination's values
      if (substitute) best.G = toVector(problem.substitutionControls());
    }
    std::vector<double> g;
    const bool gradient_step = every > 0 && iteration % every == 0;
    if (gradient_step && budget_left && !field_settled) {
      const Vector r = w.cwiseProduct(best.d_n - best.d_l);
      g = toStd(toVector(problem.gradientFor(toStd(best.x), toStd(r))) + lambda.cwiseProduct(best.x));
    }
    // With the start as the only point, the best combination is the start
    // itself: row 0 already holds it.
    if (points.size() > 1) recorder.record(e, g.empty() ? -1 : recorder.scaledGradientNorm(g));
    best_evaluation = e;
    // The combination minimizes J (+ the Tikhonov term) over a growing span: never worse than before.
    recorder.checkpoint(toStd(best.x));
    if (field_settled) {
      outcome.stop_reason = recorder.changeRule().reason();
      outcome.converged = true;
      break;
    }
    if (!g.empty() && run.g0() > 0 && recorder.scaledGradientNorm(g) / run.g0() <= settings.gradient_tolerance) {
      outcome.stop_reason = "|g|/|g0| below gradient_tolerance";
      outcome.converged = true;
      break;
    }
    if (e.J / run.J0() <= settings.objective_tolerance) {
      outcome.stop_reason = "J/J0 below objective_tolerance";
      outcome.converged = true;
      break;
    }
    if (!budget_left) {
      outcome.stop_reason = forward_budget == settings.max_evaluations
                                ? run.budgetReason()
                                : "forward-solve budget reached (" + std::to_string(forward_budget) + ")";
      break;
    }
    // The next point: substitution from the best combination, or a gradient
    // step from it, which adds the direction J itself prefers (its length is
    // set by the next combination; docs/coupled_solve.md compares the mixes).
    Vector next = g.empty() ? best.G
                            : Vector(best.x - (std::sqrt(static_cast<double>(g.size())) * run.U() /
                                               positiveFloor(toVector(g).norm())) * toVector(g));
    Evaluation at_next = problem.forwardOnly(toStd(next));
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
    measured = problem.forwardOnly(toStd(best.x));
    best_evaluation.diagnostics = measured.diagnostics;
    recorder.record(best_evaluation, -1);
  }
  // The participants' last forward is at the result: what a continuation
  // (cgls, lbfgs) starts from, with the solved overlap values.
  outcome.controls = toStd(best.x);
  outcome.at_controls = measured;
  return outcome;
}

std::pair<std::vector<double>, Evaluation> substitutionStart(CoupledRun& run, long sweeps,
                                                             const std::vector<double>& start,
                                                             const Evaluation& at_start) {
  SubspaceOutcome outcome = subspaceIterations(run, SubspaceOptions{}, start, at_start,
                                               run.problem().forwardSolves() + sweeps + 1);
  run.recorder().changeRule().restart();  // the method that continues must settle by itself
  return {outcome.controls, outcome.at_controls};
}

MethodKind subspaceMethod() {
  return builtInMethod<SubspaceMethod, SubspaceOptions>(
      "subspace",
      "J minimized over the span of every evaluated point, new points by substitution and gradient "
      "steps",
      {"gradient_every", "diagnose_every", "memory", "rigid_motions"},
      {{"gradient_every", "gradient_every"},
       {"diagnose_every", "diagnose_every"},
       {"memory", "subspace_memory"},
       {"rigid_motions", "rigid_motions"}},
      [](MethodTable& source, SubspaceOptions& options) {
        options.gradient_every =
            source.nonNegativeInteger("gradient_every", options.gradient_every);
        options.diagnose_every =
            source.nonNegativeInteger("diagnose_every", options.diagnose_every);
        options.memory = source.positiveInteger("memory", options.memory);
        if (options.memory < 4) source.fail("memory", "must be at least 4");
        options.rigid_motions = source.flag("rigid_motions", options.rigid_motions);
      });
}

}  // namespace obm::coordinator
