#include "obm/fe/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <algorithm>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/fe/parallel.hpp"
#include "obm/fe/problem.hpp"
#include "obm/log.hpp"
#include "obm/support/cholmod_condition.hpp"
#include "obm/timing.hpp"

namespace obm::fe {

LinearSolverRegistry& LinearSolverRegistry::global() {
  static LinearSolverRegistry registry({cholmodSolver(), cgAmgSolver(), mumpsSolver()});
  return registry;
}

LinearSolverChoice readLinearSolver(scene::Table& fe, const LinearSolverRegistry& registry) {
  const std::string name = fe.choice("solver", registry.names(), "cholmod");
  LinearSolverChoice choice;
  choice.kind = registry.find(name);
  for (const LinearSolverKind& other : registry.kinds()) {
    if (&other == choice.kind) continue;
    for (const std::string& key : other.keys) {
      if (fe.has(key) && std::find(choice.kind->keys.begin(), choice.kind->keys.end(), key) == choice.kind->keys.end())
        fe.fail(key, "applies to solver = \"" + other.name + "\" only, not \"" + name + "\"");
      fe.declare(key, "(with solver = \"" + other.name + "\")");
    }
  }
  choice.options = choice.kind->read(fe);
  return choice;
}

Eigen::MatrixXd SerialSystem::rightHandSides(const Eigen::MatrixXd& controls) const {
  Eigen::MatrixXd rhs = f_free.replicate(1, controls.cols());
  if (controls.rows()) rhs -= k_fc * controls;
  return rhs;
}

SerialSystem assembleSerial(const ElasticProblem& problem) {
  const Stopwatch assembly_time;
  const std::vector<char>& kind = problem.dofKinds();
  const std::vector<int>& block = problem.blockIndex();
  const size_t per_element = nodesPerElement(problem.mesh().type);
  std::vector<Eigen::Triplet<double>> t_ff, t_fd, t_fc;
  t_ff.reserve(problem.mesh().elementCount() * 9 * per_element * per_element / 2 + 16);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(3 * static_cast<Eigen::Index>(problem.mesh().nodeCount()));
  auto addLoad = [&f](const int* dofs, int n, const double* load) {
    for (int i = 0; i < n; ++i) f(dofs[i]) += load[i];
  };
  problem.forEachElementSystem(
      [](size_t) { return true; },
      [&](const int* dofs, int n, const double* Ke, const double* load) {
        if (load) addLoad(dofs, n, load);
        for (int i = 0; i < n; ++i) {
          const int gi = dofs[i];
          if (kind[gi] != ElasticProblem::kFree) continue;
          const int fi = block[gi];
          for (int j = 0; j < n; ++j) {
            const int gj = dofs[j], bj = block[gj];
            const double k = Ke[i + j * n];
            if (kind[gj] == ElasticProblem::kFree) {
              if (bj >= fi) t_ff.emplace_back(bj, fi, k);  // lower triangle for CHOLMOD
            } else if (kind[gj] == ElasticProblem::kData) {
              t_fd.emplace_back(fi, bj, k);
            } else {
              t_fc.emplace_back(fi, bj, k);
            }
          }
        }
      },
      addLoad);
  const std::vector<int>& free_dofs = problem.freeDofs();
  const int nf = static_cast<int>(free_dofs.size());
  SerialSystem system;
  system.k_ff_lower.resize(nf, nf);
  system.k_ff_lower.setFromTriplets(t_ff.begin(), t_ff.end());
  SparseMatrix k_fd(nf, static_cast<int>(problem.dataDofs().size()));
  k_fd.setFromTriplets(t_fd.begin(), t_fd.end());
  system.k_fc.resize(nf, static_cast<int>(problem.controlCount()));
  system.k_fc.setFromTriplets(t_fc.begin(), t_fc.end());
  system.f_free.resize(nf);
  for (int j = 0; j < nf; ++j) system.f_free(j) = f(free_dofs[j]);
  if (k_fd.cols()) system.f_free -= k_fd * problem.dataValues();
  std::ostringstream out;
  out << "assembled K_FF (" << nf << " x " << nf << ", " << system.k_ff_lower.nonZeros()
      << " stored lower entries) in " << assembly_time.seconds() << " s";
  obm::log::info() << out.str();
  return system;
}

namespace {

struct CholmodOptions : LinearSolverOptions {
  bool supernodal = true;                 // [fe] factorization
  bool condition_estimate_wanted = false;  // [fe] condition_estimate
};

// Serial sparse Cholesky of K_FF, factorized once and reused by every solve
// and adjoint; on several MPI ranks each rank solves the whole problem.
class CholmodSystem : public LinearSystem {
 public:
  CholmodSystem(const ElasticProblem& problem, const CholmodOptions& options) : problem_(problem), options_(options) {}

