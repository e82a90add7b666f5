#pragma once
// How K_FF u_F = f_F − K_FD g − K_FC ν is solved: one class per path
// (`LinearSystem`), its options read and checked by its own reader, chosen by
// the scene's `[fe] solver` from a registry of named kinds. ElasticProblem
// (problem.hpp) owns one and never asks which it has. docs/design.md,
// "Extending the product", says how to add a path.
//
// Shipped: "cholmod" (serial sparse Cholesky, the default; linear_solver.cpp),
// "cg_amg" and "mumps" (PETSc, distributed over the MPI ranks;
// distributed_problem.cpp).
#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "obm/registry.hpp"
#include "obm/scene.hpp"

namespace obm::fe {

class ElasticProblem;
using SparseMatrix = Eigen::SparseMatrix<double>;
using SolverDiagnostics = std::vector<std::pair<std::string, double>>;

// One path's solve of K_FF. Every call may be collective (a distributed path
// calls it on every rank with the same arguments).
class LinearSystem {
 public:
  virtual ~LinearSystem() = default;
  // K_FF, K_FC and f_F − K_FD g (this rank's share for a distributed path).
  virtual void assemble() = 0;
  // The factorization or preconditioner, once for every later solve.
  virtual void setUp() = 0;
  virtual bool isSetUp() const = 0;
  // u_F in the problem's free-dof order, for each column of `controls`.
  virtual Eigen::MatrixXd solveFree(const Eigen::MatrixXd& controls) const = 0;
  // K_CF K_FF⁻¹ w_F (one entry per control dof).
  virtual Eigen::VectorXd controlAdjoint(const Eigen::VectorXd& w_free) const = 0;
  // Whether the matrices are spread over the MPI ranks (then each rank
  // assembles, and evaluates in, its own elements).
  virtual bool distributed() const { return false; }
  virtual bool ownsElement(size_t /*element*/) const { return true; }
  // What a forward reports about the solve (cg_iterations, rcond_estimate, ...).
  virtual SolverDiagnostics diagnostics() const { return {}; }
};

// A path's own settings; each path derives its options from this.
class LinearSolverOptions {
 public:
  virtual ~LinearSolverOptions() = default;
};

struct LinearSolverKind {
  std::string name;
  std::string summary;  // one line, for messages and the docs
  // Its keys in [fe] (besides `solver`): given with another path, they are
  // refused naming this one.
  std::vector<std::string> keys;
  // Reads and checks its keys of [fe] (defaults for those absent); refuses a
  // scene it cannot run (for instance a build without PETSc).
  std::function<std::shared_ptr<const LinearSolverOptions>(scene::Table& fe)> read;
  std::function<std::unique_ptr<LinearSystem>(const ElasticProblem&, const LinearSolverOptions&)> make;
};

class LinearSolverRegistry : public Registry<LinearSolverKind> {
 public:
  explicit LinearSolverRegistry(std::vector<LinearSolverKind> kinds = {}) : Registry("FE solver", {}, std::move(kinds)) {}
  // The paths fe_solver ships, registered on first use; a program (or a test)
  // may add its own before it reads a scene.
  static LinearSolverRegistry& global();
};

// The chosen path and its options, read from [fe]: `solver` (default
// "cholmod"), then its own keys; a key of another path is refused, naming it.
struct LinearSolverChoice {
  const LinearSolverKind* kind = nullptr;
  std::shared_ptr<const LinearSolverOptions> options;
};
LinearSolverChoice readLinearSolver(scene::Table& fe, const LinearSolverRegistry& registry);

// The serial matrices of K_FF u_F = f_F − K_FD g − K_FC ν, for paths that
// solve on one process: K_FF's lower triangle, K_FC and the load.
struct SerialSystem {
  SparseMatrix k_ff_lower, k_fc;
  Eigen::VectorXd f_free;  // f_F − K_FD g
  // f_F − K_FD g − K_FC ν for each column of `controls`.
  Eigen::MatrixXd rightHandSides(const Eigen::MatrixXd& controls) const;
};
SerialSystem assembleSerial(const ElasticProblem& problem);

// The built-in paths, one registration function each.
LinearSolverKind cholmodSolver();
LinearSolverKind cgAmgSolver();
LinearSolverKind mumpsSolver();

template <class Options>
const Options& optionsOf(const LinearSolverOptions& options, std::string_view solver) {
  const auto* typed = dynamic_cast<const Options*>(&options);
  if (!typed) throw std::logic_error("FE solver '" + std::string(solver) + "' was handed another solver's options");
  return *typed;
}

}  // namespace obm::fe
