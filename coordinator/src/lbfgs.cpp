// method = "lbfgs": NLopt's L-BFGS (Luksan) over the scaled controls
// x = ν / U and the scaled objective J / J0, as the paper has it, after the
// substitution start when the participants can evaluate their fields; NLopt's
// derivative-free BOBYQA when there is no gradient (gradient = "none").
//
// NLopt sees every evaluation, line-search trial points included, and tells
// nothing of which it accepted. The stopping rule reads accepted iterates
// only: here the evaluations that lower the best J (+ the Tikhonov term) so
// far. Every accepted L-BFGS iterate is one (the line search demands a
// decrease), and a trial point that lowers the best without being accepted
// is on the way to the point that will be: both are iterates of a descent
// sequence, which is what the rule compares over its window.
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

#include "method.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "subspace.hpp"

namespace obm::coordinator {
namespace {

struct LbfgsOptions : MethodOptions {
  long memory = 20;               // NLopt's vector storage: the gradients L-BFGS keeps
  long substitution_sweeps = 29;  // forward solves of the substitution start
  double step_tolerance = 1e-15;  // relative change of the scaled controls (NLopt xtol_rel)
};

// Thrown inside the NLopt callback to stop on our own (relative) criteria.
struct Stop {};

class LbfgsMethod : public MethodWithOptions<LbfgsOptions> {
 public:
  using MethodWithOptions::MethodWithOptions;
  OptimizationResult run(CoupledRun& run, const std::vector<double>& initial) override;

 private:
  double objective(const std::vector<double>& x, std::vector<double>& grad);
  double evaluateScaled(const std::vector<double>& x, std::vector<double>& grad);
  static bool sameControls(const std::vector<double>& a, const std::vector<double>& b);