  void assemble() override { system_ = assembleSerial(problem_); }

  void setUp() override {
    const Stopwatch factorization_time;
    factor_ = std::make_unique<Eigen::CholmodDecomposition<SparseMatrix, Eigen::Lower>>();
    factor_->setMode(options_.supernodal ? Eigen::CholmodSupernodalLLt : Eigen::CholmodSimplicialLLt);
    factor_->compute(system_.k_ff_lower);
    if (factor_->info() != Eigen::Success)
      throw NumericalError("CHOLMOD could not factorize K_FF: the stiffness matrix is not positive "
                           "definite (rigid motion not removed, or inverted elements)");
    const double factorization_seconds = factorization_time.seconds();
    rcond_estimate_ = cholmodRcondEstimate(*factor_);
    std::ostringstream out;
    out << "CHOLMOD " << (options_.supernodal ? "supernodal" : "simplicial") << " Cholesky factorization in "
        << factorization_seconds << " s; condition estimates: CHOLMOD rcond " << rcond_estimate_;
    if (options_.condition_estimate_wanted) {
      const Stopwatch estimate_time;
      condition_estimate_ = obm::conditionEstimate(system_.k_ff_lower, *factor_);
      out << ", kappa(K_FF) >= " << condition_estimate_ << " (power iteration, " << estimate_time.seconds() << " s)";
    }
    obm::log::info() << out.str();
  }

  bool isSetUp() const override { return factor_ != nullptr; }

  Eigen::MatrixXd solveFree(const Eigen::MatrixXd& controls) const override {
    return factor_->solve(system_.rightHandSides(controls));
  }

  Eigen::VectorXd controlAdjoint(const Eigen::VectorXd& w_free) const override {
    if (system_.k_fc.cols() == 0) return Eigen::VectorXd();
    return system_.k_fc.transpose() * factor_->solve(w_free);
  }

  SolverDiagnostics diagnostics() const override {
    SolverDiagnostics d = {{"rcond_estimate", rcond_estimate_}};
    if (condition_estimate_ > 0) d.emplace_back("condition_estimate", condition_estimate_);
    return d;
  }

 private:
  const ElasticProblem& problem_;
  CholmodOptions options_;
  SerialSystem system_;
  std::unique_ptr<Eigen::CholmodDecomposition<SparseMatrix, Eigen::Lower>> factor_;
  double rcond_estimate_ = 0;      // CHOLMOD's, after setUp()
  double condition_estimate_ = 0;  // power-iteration estimate of κ(K_FF); 0 unless asked
};

}  // namespace

LinearSolverKind cholmodSolver() {
  LinearSolverKind kind;
  kind.name = "cholmod";
  kind.summary = "serial sparse Cholesky (CHOLMOD), factorized once";
  kind.keys = {"factorization", "condition_estimate"};
  kind.read = [](scene::Table& fe) {
    auto options = std::make_shared<CholmodOptions>();
    options->supernodal = fe.choice("factorization", {"supernodal", "simplicial"}, "supernodal") == "supernodal";
    // The power-iteration estimate of κ(K_FF) costs 20 solves and 20 products
    // (as many solves as a short coupled run): a diagnostic asked for, not paid
    // by every run. CHOLMOD's rcond, from the factor's diagonal, is always given.
    options->condition_estimate_wanted = fe.flag("condition_estimate", false);
    if (parallel::launchedRanks() > 1 && parallel::rank() == 0)
      obm::log::warning() << fe.location("solver") + ": \"cholmod\" is serial: each of the " +
                                 std::to_string(parallel::launchedRanks()) +
                                 " MPI ranks solves the whole problem; \"cg_amg\" or \"mumps\" distribute it";
    return std::shared_ptr<const LinearSolverOptions>(options);
  };
  kind.make = [](const ElasticProblem& problem, const LinearSolverOptions& options) -> std::unique_ptr<LinearSystem> {
    return std::make_unique<CholmodSystem>(problem, optionsOf<CholmodOptions>(options, "cholmod"));
  };
  return kind;
}

}  // namespace obm::fe
