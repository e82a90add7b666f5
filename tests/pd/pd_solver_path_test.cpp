// A PD solver path defined here, outside pd_core: registered by name, chosen
// by the scene's [pd] solver, with a key of its own that the other paths
// refuse; its forward and adjoint solves match the built-in direct path.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <mutex>

#include "obm/errors.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/solver_path.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

// K_FF assembled densely from the bond loop's rows and factorized by Eigen's
// LLᵀ, or LDLᵀ with dense_pivoting = true (the path's own key).
class DenseCholeskyPath : public SolverPath {
 public:
  DenseCholeskyPath(PathContext context, bool pivoting) : SolverPath(std::move(context)), pivoting_(pivoting) {}

  void build() override {
    family_ = buildFamilies(context().points, context().settings);
    checkLoadCarrying(context().points, family_);
    operator_ = std::make_unique<LpsOperator>(context().points, family_, context().settings.material);
  }
  const StiffnessOperator& stiffness() const override { return *operator_; }
  size_t bondCount(size_t i) const override { return size_t(family_.end(i) - family_.begin(i)); }
  size_t bondTotal() const override { return family_.bondCount(); }
  const std::vector<size_t>& bondsCutByFilter() const override { return family_.cut_by_filter; }
  // A floating piece makes K_FF singular: the factorization reports it.
  void checkConnected() const override {}

  std::string prepare() override {
    const std::vector<size_t>& free = context().free_points;
    const Eigen::MatrixXd rows = Eigen::MatrixXd(operator_->assemble(context().free_mask));
    k_ff_.resize(Eigen::Index(3 * free.size()), Eigen::Index(3 * free.size()));
    for (size_t a = 0; a < free.size(); ++a)
      for (size_t b = 0; b < free.size(); ++b)
        k_ff_.block<3, 3>(Eigen::Index(3 * a), Eigen::Index(3 * b)) =
            rows.block<3, 3>(Eigen::Index(3 * free[a]), Eigen::Index(3 * free[b]));
    return "dense K_FF " + std::to_string(k_ff_.rows()) + " x " + std::to_string(k_ff_.cols());
  }
  std::string factorize() override {
    if (pivoting_) {
      ldlt_.compute(k_ff_);
      if (ldlt_.info() != Eigen::Success || !ldlt_.isPositive()) throw obm::NumericalError("dense LDLT: K_FF is not SPD");
    } else {
      llt_.compute(k_ff_);
      if (llt_.info() != Eigen::Success) throw obm::NumericalError("dense LLT: K_FF is not SPD");
    }
    return pivoting_ ? "dense LDLT of K_FF" : "dense LLT of K_FF";
  }
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd*, const char*) override {
    stats_.iterations = 0;
    return pivoting_ ? Eigen::VectorXd(ldlt_.solve(rhs)) : Eigen::VectorXd(llt_.solve(rhs));
  }

 private:
  bool pivoting_;
  Family family_;
  std::unique_ptr<LpsOperator> operator_;
  Eigen::MatrixXd k_ff_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
};

class DenseCholeskyOptions : public SolverOptions {
 public:
  explicit DenseCholeskyOptions(bool pivoting) : SolverOptions("dense_cholesky"), pivoting_(pivoting) {}
  double memoryBytes(const Settings& settings, const MemoryShape& shape) const override {
    const double dofs = 3.0 * double(shape.free_count);
    return bondFamilyBytes(shape.points, settings) + 8 * dofs * dofs * 2;  // K_FF and its factor
  }
  std::unique_ptr<SolverPath> makePath(PathContext context) const override {
    return std::make_unique<DenseCholeskyPath>(std::move(context), pivoting_);
  }

 private:
  bool pivoting_;
};

// Once per process, whichever test runs first.
void registerDenseCholesky() {
  static std::once_flag once;
  std::call_once(once, [] {
    registerSolverPath({"dense_cholesky",
                        {{"dense_pivoting", "only the dense factorization pivots"}},
                        [](obm::scene::Table& pd) {
                          return std::make_shared<const DenseCholeskyOptions>(pd.flag("dense_pivoting", false));
                        }});
  });
}

std::string configMessage(const std::string& text) {
  try {
    (void)pdtest::read(text, RunMode::kCoupled);
  } catch (const obm::ConfigError& e) {
    return e.what();
  }
  return "no ConfigError";
}

std::string withPdLine(std::string text, const std::string& line) {
  return text.replace(text.find("[pd]\n"), 5, "[pd]\n" + line + "\n");
}

}  // namespace

TEST(PdSolverPath, RegisteredPathMatchesDirect) {
  registerDenseCholesky();
  NonlocalProblem direct(pdtest::read(pdtest::coupledScene("direct"), RunMode::kCoupled), nullptr);
  direct.run();
  const std::vector<double> nu = [&] {
    const Eigen::VectorXd r = pdtest::randomField(direct.controlCount() / 3, 5);
    return std::vector<double>(r.data(), r.data() + r.size());
  }();
  const std::vector<double> seed = [&] {
    const Eigen::VectorXd r = pdtest::randomField(direct.overlapPoints().size(), 6);
    return std::vector<double>(r.data(), r.data() + r.size());
  }();
  const Eigen::VectorXd u_direct = direct.solve(nu);
  const std::vector<double> g_direct = direct.adjoint(seed);
  for (const char* pivoting : {"false", "true"}) {
    const std::string text = withPdLine(pdtest::coupledScene("dense_cholesky"), std::string("dense_pivoting = ") + pivoting);
    NonlocalProblem dense(pdtest::read(text, RunMode::kCoupled), nullptr);
    dense.run();
    EXPECT_EQ(dense.discretization().settings.solver->name(), "dense_cholesky");
    EXPECT_EQ(dense.bondTotal(), direct.bondTotal());
    EXPECT_LT(pdtest::relative(dense.solve(nu), u_direct), 1e-10) << "dense_pivoting = " << pivoting;
    const std::vector<double> g = dense.adjoint(seed);
    const Eigen::Map<const Eigen::VectorXd> a(g.data(), Eigen::Index(g.size()));
    const Eigen::Map<const Eigen::VectorXd> b(g_direct.data(), Eigen::Index(g_direct.size()));
    EXPECT_LT((a - b).norm() / b.norm(), 1e-10) << "dense_pivoting = " << pivoting;
  }
}

TEST(PdSolverPath, KeyOfAnotherPathIsRefusedNamingIt) {
  registerDenseCholesky();
  const std::string with_direct = configMessage(withPdLine(pdtest::coupledScene("direct"), "dense_pivoting = true"));
  EXPECT_NE(with_direct.find("pd.dense_pivoting: applies to solver = \"dense_cholesky\" only"), std::string::npos)
      << with_direct;
  const std::string with_dense =
      configMessage(withPdLine(pdtest::coupledScene("dense_cholesky"), "condition_estimate = true"));
  EXPECT_NE(with_dense.find("pd.condition_estimate: applies to solver = \"direct\" only"), std::string::npos)
      << with_dense;
  const std::string with_fft = configMessage(withPdLine(pdtest::coupledScene("matrix_free"), "preconditioner = \"circulant\""));
  EXPECT_NE(with_fft.find("pd.preconditioner: applies to solver = \"lattice_fft\" only"), std::string::npos)
      << with_fft;
}

TEST(PdSolverPath, NameTakenTwiceIsRefused) {
  EXPECT_THROW(registerSolverPath({"direct", {}, nullptr}), obm::Error);
}