  CoupledRun* run_ = nullptr;
  // NLopt works on y = c x and f̃ = k c f (x, f the scaled problem's), so
  // that its gradient is k times ours (see run()).
  double nlopt_scale_ = 1;     // k
  double variable_scale_ = 1;  // c
  // The last solve and its controls, so that NLopt's repeated calls at a
  // point already solved cost nothing.
  std::vector<double> last_controls_;
  Evaluation last_evaluation_;
  double best_J_ = 0, best_f_ = 0;  // J, and J + the Tikhonov term, at best_controls_
  std::vector<double> best_controls_;
  std::string stop_reason_;
  bool stopped_ = false, converged_ = false;
  std::exception_ptr pending_error_;
};

double LbfgsMethod::objective(const std::vector<double>& x, std::vector<double>& grad) {
  // NLopt turns any exception from here into a generic "nlopt failure": keep
  // the real cause and stop NLopt with forced_stop instead (see run()).
  // NLopt's Luksan L-BFGS calls the objective again (about ten times, seen in
  // robust.hang) before it looks at the forced stop: once stopped, stay
  // stopped, or a hanging solver costs ten request timeouts instead of one.
  if (pending_error_ || stopped_) throw nlopt::forced_stop();
  try {
    return evaluateScaled(x, grad);
  } catch (const Stop&) {
    stopped_ = true;
  } catch (...) {
    pending_error_ = std::current_exception();
  }
  throw nlopt::forced_stop();
}

double LbfgsMethod::evaluateScaled(const std::vector<double>& x, std::vector<double>& grad) {
  CoupledRun& run = *run_;
  Recorder& recorder = run.recorder();
  const Settings& settings = run.settings();
  std::vector<double> controls(x.size());
  for (size_t k = 0; k < x.size(); ++k) controls[k] = run.U() * x[k] / variable_scale_;
  const bool want_gradient = !grad.empty();
  // NLopt's first call is at its start, and every restart's at the best
  // point: both were solved already. Solving them again would cost a solve
  // and repeat a history row.
  const bool repeat = sameControls(controls, last_controls_) && (!want_gradient || !last_evaluation_.gradient.empty());
  if (!repeat && !run.budgetAllows(1)) {
    stop_reason_ = run.budgetReason();
    throw Stop{};
  }
  Evaluation e = repeat ? last_evaluation_ : run.problem().evaluate(controls, want_gradient);
  if (!repeat) {
    last_controls_ = controls;
    last_evaluation_ = e;
  }
  // Tikhonov (coordinator.regularization): f = J + ½ Σ λ ν², ∇f = ∇J + λ ν.
  const std::vector<double>& lambda = run.tikhonovWeights();
  const double f = e.J + run.tikhonovTerm(controls);
  if (want_gradient)
    for (size_t k = 0; k < lambda.size(); ++k) e.gradient[k] += lambda[k] * controls[k];
  double grad_norm = 0;
  if (want_gradient) {
    for (size_t k = 0; k < x.size(); ++k) grad[k] = run.U() * e.gradient[k] / run.J0();
    grad_norm = norm(grad);  // of the scaled problem, before the NLopt factor
  }
  // An accepted iterate (see the top of this file) moves the stopping rule;
  // a trial point leaves it as it was.
  const bool accepted = !repeat && f < best_f_;
  const bool field_settled = accepted && recorder.changeRule().settled(e, run.J0());
  if (!repeat) recorder.record(e, grad_norm);
  if (accepted) {
    best_f_ = f;
    best_J_ = e.J;
    best_controls_ = controls;
    recorder.checkpoint(best_controls_);
  }
  if (field_settled) {
    stop_reason_ = recorder.changeRule().reason();
    converged_ = true;
    throw Stop{};
  }
  if (e.J / run.J0() <= settings.objective_tolerance) {
    stop_reason_ = "J/J0 below objective_tolerance";
    converged_ = true;
    throw Stop{};
  }
  if (want_gradient && run.g0() > 0 && grad_norm / run.g0() <= settings.gradient_tolerance) {
    stop_reason_ = "|g|/|g0| below gradient_tolerance";
    converged_ = true;
    throw Stop{};
  }
  for (double& g : grad) g *= nlopt_scale_;  // ∂f̃/∂y = k c ∂f/∂x / c
  return nlopt_scale_ * variable_scale_ * f / run.J0();
}

// Equal to round-off: controls scaled to NLopt's variables and back.
bool LbfgsMethod::sameControls(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.empty()) return false;
  for (size_t k = 0; k < a.size(); ++k)
    if (std::abs(a[k] - b[k]) > 4 * std::numeric_limits<double>::epsilon() * std::max(std::abs(a[k]), std::abs(b[k])))
      return false;
  return true;
}

OptimizationResult LbfgsMethod::run(CoupledRun& run, const std::vector<double>& initial) {
  run_ = &run;
  CouplingProblem& problem = run.problem();
  const size_t n = problem.controlCount();
  const bool derivative_free = problem.gradientSource() == GradientSource::kNone;
  Evaluation first = run.begin(initial, !derivative_free);
  if (first.J == 0) return run.nothingToOptimize(initial);
  last_controls_ = initial;
  last_evaluation_ = first;
  best_J_ = first.J;
  best_f_ = first.J + run.tikhonovTerm(initial);
  best_controls_ = initial;
  // NLopt's L-BFGS (Luksan) stops on a fixed absolute test, max |g_k| <= 1e-6.
  // Its gradient, k times ours, makes that test mean
  // max |g_k| / max |g0_k| <= gradient_tolerance. Scaling f alone by k makes
  // its first step k times too long (its first Hessian guess is the
  // identity); the line search recovers from 1e3 (halving a few times) but
  // not from 1e9 (gradient_tolerance = 1e-15: it gave up at the start). So
  // beyond 1e3 the variables take the rest, y = c x with c = k / 1e3: the
  // Hessian in y is k c / c² = k / c times ours, the first step at most 1e3
  // too long. Up to k = 1e3 (the default tolerances) this is f scaled alone.
  if (!first.gradient.empty()) {
    double g0_max = 0;
    for (double g : first.gradient) g0_max = std::max(g0_max, std::abs(run.U() * g / run.J0()));
    // Bounded, so that an unreachable tolerance cannot overflow f̃.
    if (g0_max > 0) nlopt_scale_ = std::clamp(1e-6 / (run.settings().gradient_tolerance * g0_max), 1.0, 1e10);
    constexpr double kFirstStepExcess = 1e3;
    variable_scale_ = std::max(1.0, nlopt_scale_ / kFirstStepExcess);
  }
  // The substitution start, when the participants can evaluate: L-BFGS then
  // starts from its result, the best point so far.
  if (run.useSubstitution()) {
    auto [controls, at_controls] = substitutionStart(run, options_.substitution_sweeps, initial, first);
    last_controls_ = controls;
    last_evaluation_ = at_controls;
    best_J_ = at_controls.J;
    best_f_ = at_controls.J + run.tikhonovTerm(controls);
    best_controls_ = controls;
  }
  nlopt::opt opt(derivative_free ? nlopt::LN_BOBYQA : nlopt::LD_LBFGS, static_cast<unsigned>(n));
  opt.set_min_objective(
      [](const std::vector<double>& x, std::vector<double>& grad, void* self) {
        return static_cast<LbfgsMethod*>(self)->objective(x, grad);
      },
      this);
  opt.set_xtol_rel(options_.step_tolerance);
  if (!derivative_free) opt.set_vector_storage(static_cast<unsigned>(options_.memory));
  else opt.set_initial_step(1.0);
  obm::log::info() << "optimizing " << n << " controls with "
                   << (derivative_free ? "NLopt LN_BOBYQA (derivative-free)" : "NLopt LD_LBFGS")
                   << (problem.gradientSource() == GradientSource::kFiniteDifference ? ", gradient by central finite differences"
                       : problem.gradientSource() == GradientSource::kAdjoint      ? ", gradient by adjoints"
                                                                                   : "")
                   << "; scales U=" << run.U() << ", J0=" << run.J0();

  // NLopt's L-BFGS ends on internal tests of its own that know nothing of
  // our relative tolerances; restart it from its best point until ours hold,
  // the budget is spent, or a restart makes no progress.
  const long budget = run.settings().max_evaluations;
  for (int restart = 0; restart < 20 && !stopped_ && run.budgetAllows(1); ++restart) {
    std::vector<double> x(n);
    for (size_t k = 0; k < n; ++k) x[k] = variable_scale_ * best_controls_[k] / run.U();
    const double f_before = best_f_;
    // A backstop: the callback stops on the budget itself (a finite-difference
    // gradient costs many forward solves per evaluation). +1: NLopt's first
    // call is at the best point, already solved.
    opt.set_maxeval(static_cast<int>(std::min<long>(budget - problem.forwardSolves() + 1, 1L << 30)));
    double f = 0;
    try {
      nlopt::result status = opt.optimize(x, f);
      switch (status) {
        case nlopt::XTOL_REACHED: stop_reason_ = "step below step_tolerance"; break;
        case nlopt::FTOL_REACHED: stop_reason_ = "objective change below tolerance"; break;
        case nlopt::MAXEVAL_REACHED: stop_reason_ = run.budgetReason(); break;
        default: stop_reason_ = "NLopt ended with status " + std::to_string(static_cast<int>(status)); break;
      }
    } catch (const nlopt::forced_stop&) {
      // handled below: NLopt reports a stop from the callback in more than one way
    } catch (const nlopt::roundoff_limited&) {
      if (!stopped_) stop_reason_ = "NLopt stopped at round-off";
    } catch (const std::runtime_error&) {
      // NLOPT_FAILURE: the line search found no decrease, i.e. J is flat to round-off.
      // NLopt also ends this way after our forced stop: then the callback's reason holds
      // (robust.unit_invariance: "J/J0 below objective_tolerance" was reported as this).
      if (!stopped_) stop_reason_ = "line search found no decrease (round-off)";
    }
    if (pending_error_) std::rethrow_exception(pending_error_);
    if (stopped_) break;
    if (!(best_f_ < f_before)) break;  // no progress: round-off reached
    if (restart + 1 < 20) obm::log::info() << "restarting NLopt from the best point (" << stop_reason_ << ")";
    // A derivative-free restart explores a smaller trust region around the best point.
    if (derivative_free) opt.set_initial_step(1e-3 * std::pow(1e-2, restart));
  }
  // Stopped neither by a rule nor by NLopt at round-off: the budget.
  const bool out_of_budget = !converged_ && !run.budgetAllows(1);
  if (out_of_budget) stop_reason_ = run.budgetReason();
  OptimizationResult result = run.result(best_controls_, best_J_, stop_reason_, converged_);
  result.budget_exhausted = out_of_budget;
  return result;
}

}  // namespace

MethodKind lbfgsMethod() {
  // A table of this method's names and keys; least_squares.cpp's is alike in shape only.
  return builtInMethod<LbfgsMethod, LbfgsOptions>(
      "lbfgs",
      "NLopt L-BFGS (the paper's method) after the substitution start; BOBYQA without gradients",
      {"memory", "substitution_sweeps", "step_tolerance"},
      {{"memory", "lbfgs_memory"},
       {"substitution_sweeps", "substitution_sweeps"},
       {"step_tolerance", "step_tolerance"}},
      [](MethodTable& source, LbfgsOptions& options) {
        options.memory = source.positiveInteger("memory", options.memory);
        options.substitution_sweeps =
            source.positiveInteger("substitution_sweeps", options.substitution_sweeps);
        options.step_tolerance = source.positiveNumber("step_tolerance", options.step_tolerance);
      });
}

}  // namespace obm::coordinator
