// fe_solver's linear-solver paths as strategies (obm/fe/linear_solver.hpp),
// seen from outside fe_solver: a path written in this file only (a dense
// Cholesky of K_FF with its own key, `dense_max_dofs`), registered next to
// the shipped ones, chosen by [fe] solver, and run through ElasticProblem's
// solve and adjoint against the default CHOLMOD path.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "fe_test_util.hpp"
#include "obm/errors.hpp"
#include "obm/fe/linear_solver.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {

struct DenseOptions : LinearSolverOptions {
  long max_dofs = 5000;  // a dense K_FF beyond this is refused (memory)
};

class DenseCholesky : public LinearSystem {
 public:
  DenseCholesky(const ElasticProblem& problem, const DenseOptions& options) : problem_(problem), options_(options) {}
  void assemble() override {
    system_ = assembleSerial(problem_);
    if (system_.k_ff_lower.rows() > options_.max_dofs)
      throw obm::ConfigError("dense_max_dofs: K_FF has " + std::to_string(system_.k_ff_lower.rows()) + " free dofs");
  }
  void setUp() override {
    const Eigen::MatrixXd lower(system_.k_ff_lower);
    factor_.compute(lower.selfadjointView<Eigen::Lower>());
    if (factor_.info() != Eigen::Success) throw obm::NumericalError("dense Cholesky failed");
    set_up_ = true;
  }
  bool isSetUp() const override { return set_up_; }
  Eigen::MatrixXd solveFree(const Eigen::MatrixXd& controls) const override {
    return factor_.solve(system_.rightHandSides(controls));
  }
  Eigen::VectorXd controlAdjoint(const Eigen::VectorXd& w_free) const override {
    return system_.k_fc.transpose() * factor_.solve(w_free);
  }
  obm::fe::SolverDiagnostics diagnostics() const override { return {{"dense_dofs", double(system_.f_free.size())}}; }

 private:
  const ElasticProblem& problem_;
  DenseOptions options_;
  SerialSystem system_;
  Eigen::LLT<Eigen::MatrixXd> factor_;
  bool set_up_ = false;
};

LinearSolverRegistry registryWithDense() {
  LinearSolverRegistry registry = LinearSolverRegistry::global();
  LinearSolverKind kind;
  kind.name = "dense_cholesky";
  kind.summary = "dense Cholesky of K_FF (a test's own path)";
  kind.keys = {"dense_max_dofs"};
  kind.read = [](obm::scene::Table& fe) {
    auto options = std::make_shared<DenseOptions>();
    options->max_dofs = fe.positiveInteger("dense_max_dofs", options->max_dofs);
    return std::shared_ptr<const LinearSolverOptions>(options);
  };
  kind.make = [](const ElasticProblem& problem, const LinearSolverOptions& options) -> std::unique_ptr<LinearSystem> {
    return std::make_unique<DenseCholesky>(problem, optionsOf<DenseOptions>(options, "dense_cholesky"));
  };
  registry.add(kind);
  return registry;
}

// A bar with Dirichlet data, tractions, body force and controls: every term
// of K_FF u_F = f_F − K_FD g − K_FC ν.
std::string barScene(const std::string& solver_lines) {
  return R"(
[material]
bulk_modulus = 140e3
poisson_ratio = 0.3
[fe]
)" + solver_lines + R"(
body_force = ["0", "-10*y", "5"]
[fe.mesh]
element = "hex"
size = 1.0
[[fe.mesh.box]]
min = [-6.0, -1.0, -1.0]
max = [-2.0, 1.0, 1.0]
[[fe.dirichlet]]
where = { x = -6.0 }
value = ["0", "0", "0"]
[[fe.traction]]
where = { y = 1.0 }
value = ["0", "1.5", "x"]
[fe.control]
where = { x = -2.0 }
)";
}

std::unique_ptr<ElasticProblem> solved(const std::string& text, const LinearSolverRegistry& registry) {
  obm::scene::Scene scene = sceneFrom(text);
  auto problem = std::make_unique<ElasticProblem>(scene, ".", false, FeRole::kLocal, registry);
  problem->assemble();
  problem->factorize();
  return problem;
}

TEST(FeLinearSolvers, APathDefinedInATestIsRegisteredChosenAndRun) {
  const LinearSolverRegistry registry = registryWithDense();
  EXPECT_EQ(LinearSolverRegistry::global().find("dense_cholesky"), nullptr) << "the global registry is untouched";
  auto dense = solved(barScene("solver = \"dense_cholesky\"\ndense_max_dofs = 4000"), registry);
  auto cholmod = solved(barScene(""), registry);
  EXPECT_EQ(dense->linearSolverName(), "dense_cholesky");
  EXPECT_EQ(cholmod->linearSolverName(), "cholmod");
  ASSERT_EQ(dense->solverDiagnostics().size(), 1u);
  EXPECT_EQ(dense->solverDiagnostics()[0].first, "dense_dofs");

  std::mt19937 random(3);
  std::normal_distribution<double> normal;
  Eigen::VectorXd controls(static_cast<Eigen::Index>(dense->controlCount()));
  for (auto& c : controls) c = 1e-3 * normal(random);
  const Eigen::VectorXd u_dense = dense->solve(controls), u_cholmod = cholmod->solve(controls);
  EXPECT_GT(u_cholmod.norm(), 0);
  EXPECT_LT((u_dense - u_cholmod).norm(), 1e-10 * u_cholmod.norm());

  Eigen::VectorXd w(u_dense.size());
  for (auto& x : w) x = normal(random);
  const Eigen::VectorXd g_dense = dense->adjoint(w), g_cholmod = cholmod->adjoint(w);
  ASSERT_EQ(g_dense.size(), controls.size());
  EXPECT_LT((g_dense - g_cholmod).norm(), 1e-10 * g_cholmod.norm());
}

TEST(FeLinearSolvers, EachPathsKeysAreItsOwn) {
  const LinearSolverRegistry registry = registryWithDense();
  auto refusal = [&](const std::string& lines) -> std::string {
    try {
      obm::scene::Scene scene = sceneFrom(barScene(lines));
      ElasticProblem problem(scene, ".", true, FeRole::kLocal, registry);
    } catch (const obm::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(refusal("dense_max_dofs = 10").find("fe.dense_max_dofs: applies to solver = \"dense_cholesky\" only, not "
                                                "\"cholmod\""),
            std::string::npos)
      << refusal("dense_max_dofs = 10");
  EXPECT_NE(refusal("solver = \"dense_cholesky\"\nfactorization = \"simplicial\"")
                .find("fe.factorization: applies to solver = \"cholmod\" only, not \"dense_cholesky\""),
            std::string::npos);
  EXPECT_NE(refusal("solver = \"dense_cholesky\"\ndense_max_dofs = -1").find("dense_max_dofs"), std::string::npos);
  // The shipped registry does not know the test's path.
  obm::scene::Scene scene = sceneFrom(barScene("solver = \"dense_cholesky\""));
  EXPECT_THROW(ElasticProblem(scene, ".", true), obm::ConfigError);
}

}  // namespace
