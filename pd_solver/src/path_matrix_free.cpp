// solver = "matrix_free": CG on K_FF with the bond loop applying K and the
// inverse 3×3 diagonal blocks of K_FF as preconditioner (block-Jacobi).
#include <Eigen/LU>
#include <sstream>

#include "bond_loop_path.hpp"
#include "builtin_solver_paths.hpp"
#include "conjugate_gradient.hpp"
#include "obm/numbers.hpp"
#include "obm/timing.hpp"

namespace obm::pd {
namespace {

class MatrixFreePath : public BondLoopPath {
 public:
  using BondLoopPath::BondLoopPath;

  std::string prepare() override {
    const std::vector<size_t>& free_points = context().free_points;
    const auto blocks = stiffness().diagonalBlocks();
    inverse_blocks_.resize(free_points.size());
    for (size_t k = 0; k < free_points.size(); ++k) inverse_blocks_[k] = blocks[free_points[k]].inverse();
    cg_ = std::make_unique<FreeCg>(context(), stiffness());
    std::ostringstream out;
    out << "matrix-free operator: no matrix assembled, 3x3 block-Jacobi preconditioner, peak memory "
        << peakMemoryBytes() / kBytesPerMiB << " MiB";
    return out.str();
  }

  double relaxTolerance(double relative_residual) override { return cg_->relax(relative_residual); }
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose) override {
    const auto block_jacobi = [this](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      z.resize(r.size());
      for (size_t k = 0; k < inverse_blocks_.size(); ++k) z.segment<3>(3 * k) = inverse_blocks_[k] * r.segment<3>(3 * k);
    };
    return cg_->solve(rhs, start, purpose, block_jacobi, stats_);
  }

 private:
  std::vector<Eigen::Matrix3d> inverse_blocks_;  // of K_FF, per free point
  std::unique_ptr<FreeCg> cg_;
};

class MatrixFreeOptions : public SolverOptions {
 public:
  MatrixFreeOptions() : SolverOptions("matrix_free") {}
  std::string surfaceCorrectionRefusal() const override { return ""; }  // the bond loop carries any weights
  double memoryBytes(const Settings& settings, const MemoryShape& shape) const override {
    return bondFamilyBytes(shape.points, settings);
  }
  std::string bondFailureRefusal() const override { return ""; }  // the bond loop rebuilt on the new family
  std::unique_ptr<SolverPath> makePath(PathContext context) const override {
    return std::make_unique<MatrixFreePath>(std::move(context));
  }
};

}  // namespace

SolverPathEntry matrixFreeSolverPath() {
  return {"matrix_free", {}, [](scene::Table&) { return std::make_shared<const MatrixFreeOptions>(); }};
}

}  // namespace obm::pd
