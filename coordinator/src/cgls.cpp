// method = "cgls": conjugate gradients on the normal equations (CGLS,
// Hestenes–Stiefel) of ½ ‖A ν − b‖² + ½ Σ λ_k ν_k², where J(ν) =
// ½ ‖W^½ (d_n(ν_n) − d_l(ν_l))‖² is a quadratic of the controls because both
// participants are linear. Per iteration one forward solve per side at a
// trial point gives A p, and one adjoint per side the gradient; the step is
// exact because J is quadratic. The coordinator still sees no matrix.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <tuple>

#include "obm/numbers.hpp"
#include "method.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "subspace.hpp"

namespace obm::coordinator {
namespace {

using Vector = Eigen::VectorXd;

Vector toVector(const std::vector<double>& v) {
  return Eigen::Map<const Vector>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<double> toStd(const Vector& v) { return {v.data(), v.data() + v.size()}; }

struct CglsOptions : MethodOptions {
  long substitution_sweeps = 29;  // forward solves of the substitution start
  // One more forward solve per iteration at the iterate itself, so that the
  // history shows the solvers' diagnostics (errors) of every iterate.
  bool diagnose_iterates = true;
};

// Declared as every method is (least_squares.cpp alike): the class, then its run() reading the run's parts.
class CglsMethod : public MethodWithOptions<CglsOptions> {
 public:
  using MethodWithOptions::MethodWithOptions;
  OptimizationResult run(CoupledRun& run, const std::vector<double>& initial) override;
};

OptimizationResult CglsMethod::run(CoupledRun& run, const std::vector<double>& initial) {
  CouplingProblem& problem = run.problem();
  Recorder& recorder = run.recorder();
  const Settings& settings = run.settings();
  if (problem.gradientSource() == GradientSource::kNone)
    throw ConfigError("coordinator.method = 'cgls' needs gradients (adjoints or finite differences); "
                      "with gradient = 'none' use method = 'lbfgs' (derivative-free)");
  const size_t n = problem.controlCount();
  Evaluation first = run.begin(initial, true);
  if (first.J == 0) return run.nothingToOptimize(initial);
  const Vector lambda = toVector(run.tikhonovWeights());
  const Vector w = toVector(problem.valueWeights());
  const Vector sqrt_w = w.cwiseSqrt();
  auto penalty = [&](const Vector& nu) { return 0.5 * nu.dot(lambda.cwiseProduct(nu)); };

  std::vector<double> controls = initial;
  Evaluation current = first;
  const bool substitute = run.useSubstitution();
  if (substitute) std::tie(controls, current) = substitutionStart(run, options_.substitution_sweeps, initial, first);
  obm::log::info() << "CGLS over " << n << " controls" << (substitute ? " from the substitution start" : "")
                   << (settings.regularization > 0 ? ", Tikhonov weight " + std::to_string(settings.regularization) : "")
                   << "; scales U=" << run.U() << ", J0=" << run.J0();

  Vector nu = toVector(controls);
  Vector d_n = toVector(current.d_nonlocal), d_l = toVector(current.d_local);
  auto gradientAt = [&](const Evaluation& e, const Vector& at) {
    // r = W (d_n − d_l) is the adjoint seed (CouplingProblem::evaluate).
    const Vector r = w.cwiseProduct(toVector(e.d_nonlocal) - toVector(e.d_local));
    return Vector(toVector(problem.gradientFor(toStd(at), toStd(r))) + lambda.cwiseProduct(at));
  };
  Vector g = (!substitute && !first.gradient.empty()) ? Vector(toVector(first.gradient) + lambda.cwiseProduct(nu))
                                                      : gradientAt(current, nu);
  // CG in the scaled controls y = ν / U: ∇_y f = U g.
  const double U = run.U();
  Vector s = -U * g, p;
  double gamma = s.squaredNorm(), gamma_before = 0;
  double f = current.J + penalty(nu);
  bool converged = false;
  std::string stop_reason;
  for (long iteration = 0;; ++iteration) {
    const double g_norm = recorder.scaledGradientNorm(toStd(g));
    if (run.g0() > 0 && g_norm / run.g0() <= settings.gradient_tolerance) {
      stop_reason = "|g|/|g0| below gradient_tolerance";
      converged = true;
      break;
    }
    if (current.J / run.J0() <= settings.objective_tolerance) {
      stop_reason = "J/J0 below objective_tolerance";
      converged = true;
      break;
    }
    if (!run.budgetAllows(options_.diagnose_iterates ? 2 : 1)) {
      stop_reason = run.budgetReason();
      break;
    }
    p = iteration == 0 ? s : Vector(s + (gamma / gamma_before) * p);
    // A p from a forward solve at a trial point whose controls are of the
    // overlap's size: far enough from ν that the difference is well above round-off.
    const double tau = std::sqrt(static_cast<double>(n)) / positiveFloor(p.norm());
    Evaluation trial = problem.forwardOnly(toStd(nu + tau * U * p));
    const Vector q_n = (toVector(trial.d_nonlocal) - d_n) / tau, q_l = (toVector(trial.d_local) - d_l) / tau;
    const Vector q = sqrt_w.cwiseProduct(q_n - q_l);
    const double curvature = q.squaredNorm() + U * U * p.dot(lambda.cwiseProduct(p));
    if (!(curvature > 0)) {
      stop_reason = "no curvature along the search direction (round-off)";
      converged = true;
      break;
    }
    const double step = gamma / curvature;
    nu += step * U * p;
    if (options_.diagnose_iterates) {
      current = problem.forwardOnly(toStd(nu));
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
    s = -U * g;
    gamma_before = gamma;
    gamma = s.squaredNorm();
    const double f_new = current.J + penalty(nu);
    const bool field_settled = recorder.changeRule().settled(current, run.J0());
    recorder.record(current, recorder.scaledGradientNorm(toStd(g)));
    if (f_new < f) recorder.checkpoint(toStd(nu));  // the best so far
    f = f_new;
    if (field_settled) {
      stop_reason = recorder.changeRule().reason();
      converged = true;
      break;
    }
  }
  if (settings.regularization > 0)
    obm::log::info() << "Tikhonov term at the result " << std::scientific << std::setprecision(4) << penalty(nu)
                     << " against J = " << current.J << std::defaultfloat;
  return run.result(toStd(nu), current.J, stop_reason, converged);
}

}  // namespace

MethodKind cglsMethod() {
  return builtInMethod<CglsMethod, CglsOptions>(
      "cgls", "conjugate gradients on the normal equations, after the substitution start",
      {"substitution_sweeps", "diagnose_iterates"},
      {{"substitution_sweeps", "substitution_sweeps"}, {"diagnose_iterates", "diagnose_iterates"}},
      [](MethodTable& source, CglsOptions& options) {
        options.substitution_sweeps =
            source.positiveInteger("substitution_sweeps", options.substitution_sweeps);
        options.diagnose_iterates = source.flag("diagnose_iterates", options.diagnose_iterates);
      });
}

}  // namespace obm::coordinator
