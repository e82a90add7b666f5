#include "method.hpp"

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {

CoupledRun::CoupledRun(CouplingProblem& problem, Recorder& recorder, const Settings& settings, bool resumed,
                       std::optional<Scales> resumed_scales)
    : problem_(problem), recorder_(recorder), settings_(settings), resumed_(resumed), resumed_scales_(resumed_scales) {}

Evaluation CoupledRun::begin(const std::vector<double>& initial, bool with_gradient) {
  recorder_.restartClock();
  if (initial.size() != problem_.controlCount()) throw ConfigError("initial controls have the wrong size");
  // Scales from the data: J0 and the displacement magnitude in the overlap.
  Evaluation first = problem_.evaluate(initial, with_gradient);
  Scales scales;
  scales.J0 = first.J > 0 ? first.J : 1.0;
  auto values = problem_.split(initial);
  scales.U = std::max({first.displacement_scale, rms(values[sdk::Role::kNonlocal]), rms(values[sdk::Role::kLocal])});
  if (!(scales.U > 0)) scales.U = 1.0;
  if (resumed_scales_) {
    scales.J0 = resumed_scales_->J0;
    scales.U = resumed_scales_->U;
    obm::log::info() << "keeping the scales of the resumed run (J0 = " << scales.J0 << ", U = " << scales.U << ")";
  }
  recorder_.setScales(scales);
  const double g_first = recorder_.scaledGradientNorm(first.gradient);
  if (!first.gradient.empty()) scales.g0 = resumed_scales_ && resumed_scales_->g0 > 0 ? resumed_scales_->g0 : g_first;
  recorder_.setScales(scales);
  lambda_ = problem_.regularizationWeights(settings_.regularization);
  recorder_.recordStart(first, g_first);
  // The start is the best point so far: a run stopped before its method
  // improved on it (L-BFGS's first trial points may all be worse) can still
  // be resumed, its spending counted.
  recorder_.checkpoint(initial);
  return first;
}

bool CoupledRun::useSubstitution() const {
  if (settings_.start == "zero" || resumed()) return false;
  if (settings_.start == "substitution" && !problem_.canSubstitute())
    throw ConfigError("coordinator.start = 'substitution', but a participant cannot evaluate its field at the "
                      "other's control sites (it announced no control sites or can_evaluate = false); use start = 'zero'");
  return problem_.canSubstitute();
}

double CoupledRun::tikhonovTerm(const std::vector<double>& controls) const {
  double term = 0;
  for (size_t k = 0; k < lambda_.size(); ++k) term += 0.5 * lambda_[k] * controls[k] * controls[k];
  return term;
}

bool CoupledRun::budgetAllows(long forward_solves) const {
  return problem_.forwardSolves() + forward_solves <= settings_.max_evaluations;
}

std::string CoupledRun::budgetReason() const {
  return "max_evaluations reached (" + std::to_string(settings_.max_evaluations) + " forward solves per side" +
         (resumed() ? ", those before the resume included" : "") + ")";
}

OptimizationResult CoupledRun::nothingToOptimize(const std::vector<double>& initial) const {
  OptimizationResult result;
  result.J0 = resumed_scales_ ? J0() : 0.0;
  result.controls = initial;
  result.stop_reason = "J = 0 at the start: nothing to optimize";
  return result;
}

OptimizationResult CoupledRun::result(std::vector<double> controls, double J, std::string stop_reason,
                                      bool converged) const {
  OptimizationResult result;
  result.controls = std::move(controls);
  result.J0 = J0();
  result.J = J;
  result.evaluations = recorder_.evaluations();
  result.stop_reason = std::move(stop_reason);
  result.budget_exhausted = !converged;
  result.wall_time = recorder_.seconds();
  return result;
}

std::pair<scene::Table*, std::string> MethodTable::where(const std::string& name) {
  auto flat = flat_names_.find(name);
  if (own_.has(name) || !coordinator_ || flat == flat_names_.end() || !coordinator_->has(flat->second))
    return {&own_, name};
  return {coordinator_, flat->second};
}

long long MethodTable::positiveInteger(const std::string& name, long long fallback) {
  auto [table, key] = where(name);
  return table->positiveInteger(key, fallback);
}

long long MethodTable::nonNegativeInteger(const std::string& name, long long fallback) {
  auto [table, key] = where(name);
  return table->nonNegativeInteger(key, fallback);
}

double MethodTable::positiveNumber(const std::string& name, double fallback) {
  auto [table, key] = where(name);
  return table->positiveNumber(key, fallback);
}

double MethodTable::nonNegativeNumber(const std::string& name, double fallback) {
  auto [table, key] = where(name);
  return table->nonNegativeNumber(key, fallback);
}

bool MethodTable::flag(const std::string& name, bool fallback) {
  auto [table, key] = where(name);
  return table->flag(key, fallback);
}

void MethodTable::fail(const std::string& name, const std::string& message) {
  auto [table, key] = where(name);
  table->fail(key, message);
}

MethodRegistry& MethodRegistry::global() {
  static MethodRegistry registry({subspaceMethod(), cglsMethod(), lbfgsMethod(), leastSquaresMethod()});
  return registry;
}

std::string resolveMethodName(const Settings& settings, const CouplingProblem& problem) {
  if (settings.method != "auto") return settings.method;
  return problem.gradientSource() == GradientSource::kNone && !problem.canSubstitute() ? "lbfgs" : "subspace";
}

OptimizationResult runMethod(const MethodRegistry& registry, CoupledRun& run, const std::vector<double>& initial) {
  const std::string name = resolveMethodName(run.settings(), run.problem());
  const MethodKind* kind = registry.find(name);
  auto options = run.settings().method_options.find(name);
  if (!kind || options == run.settings().method_options.end())
    throw ConfigError("coordinator.method = '" + name + "' is not a registered method");
  obm::log::info() << "method " << name << ": " << kind->summary;
  std::unique_ptr<Method> method = kind->make(*options->second);
  return method->run(run, initial);
}

}  // namespace obm::coordinator
