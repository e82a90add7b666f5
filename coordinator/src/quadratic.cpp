// Methods that use what both solvers being linear means: J is a quadratic
// of the controls, J(ν) = ½ ‖W^½ (d_n(ν_n) − d_l(ν_l))‖², with
// d_n, d_l affine. The coordinator still sees no matrix: it only asks for
// forward solves, adjoint solves and (for the start) each field at points.
//
// The start (start = "substitution"): the controls each model would get
// from the other, ν_n = u_l at η_c's sites and ν_l = u_n at Γ_c's nodes,
// i.e. the fixed point of a Schwarz iteration ν = G(ν). Both sides sweep at
// once; IQN-ILS (Degroote et al. 2009, as preCICE accelerates its coupling)
// turns the differences of past sweeps into a least-squares model of the
// inverse Jacobian of G − I. The fixed point is not the minimizer of J, but
// it carries the large-scale field (the notch's bending, the far field) that
// gradient methods from zero controls take hundreds of iterations to find.
//
// The minimizer (method = "cgls"): conjugate gradients on the normal
// equations (CGLS, Hestenes–Stiefel) of ½ ‖A ν − b‖² + ½ Σ λ_k ν_k². Per
// iteration one forward solve per side at a trial point gives A p, and one
// adjoint per side the gradient; the step is exact because J is quadratic.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>

#include "coupling.hpp"
#include "obm/errors.hpp"

