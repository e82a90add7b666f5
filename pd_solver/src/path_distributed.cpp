// solver = "petsc_matrix_free" and "mumps": the stiffness spread over MPI
// ranks on PETSc (DistributedLpsOperator, docs/parallel.md), solved by CG with
// block-Jacobi on a shell matrix, or by MUMPS' Cholesky factorization of the
// assembled K_FF. Only in a build with PETSc; every rank holds a problem and
// calls it in the same order (the calls are collective).
#include <sstream>

#include "builtin_solver_paths.hpp"
#include "obm/numbers.hpp"
#include "obm/errors.hpp"
#ifdef OBM_HAVE_PETSC
#include "conjugate_gradient.hpp"
#include "obm/pd/distributed_operator.hpp"
#include "obm/timing.hpp"
#endif

namespace obm::pd {
namespace {

#ifdef OBM_HAVE_PETSC
using Method = DistributedLpsOperator::Method;

class DistributedPath : public SolverPath {
 public:
  DistributedPath(PathContext context, Method method);

  void build() override {
    distributed_ = std::make_unique<DistributedLpsOperator>(context().points, context().settings,
                                                            context().free_mask, PETSC_COMM_WORLD);
  }
  const StiffnessOperator& stiffness() const override { return *distributed_; }
  size_t bondCount(size_t i) const override { return distributed_->bondCount(i); }
  size_t bondTotal() const override { return distributed_->bondTotal(); }
  const std::vector<size_t>& bondsCutByFilter() const override { return distributed_->bondsCutByFilter(); }
  std::string operatorSummary() const override;
  // No rank holds the global families to walk: a floating piece shows as CG
  // breakdown or a failed MUMPS factorization.
  void checkConnected() const override {}
  std::string prepare() override;
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose) override;
  int rank() const override { return rank_; }

 private:
  Method method_;
  int rank_ = 0;
  std::unique_ptr<DistributedLpsOperator> distributed_;
};

DistributedPath::DistributedPath(PathContext context, Method method)
    : SolverPath(std::move(context)), method_(method) {
  PetscBool initialized = PETSC_FALSE;
  PetscInitialized(&initialized);
  if (!initialized)
    throw ConfigError(
        "pd.solver: the distributed solvers (\"petsc_matrix_free\", \"mumps\") need PETSc initialized "
        "before the problem is built: pd_solver standalone does that, and serve under mpirun (start the run "
        "with the launcher's --np-nonlocal N, or [launcher] np_nonlocal = N)");
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank_);
}

std::string DistributedPath::operatorSummary() const {
  const DistributedLpsOperator& d = *distributed_;
  std::ostringstream out;
  out << "; distributed over " << d.ranks() << " MPI rank(s) in Morton order, rank 0 owns " << d.ownedCount()
      << " points (" << d.ownedBondCount() << " bonds) with " << d.ghostCount() << " ghosts of width delta, "
      << d.pieceCount() << " points in its piece (owned and the 2 delta layer)";
  return out.str();
}

std::string DistributedPath::prepare() {
  const Stopwatch time;
  distributed_->setUpSolver(method_);
  std::ostringstream out;
  out << (method_ == Method::kMumpsCholesky
              ? "MUMPS Cholesky factorization of the distributed K_FF (MPIAIJ)"
              : "PETSc CG on the distributed shell operator, 3x3 block-Jacobi preconditioner")
      << " set up in " << time.seconds() << " s, peak memory of rank 0 " << peakMemoryBytes() / kBytesPerMiB << " MiB";
  return out.str();
}

Eigen::VectorXd DistributedPath::solve(const Eigen::VectorXd& rhs, Eigen::VectorXd*, const char* purpose) {
  // Zero start every time (no warm start): the answer does not depend on
  // the previous solve.
  const std::vector<size_t>& free_points = context().free_points;
  Eigen::VectorXd full = Eigen::VectorXd::Zero(Eigen::Index(3 * context().points.size()));
  for (size_t k = 0; k < free_points.size(); ++k) full.segment<3>(3 * free_points[k]) = rhs.segment<3>(3 * k);
  const Eigen::VectorXd x = distributed_->solveFree(full);
  stats_.iterations = distributed_->lastIterations();
  stats_.relative_residual = distributed_->lastRelativeResidual();
  if (method_ == Method::kShellCg) log(cgLine(purpose, stats_.iterations, stats_.relative_residual, -1));
  Eigen::VectorXd out(rhs.size());
  for (size_t k = 0; k < free_points.size(); ++k) out.segment<3>(3 * k) = x.segment<3>(3 * free_points[k]);
  return out;
}

class DistributedOptions : public SolverOptions {
 public:
  DistributedOptions(std::string name, Method method) : SolverOptions(std::move(name)), method_(method) {}
  bool distributed() const override { return true; }
  std::string surfaceCorrectionRefusal() const override {
    return "a rank's ghost points lack the whole families their position-aware weights are computed from";
  }
  double memoryBytes(const Settings& settings, const MemoryShape& shape) const override {
    const double families = bondFamilyBytes(shape.points, settings);
    return method_ == Method::kMumpsCholesky ? families + assembledFactorBytes(shape.free_count, settings) : families;
  }
  std::string bondFailureRefusal() const override {
    // Each rank holds its piece of the families with a ghost layer, and the
    // PETSc operator (or MUMPS' matrix) is laid out once from them: removing
    // bonds would mean the pieces, their ghosts and the matrix rebuilt
    // collectively on every rank, which this path does not do.
    return "its families are spread over the MPI ranks with ghost layers and its PETSc operator is laid out once; "
           "broken bonds would need both rebuilt on every rank. Use \"direct\", \"matrix_free\" or \"lattice_fft\"";
  }
  std::unique_ptr<SolverPath> makePath(PathContext context) const override {
    return std::make_unique<DistributedPath>(std::move(context), method_);
  }

 private:
  Method method_;
};

SolverPathEntry distributedEntry(const std::string& name, Method method) {
  return {name, {}, [name, method](scene::Table&) { return std::make_shared<const DistributedOptions>(name, method); }};
}
#else
// Named by the scene but not built: refused with what this build has.
SolverPathEntry distributedEntry(const std::string& name, int) {
  return {name, {}, [name](scene::Table& pd) -> std::shared_ptr<const SolverOptions> {
            pd.fail("solver", "\"" + name + "\" needs pd_solver built with PETSc (OBM_HAVE_PETSC); this build has "
                              "\"direct\", \"matrix_free\" and \"lattice_fft\"");
          }};
}
#endif

}  // namespace

#ifdef OBM_HAVE_PETSC
SolverPathEntry petscMatrixFreeSolverPath() { return distributedEntry("petsc_matrix_free", Method::kShellCg); }
SolverPathEntry mumpsSolverPath() { return distributedEntry("mumps", Method::kMumpsCholesky); }
#else
SolverPathEntry petscMatrixFreeSolverPath() { return distributedEntry("petsc_matrix_free", 0); }
SolverPathEntry mumpsSolverPath() { return distributedEntry("mumps", 0); }
#endif

}  // namespace obm::pd
