// The coordinator's methods as objects (coordinator/src/method.hpp), seen
// from outside the coordinator: a method written in this file only
// (steepest descent with an exact line search), registered next to the
// built-in ones, given its own table [coordinator.steepest_descent], and run
// on two affine participants (tests/participants/affine_model.hpp) over an
// in-memory bus. The built-in methods run on the same problem and must stop
// by the shared stopping rule at the known optimum.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "affine_model.hpp"
#include "in_memory_participant.hpp"
#include "coupling_problem.hpp"
#include "method.hpp"
#include "obm/coordinator_link.hpp"
#include "obm/errors.hpp"
#include "obm/participant.hpp"
#include "obm/scene.hpp"
#include "memory_transport.hpp"
#include "recorder.hpp"
#include "settings.hpp"

using namespace obm;
using namespace obm::coordinator;
using obm::sdk::Role;

namespace {

// ---- the method under test: defined here, nowhere in the product --------

struct SteepestDescentOptions : MethodOptions {
  double trial_step = 0.5;  // of the scaled controls, along −g / |g|, to measure the curvature
};

// x_{k+1} = x_k − t g with t the exact minimizer along −g of the quadratic
// J, found from one trial evaluation: J(x − s ĝ) = J − s |g| + ½ s² c.
class SteepestDescent : public Method {
 public:
  explicit SteepestDescent(const SteepestDescentOptions& options) : options_(options) {}

  OptimizationResult run(CoupledRun& run, const std::vector<double>& initial) override {
    CouplingProblem& problem = run.problem();
    Evaluation at = run.begin(initial, true);
    if (at.J == 0) return run.nothingToOptimize(initial);
    std::vector<double> x = initial;
    while (run.budgetAllows(2)) {
      const double g_norm = norm(at.gradient);
      if (g_norm == 0) return run.result(x, at.J, "zero gradient", true);
      const double s = options_.trial_step * run.U();
      std::vector<double> trial = x;
      for (size_t k = 0; k < x.size(); ++k) trial[k] -= s * at.gradient[k] / g_norm;
      const double J_trial = problem.forwardOnly(trial).J;  // a line-search point: not an iterate
      const double curvature = 2 * (J_trial - at.J + s * g_norm) / (s * s);
      if (!(curvature > 0)) return run.result(x, at.J, "no curvature along the gradient", false);
      const double step = g_norm / curvature;
      for (size_t k = 0; k < x.size(); ++k) x[k] -= step * at.gradient[k] / g_norm;
      at = problem.evaluate(x, true);
      const bool settled = run.recorder().changeRule().settled(at, run.J0());  // before the row: it shows the change
      run.recorder().record(at, run.recorder().scaledGradientNorm(at.gradient));
      run.recorder().checkpoint(x);
      if (settled) return run.result(x, at.J, run.recorder().changeRule().reason(), true);
    }
    return run.result(x, at.J, run.budgetReason(), false);
  }

 private:
  SteepestDescentOptions options_;
};

MethodKind steepestDescentMethod() {
  MethodKind kind;
  kind.name = "steepest_descent";
  kind.summary = "steepest descent with an exact line search (a test's own method)";
  kind.keys = {"trial_step"};
  kind.read = [](MethodTable& table) {
    auto options = std::make_shared<SteepestDescentOptions>();
    options->trial_step = table.positiveNumber("trial_step", options->trial_step);
    return std::shared_ptr<const MethodOptions>(options);
  };
  kind.make = [](const MethodOptions& options) -> std::unique_ptr<Method> {
    return std::make_unique<SteepestDescent>(optionsOf<SteepestDescentOptions>(options, "steepest_descent"));
  };
  return kind;
}

MethodRegistry registryWithTestMethod() {
  MethodRegistry registry = MethodRegistry::global();
  registry.add(steepestDescentMethod());
  return registry;
}

// ---- two affine participants on an in-memory bus --------------------------

constexpr const char* kRunId = "methods";
// Large enough that no method reaches the gradient tolerance before the
// stopping rule's window (5 accepted iterates) has filled.
constexpr int kOverlapPoints = 40, kNonlocalControls = 40, kLocalControls = 36;

protocol::TransportOptions fastOptions() { return obm::testing::fastTransportOptions(kRunId); }

class AffineSide : public sdk::Participant {
 public:
  AffineSide(Role role, const obm::testing::AffineModel& model) : role_(role), model_(model) {}
  sdk::Description describe() override {
    sdk::Description d;
    d.role = role_;
    d.name = "affine";
    d.version = "1";
    d.control_count = size_t(matrix().cols());
    d.has_adjoint = true;
    if (role_ == Role::kNonlocal) {
      d.cloud.coordinates.assign(model_.coordinates.data(), model_.coordinates.data() + model_.coordinates.size());
      d.cloud.weights.assign(model_.weights.data(), model_.weights.data() + model_.weights.size());
    }
    return d;
  }
  sdk::ForwardResult forward(const std::vector<double>& controls) override {
    Eigen::VectorXd d = matrix() * Eigen::Map<const Eigen::VectorXd>(controls.data(), long(controls.size())) +
                        (role_ == Role::kNonlocal ? model_.c_nonlocal : model_.c_local);
    sdk::ForwardResult result;
    result.overlap_values.assign(d.data(), d.data() + d.size());
    return result;
  }
  std::vector<double> adjoint(const std::vector<double>& seed) override {
    Eigen::VectorXd g = matrix().transpose() * Eigen::Map<const Eigen::VectorXd>(seed.data(), long(seed.size()));
    return {g.data(), g.data() + g.size()};
  }
  void finalize(const std::vector<double>&) override {}