namespace obm::coordinator {
namespace {

using Vector = Eigen::VectorXd;

Vector toVector(const std::vector<double>& v) {
  return Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<double> toStd(const Vector& v) { return {v.data(), v.data() + v.size()}; }

}  // namespace

std::pair<std::vector<double>, Evaluation> Optimizer::substitutionStart(const std::vector<double>& start,
                                                                        const Evaluation& at_start) {
  const Vector lambda = toVector(problem_.regularizationWeights(settings_.regularization));
  Vector sqrt_w(static_cast<Eigen::Index>(3 * problem_.weights().size()));
  for (Eigen::Index k = 0; k < sqrt_w.size(); ++k) sqrt_w[k] = std::sqrt(problem_.weights()[static_cast<size_t>(k / 3)]);
  // Every evaluated point: its controls, weighted mismatch W^½ (d_n − d_l), and
  // G of it. All three are affine in the controls, so any combination of
  // evaluated points is known without a solve.
  std::vector<Vector> X, M, Gs;
  std::vector<Evaluation> evaluations;
  Vector x = toVector(start);
  Evaluation current = at_start;
  Vector best_x = x, best_G;
  double best_f = 0;
  std::cout << "coordinator: substitution start: Schwarz sweeps (both sides at once), each from the combination "
               "of all past sweeps that minimizes J; at most "
            << settings_.substitution_sweeps << std::endl;
  for (long sweep = 0;; ++sweep) {
    X.push_back(x);
    M.push_back(sqrt_w.cwiseProduct(toVector(current.d_nonlocal) - toVector(current.d_local)));
    Gs.push_back(toVector(problem_.substitutionControls()));
    // min over the affine hull x_0 + Σ c_i (x_i − x_0) of ½ |M(x)|² + ½ Σ λ x²:
    // a small dense least-squares problem (one column per sweep).
    const Eigen::Index k = static_cast<Eigen::Index>(X.size()) - 1;
    Vector c = Vector::Zero(k);
    if (k > 0) {
      const Vector sqrt_lambda = lambda.cwiseSqrt();
      Eigen::MatrixXd B(M[0].size() + x.size(), k);
      for (Eigen::Index i = 0; i < k; ++i) {
        B.col(i).head(M[0].size()) = M[static_cast<size_t>(i + 1)] - M[0];
        B.col(i).tail(x.size()) = sqrt_lambda.cwiseProduct(X[static_cast<size_t>(i + 1)] - X[0]);
      }
      Vector rhs(B.rows());
      rhs.head(M[0].size()) = -M[0];
      rhs.tail(x.size()) = -sqrt_lambda.cwiseProduct(X[0]);
      Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> qr(B);
      qr.setThreshold(1e-12);  // a sweep that adds no new direction is left out
      c = qr.solve(rhs);
    }
    auto combine = [&](const std::vector<Vector>& v) {
      Vector result = v[0];
      for (Eigen::Index i = 0; i < k; ++i) result += c[i] * (v[static_cast<size_t>(i + 1)] - v[0]);
      return result;
    };
    best_x = combine(X);
    best_G = combine(Gs);
    const Vector best_M = combine(M);
    best_f = 0.5 * best_M.squaredNorm() + 0.5 * best_x.dot(lambda.cwiseProduct(best_x));
    const double mismatch = (best_G - best_x).norm() / std::max(best_G.norm(), 1e-300);
    std::cout << "coordinator: substitution sweep " << sweep << ": best combination J/J0 = " << std::scientific
              << std::setprecision(3) << 0.5 * best_M.squaredNorm() / J0_ << ", |G(nu) - nu| / |G(nu)| = " << mismatch
              << std::defaultfloat << std::endl;
    if (mismatch <= settings_.substitution_tolerance || sweep + 1 >= settings_.substitution_sweeps) break;
    // The next point: substitution from the best combination, or (every
    // substitution_gradient_every-th sweep) a gradient step from it, which
    // adds the direction J itself prefers; the next combination sets its
    // length. Measured on the prenotched bar at h = 0.5 after 30 forward
    // solves: PD error 6.79 % with substitution only, 7.96 % alternating,
    // 6.54 % with every third (exact minimizer: 6.09 %).
    const long every = settings_.substitution_gradient_every;
    if (every > 0 && problem_.gradientSource() != GradientSource::kNone && sweep % every == every - 1) {
      std::vector<double> seed = toStd(sqrt_w.cwiseProduct(best_M));
      const Vector g = toVector(problem_.gradientFor(toStd(best_x), seed)) + lambda.cwiseProduct(best_x);
      x = best_x - (std::sqrt(static_cast<double>(g.size())) * scale_U_ / std::max(g.norm(), 1e-300)) * g;
    } else {
      x = best_G;
    }
    current = problem_.forwardOnly(toStd(x));
    ++evaluations_;
    const bool field_settled = settled(current);
    writeHistoryRow(current, -1);
    if (field_settled) {
      std::cout << "coordinator: substitution start: the coupled field stopped changing" << std::endl;
      X.push_back(x);
      break;
    }
  }
  // The best combination is known only by its overlap values: one forward
  // solve gives its fields (and the solvers' diagnostics of it).
  (void)best_f;
  Evaluation at_best = problem_.forwardOnly(toStd(best_x));
  ++evaluations_;
  settled(at_best);
  writeHistoryRow(at_best, -1);
  if (at_best.J < best_J_) {
    best_J_ = at_best.J;
    best_controls_ = toStd(best_x);
    writeCheckpoint(best_controls_);
  }
  return {toStd(best_x), at_best};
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
  const Vector lambda = toVector(problem_.regularizationWeights(settings_.regularization));
  const Vector sqrt_w = [&] {
    Vector w(static_cast<Eigen::Index>(3 * problem_.weights().size()));
    for (Eigen::Index k = 0; k < w.size(); ++k) w[k] = std::sqrt(problem_.weights()[static_cast<size_t>(k / 3)]);
    return w;
  }();
  auto weightedMismatch = [&](const Evaluation& e) { return toStd(sqrt_w.cwiseProduct(toVector(e.d_nonlocal) - toVector(e.d_local))); };
  auto penalty = [&](const Vector& nu) { return 0.5 * nu.dot(lambda.cwiseProduct(nu)); };

  std::vector<double> controls = initial;
  Evaluation current = first;
  const bool substitute = useSubstitution();
  if (substitute) std::tie(controls, current) = substitutionStart(initial, first);
  quiet_iterations_ = 0;  // the minimizer must settle by itself
  std::cout << "coordinator: CGLS over " << n << " controls" << (substitute ? " from the substitution start" : "")
            << (settings_.regularization > 0 ? ", Tikhonov weight " + std::to_string(settings_.regularization) : "")
            << "; scales U=" << scale_U_ << ", J0=" << J0_ << std::endl;

  Vector nu = toVector(controls);
  Vector d_n = toVector(current.d_nonlocal), d_l = toVector(current.d_local);
  auto gradientAt = [&](const Evaluation& e, const Vector& at) {
    // r = W (d_n − d_l) is the adjoint seed (CouplingProblem::evaluate).
    std::vector<double> r = weightedMismatch(e);
    for (size_t k = 0; k < r.size(); ++k) r[k] *= sqrt_w[static_cast<Eigen::Index>(k)];
    return Vector(toVector(problem_.gradientFor(toStd(at), r)) + lambda.cwiseProduct(at));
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
      current.J = 0.5 * diff.dot(sqrt_w.cwiseProduct(sqrt_w).cwiseProduct(diff));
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
      stop_reason_ = "the coupled field settled (overlap values and J changed by less than change_tolerance = " +
                     std::to_string(settings_.change_tolerance) + " for " + std::to_string(settings_.change_window) +
                     " iterations)";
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
  result.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  if (settings_.regularization > 0)
    std::cout << "coordinator: Tikhonov term at the result " << std::scientific << std::setprecision(4)
              << penalty(nu) << " against J = " << current.J << std::defaultfloat << std::endl;
  return result;
}

}  // namespace obm::coordinator
