// solver = "direct": the rows of K for F assembled from the bond loop, K_FF
// factorized once by CHOLMOD (supernodal LLᵀ); every solve is two triangular
// solves. Its own key: condition_estimate.
#include <Eigen/CholmodSupport>
#include <sstream>

#include "bond_loop_path.hpp"
#include "builtin_solver_paths.hpp"
#include "obm/numbers.hpp"
#include "obm/errors.hpp"
#include "obm/support/cholmod_condition.hpp"
#include "obm/timing.hpp"

namespace obm::pd {
namespace {

using Cholesky = Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower>;

class DirectPath : public BondLoopPath {
 public:
  DirectPath(PathContext context, bool condition_estimate)
      : BondLoopPath(std::move(context)), condition_estimate_(condition_estimate) {}

  std::string prepare() override;
  std::string factorize() override;
  Eigen::VectorXd applyRows(const Eigen::VectorXd& v) const override { return k_rows_ * v; }
  Eigen::VectorXd applyColumns(const Eigen::VectorXd& lambda) const override { return k_rows_.transpose() * lambda; }
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd*, const char*) override {
    stats_.iterations = 0;
    return factor().solve(rhs);
  }
  bool solvesBlocks() const override { return true; }
  Eigen::MatrixXd solveBlock(const Eigen::MatrixXd& rhs) override {
    stats_.iterations = 0;
    return factor().solve(rhs);
  }
  const Eigen::SparseMatrix<double>* matrix() const override { return &k_ff_; }

 private:
  const Cholesky& factor() const {
    if (!cholesky_) throw NumericalError("NonlocalProblem: factorize() has to be called before solve()");
    return *cholesky_;
  }

  bool condition_estimate_;
  LpsOperator::RowMatrix k_rows_;  // rows of F, all columns
  Eigen::SparseMatrix<double> k_ff_;
  std::unique_ptr<Cholesky> cholesky_;
};

std::string DirectPath::prepare() {
  const Stopwatch assembly_time;
  const std::vector<long long>& free_index = context().free_index;
  const size_t nf = context().free_points.size();
  k_rows_ = bondLoop().assemble(context().free_mask);
  using Triplet = Eigen::Triplet<double>;
  std::vector<Triplet> triplets;
  triplets.reserve(size_t(k_rows_.nonZeros()));
  for (Eigen::Index row = 0; row < k_rows_.outerSize(); ++row) {
    const long long rf = free_index[size_t(row / 3)];
    if (rf < 0) continue;
    for (LpsOperator::RowMatrix::InnerIterator it(k_rows_, row); it; ++it) {
      const long long cf = free_index[size_t(it.col() / 3)];
      // CHOLMOD (Lower) reads the lower triangle only: store just that half.
      const long long r = 3 * rf + row % 3, c = 3 * cf + it.col() % 3;
      if (cf >= 0 && r >= c) triplets.emplace_back(r, c, it.value());
    }
  }
  k_ff_.resize(Eigen::Index(3 * nf), Eigen::Index(3 * nf));
  k_ff_.setFromTriplets(triplets.begin(), triplets.end());
  std::ostringstream out;
  out << "assembled K rows of F: " << k_rows_.nonZeros() << " nonzeros, K_FF " << 3 * nf << " x " << 3 * nf
      << " with " << k_ff_.nonZeros() << " nonzeros in its lower triangle ("
      << double(k_ff_.nonZeros()) * 12.0 / kBytesPerMiB << " MiB) in " << assembly_time.seconds() << " s";
  return out.str();
}

std::string DirectPath::factorize() {
  const Stopwatch factorization_time;
  cholesky_ = std::make_unique<Cholesky>();
  cholesky_->compute(k_ff_);
  const double seconds = factorization_time.seconds();
  if (cholesky_->info() != Eigen::Success)
    throw NumericalError(
        "CHOLMOD: K_FF is not positive definite, the factorization failed. Likely causes: "
        "rigid-body modes not removed (a free part of the body not reached by dirichlet or "
        "control points through bonds), points cut loose by bond filters, or constraint "
        "regions thinner than the horizon");
  stats_.rcond = cholmodRcondEstimate(*cholesky_);
  std::ostringstream out;
  out << "CHOLMOD supernodal LLT of K_FF in " << seconds << " s, peak memory " << peakMemoryBytes() / kBytesPerMiB
      << " MiB; condition estimates: CHOLMOD rcond " << stats_.rcond;
  if (condition_estimate_) {
    const Stopwatch estimate_time;
    stats_.condition = obm::conditionEstimate(k_ff_, *cholesky_);
    out << ", kappa(K_FF) >= " << stats_.condition << " (power iteration, " << estimate_time.seconds() << " s)";
  }
  return out.str();
}

class DirectOptions : public SolverOptions {
 public:
  explicit DirectOptions(bool condition_estimate) : SolverOptions("direct"), condition_estimate_(condition_estimate) {}
  std::string surfaceCorrectionRefusal() const override { return ""; }  // the bond loop carries any weights
  double memoryBytes(const Settings& settings, const MemoryShape& shape) const override {
    return bondFamilyBytes(shape.points, settings) + assembledFactorBytes(shape.free_count, settings);
  }
  std::string lighterAdvice() const override { return " or solver = \"lattice_fft\" (a lattice) or \"matrix_free\""; }
  std::string bondFailureRefusal() const override { return ""; }  // K_FF assembled and factorized again on the new family
  std::unique_ptr<SolverPath> makePath(PathContext context) const override {
    return std::make_unique<DirectPath>(std::move(context), condition_estimate_);
  }

 private:
  bool condition_estimate_;
};

}  // namespace

SolverPathEntry directSolverPath() {
  return {"direct",
          {{"condition_estimate", "the other solvers have no factor"}},
          [](scene::Table& pd) {
            // As fe.condition_estimate: 20 solves and 20 products for a diagnostic, so on request.
            return std::make_shared<const DirectOptions>(pd.flag("condition_estimate", false));
          }};
}

}  // namespace obm::pd