 private:
  const Eigen::MatrixXd& matrix() const { return role_ == Role::kNonlocal ? model_.A_nonlocal : model_.A_local; }
  Role role_;
  const obm::testing::AffineModel& model_;
};

using ParticipantThread = obm::testing::InMemoryParticipant<AffineSide>;

std::string sceneText(const std::string& method, const std::string& method_table = "") {
  return "[scene]\nname = \"methods\"\n[participant]\n[coordinator]\nmethod = \"" + method +
         "\"\nchange_tolerance = 1e-5\nmax_evaluations = 400\n" + method_table;
}

struct CoupledOutcome {
  OptimizationResult result;
  std::vector<double> field_changes;  // history.csv's field_change column, row by row
  long forward_solves = 0;
};

std::vector<double> fieldChanges(const std::filesystem::path& history) {
  std::ifstream in(history);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> columns;
  std::stringstream header(line);
  for (std::string column; std::getline(header, column, ',');) columns.push_back(column);
  const auto at = std::find(columns.begin(), columns.end(), "field_change");
  if (at == columns.end()) return {};
  const size_t index = size_t(at - columns.begin());
  std::vector<double> values;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell;
    for (size_t k = 0; k <= index && std::getline(row, cell, ','); ++k) {
    }
    values.push_back(std::stod(cell));
  }
  return values;
}

// A coupled run of the scene's method, the settings read with `registry`.
CoupledOutcome runCoupled(const std::string& scene_text, const MethodRegistry& registry,
                          const obm::testing::AffineModel& model) {
  scene::Scene scene = scene::Scene::parse(scene_text);
  Settings settings = Settings::read(scene, registry);
  const auto run_dir = std::filesystem::path(::testing::TempDir()) /
                       ("methods_" + settings.method + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(run_dir);
  std::filesystem::create_directories(run_dir);

  auto bus = protocol::MemoryBus::create();
  ParticipantThread nonlocal(bus, kRunId, "affine", 11, Role::kNonlocal, model);
  ParticipantThread local(bus, kRunId, "affine", 12, Role::kLocal, model);
  protocol::CoordinatorLink link(fastOptions(), bus->factory());
  const std::vector<Role> roles = {Role::kNonlocal, Role::kLocal};
  auto peers = link.awaitParticipants(roles);
  link.setup(roles, peers.at(Role::kNonlocal).cloud);
  CouplingProblem problem(link, peers.at(Role::kNonlocal), peers.at(Role::kLocal), GradientSource::kAdjoint);
  Recorder recorder(problem, settings, run_dir);
  CoupledRun run(problem, recorder, settings);
  CoupledOutcome outcome;
  outcome.result = runMethod(registry, run, std::vector<double>(problem.controlCount(), 0.0));
  outcome.forward_solves = problem.forwardSolves();
  link.finalize(problem.split(outcome.result.controls));
  link.announceDone();
  EXPECT_EQ(nonlocal.finish(), 0);
  EXPECT_EQ(local.finish(), 0);
  outcome.field_changes = fieldChanges(run_dir / "history.csv");
  return outcome;
}

// J at the controls [ν_n; ν_l], as the coordinator forms it.
double objective(const Eigen::VectorXd& x, const obm::testing::AffineModel& model) {
  const long n = model.A_nonlocal.cols();
  const Eigen::VectorXd r = model.A_nonlocal * x.head(n) + model.c_nonlocal -
                            model.A_local * x.tail(x.size() - n) - model.c_local;
  double J = 0;
  for (long k = 0; k < r.size(); ++k) J += 0.5 * model.weights(k / 3) * r(k) * r(k);
  return J;
}

const obm::testing::AffineModel& model() {
  static const obm::testing::AffineModel instance(7, kOverlapPoints, kNonlocalControls, kLocalControls);
  return instance;
}

// Steepest descent is slow on the larger one (its rate is set by κ²).
const obm::testing::AffineModel& smallModel() {
  static const obm::testing::AffineModel instance(7, 12, 6, 5);
  return instance;
}

TEST(CoordinatorMethods, AMethodDefinedInATestIsRegisteredReadAndRun) {
  const MethodRegistry registry = registryWithTestMethod();
  ASSERT_NE(registry.find("steepest_descent"), nullptr);
  EXPECT_EQ(MethodRegistry::global().find("steepest_descent"), nullptr) << "the global registry is untouched";

  CoupledOutcome outcome =
      runCoupled(sceneText("steepest_descent", "[coordinator.steepest_descent]\ntrial_step = 0.25\n"), registry,
                 smallModel());
  EXPECT_FALSE(outcome.result.budget_exhausted) << outcome.result.stop_reason;
  EXPECT_NE(outcome.result.stop_reason.find("settled"), std::string::npos) << outcome.result.stop_reason;
  const Eigen::Map<const Eigen::VectorXd> x(outcome.result.controls.data(), long(outcome.result.controls.size()));
  EXPECT_NEAR(objective(x, smallModel()), outcome.result.J, 1e-12 * outcome.result.J0) << "J as the method reports it";
  EXPECT_LT(outcome.result.J, objective(smallModel().optimum(), smallModel()) * (1 + 1e-4));
}

TEST(CoordinatorMethods, TheTestMethodsKeyIsItsOwn) {
  const MethodRegistry registry = registryWithTestMethod();
  // Its key in another method's table: refused, naming the method it belongs to.
  scene::Scene foreign = scene::Scene::parse(sceneText("lbfgs", "[coordinator.lbfgs]\ntrial_step = 1.0\n"));
  try {
    Settings::read(foreign, registry);
    FAIL() << "trial_step under [coordinator.lbfgs] was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("is a key of method \"steepest_descent\""), std::string::npos) << e.what();
  }
  // A bad value: refused by the method's own reader, naming the key.
  scene::Scene negative =
      scene::Scene::parse(sceneText("steepest_descent", "[coordinator.steepest_descent]\ntrial_step = -1\n"));
  try {
    Settings::read(negative, registry);
    FAIL() << "a negative trial_step was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("trial_step"), std::string::npos) << e.what();
  }
  // Without the test's registration the method does not exist.
  scene::Scene unknown = scene::Scene::parse(sceneText("steepest_descent"));
  EXPECT_THROW(Settings::read(unknown), ConfigError);
}

