#pragma once
// The coordinator's methods as objects: each method is one class (a
// `Method`) with its own options (`[coordinator.<name>]`, read by its own
// reader), registered by name in a `MethodRegistry`. The driver (main.cpp)
// looks the scene's `method` up and runs it; it never branches on which one
// it has. docs/design.md, "Extending the product", says how to add one.
//
// What every method shares lives outside the methods: the coupled problem
// (coupling_problem.hpp: J, its gradient, the solves), the recorder
// (recorder.hpp: history, checkpoint, the stopping rule) and `CoupledRun`
// below (the start, the scales, the Tikhonov term, the budget, the result).
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "coupling_problem.hpp"
#include "obm/registry.hpp"
#include "obm/scene.hpp"
#include "recorder.hpp"
#include "settings.hpp"

namespace obm::coordinator {

struct OptimizationResult {
  std::vector<double> controls;  // physical units
  double J0 = 0, J = 0;
  long evaluations = 0;
  std::string stop_reason;
  double wall_time = 0;
  bool budget_exhausted = false;  // stopped on max_evaluations, not on a stopping rule
};

// One coupled solve in progress: what a method reads and updates besides its
// own state.
class CoupledRun {
 public:
  // `resumed`: the run continues a checkpoint, whose scales (when it has
  // them) are kept.
  CoupledRun(CouplingProblem& problem, Recorder& recorder, const Settings& settings, bool resumed = false,
             std::optional<Scales> resumed_scales = std::nullopt);

  CouplingProblem& problem() { return problem_; }
  Recorder& recorder() { return recorder_; }
  const Settings& settings() const { return settings_; }
  bool resumed() const { return resumed_; }
  double J0() const { return recorder_.scales().J0; }
  double U() const { return recorder_.scales().U; }
  double g0() const { return recorder_.scales().g0; }

  // The start every method shares: the first evaluation at `initial`, the
  // scales from it (or those of the resumed run), row 0 of the history.
  Evaluation begin(const std::vector<double>& initial, bool with_gradient);
  // Whether the methods start from the substitution sweeps (coordinator.start).
  bool useSubstitution() const;
  // λ_k of the Tikhonov term ½ Σ λ_k ν_k² (coordinator.regularization), from begin().
  const std::vector<double>& tikhonovWeights() const { return lambda_; }
  double tikhonovTerm(const std::vector<double>& controls) const;
  // Whether `forward_solves` more forward solves per side stay within max_evaluations.
  bool budgetAllows(long forward_solves) const;
  std::string budgetReason() const;  // the stop reason when it does not

  OptimizationResult nothingToOptimize(const std::vector<double>& initial) const;
  // The result of a method that ended at `controls` with J there.
  OptimizationResult result(std::vector<double> controls, double J, std::string stop_reason,
                            bool converged) const;

 private:
  CouplingProblem& problem_;
  Recorder& recorder_;
  const Settings& settings_;
  bool resumed_;
  std::optional<Scales> resumed_scales_;
  std::vector<double> lambda_;
};

// A method's own settings; each method derives its options from this.
class MethodOptions {
 public:
  virtual ~MethodOptions() = default;
};

class Method {
 public:
  virtual ~Method() = default;
  virtual OptimizationResult run(CoupledRun& run, const std::vector<double>& initial) = 0;
};

// Where a method's reader finds its keys: `[coordinator.<name>]`, or
// (deprecated) `[coordinator]` under the key's flat name. Each getter takes
// the key's name in the method's table and the default.
class MethodTable {
 public:
  MethodTable(scene::Table& own, scene::Table* coordinator, const std::map<std::string, std::string>& flat_names)
      : own_(own), coordinator_(coordinator), flat_names_(flat_names) {}
  long long positiveInteger(const std::string& name, long long fallback);
  long long nonNegativeInteger(const std::string& name, long long fallback);
  double positiveNumber(const std::string& name, double fallback);
  double nonNegativeNumber(const std::string& name, double fallback);
  bool flag(const std::string& name, bool fallback);
  [[noreturn]] void fail(const std::string& name, const std::string& message);

 private:
  // The table that holds `name` and its key there: the method's own, unless
  // only the deprecated flat key is given.
  std::pair<scene::Table*, std::string> where(const std::string& name);

  scene::Table& own_;
  scene::Table* coordinator_;
  const std::map<std::string, std::string>& flat_names_;
};

struct MethodKind {
  std::string name;
  std::string summary;  // one line, for messages and the docs
  // Its keys under [coordinator.<name>], and for each that had one before
  // the method tables, its deprecated name in [coordinator].
  std::vector<std::string> keys;
  std::map<std::string, std::string> flat_names;  // key -> flat name
  // Reads and checks the options (defaults for keys that are absent).
  std::function<std::shared_ptr<const MethodOptions>(MethodTable&)> read;
  std::function<std::unique_ptr<Method>(const MethodOptions&)> make;
};

class MethodRegistry : public Registry<MethodKind> {
 public:
  explicit MethodRegistry(std::vector<MethodKind> kinds = {})
      : Registry("coordinator method", {"auto"}, std::move(kinds)) {}
  // The methods the coordinator ships, registered on first use.
  static MethodRegistry& global();
};

// The built-in methods, one registration function each (subspace.cpp,
// cgls.cpp, lbfgs.cpp, least_squares.cpp).
MethodKind subspaceMethod();
MethodKind cglsMethod();
MethodKind lbfgsMethod();
MethodKind leastSquaresMethod();

// The method a scene's `method` names, "auto" resolved: subspace, or lbfgs
// (derivative-free) when there are neither gradients nor fields to substitute.
std::string resolveMethodName(const Settings& settings, const CouplingProblem& problem);

// Runs the scene's method (resolved as above) from `initial`. The settings
// must have been read with the same registry (Settings::read).
OptimizationResult runMethod(const MethodRegistry& registry, CoupledRun& run, const std::vector<double>& initial);

// Its options, as read from the scene (Settings::method_options), cast back.
template <class Options>
const Options& optionsOf(const MethodOptions& options, std::string_view method) {
  const auto* typed = dynamic_cast<const Options*>(&options);
  if (!typed) throw std::logic_error("method '" + std::string(method) + "' was handed another method's options");
  return *typed;
}

// A method that starts from its options (every built-in one).
template <class Options>
class MethodWithOptions : public Method {
 public:
  explicit MethodWithOptions(const Options& options) : options_(options) {}

 protected:
  Options options_;
};

// MethodKind::make of a method M built from its Options.
template <class M, class Options>
std::function<std::unique_ptr<Method>(const MethodOptions&)> makerOf(std::string name) {
  return [name = std::move(name)](const MethodOptions& options) -> std::unique_ptr<Method> {
    return std::make_unique<M>(optionsOf<Options>(options, name));
  };
}

// The registration of a built-in method M: `read_into` reads the method's
// table into options that start from Options' defaults.
template <class M, class Options>
MethodKind builtInMethod(std::string name, std::string summary, std::vector<std::string> keys,
                         std::map<std::string, std::string> flat_names,
                         std::function<void(MethodTable&, Options&)> read_into) {
  MethodKind kind;
  kind.name = name;
  kind.summary = std::move(summary);
  kind.keys = std::move(keys);
  kind.flat_names = std::move(flat_names);
  kind.read = [read_into = std::move(read_into)](MethodTable& source) {
    auto options = std::make_shared<Options>();
    read_into(source, *options);
    return std::shared_ptr<const MethodOptions>(options);
  };
  kind.make = makerOf<M, Options>(std::move(name));
  return kind;
}

}  // namespace obm::coordinator