// Every built-in method stops by the field-change rule on the same problem,
// with the change it reads moving over its iterates.
class BuiltInMethod : public ::testing::TestWithParam<std::string> {};

TEST_P(BuiltInMethod, SettlesByTheSharedRuleAtTheOptimum) {
  CoupledOutcome outcome = runCoupled(sceneText(GetParam()), MethodRegistry::global(), model());
  EXPECT_FALSE(outcome.result.budget_exhausted) << outcome.result.stop_reason;
  EXPECT_NE(outcome.result.stop_reason.find("settled"), std::string::npos) << outcome.result.stop_reason;
  EXPECT_LT(outcome.forward_solves, 400);
  const double J_star = objective(model().optimum(), model());
  EXPECT_LT(outcome.result.J, J_star * (1 + 1e-4)) << "J* = " << J_star;
  ASSERT_GE(outcome.field_changes.size(), 7u);
  // The change the rule reads moves: from 1 (window not yet filled) down to
  // below the tolerance, and it is not the same value row after row.
  EXPECT_LT(outcome.field_changes.back(), 1e-5);
  const size_t rows = outcome.field_changes.size();
  EXPECT_NE(outcome.field_changes[rows - 1], outcome.field_changes[rows - 2]);
}

INSTANTIATE_TEST_SUITE_P(CoordinatorMethods, BuiltInMethod, ::testing::Values("subspace", "cgls", "lbfgs"));

}  // namespace

namespace {

// NLopt's L-BFGS stops on an absolute gradient test, which the method moves
// to the scene's gradient_tolerance by scaling; an unreachable tolerance
// must not spoil its steps (scaling f alone once made the first step 1e10
// times too long, and the run ended at the start).
TEST(CoordinatorMethods, LbfgsMovesUnderAnUnreachableGradientTolerance) {
  const std::string tiny = "[scene]\nname = \"methods\"\n[participant]\n[coordinator]\nmethod = \"lbfgs\"\n"
                           "change_tolerance = 1e-5\ngradient_tolerance = 1e-30\nmax_evaluations = 400\n";
  CoupledOutcome outcome = runCoupled(tiny, MethodRegistry::global(), model());
  EXPECT_NE(outcome.result.stop_reason.find("settled"), std::string::npos) << outcome.result.stop_reason;
  EXPECT_LT(outcome.result.J, objective(model().optimum(), model()) * (1 + 1e-4));
}

}  // namespace
