#pragma once
// Preconditioned CG on K_FF with the stiffness applied without a matrix, as
// the matrix_free and lattice_fft paths use it (private to pd_core).
#include <Eigen/Core>
#include <functional>
#include <string>

#include "obm/pd/solver_path.hpp"

namespace obm::pd {

// "<purpose> CG: N iterations, relative residual r[ (true t)]"; t < 0: not computed.
std::string cgLine(const char* purpose, size_t iterations, double relative_residual, double true_relative_residual);

class FreeCg {
 public:
  // z ≈ K_FF⁻¹ r on F.
  using Preconditioner = std::function<void(const Eigen::VectorXd& r, Eigen::VectorXd& z)>;
  FreeCg(const PathContext& context, const StiffnessOperator& stiffness) : context_(context), stiffness_(stiffness) {}

  // The tolerance of the following solves: pd.cg_tolerance, or a looser one
  // the coordinator asked for (inexact solves); 0 restores pd.cg_tolerance.
  double relax(double relative_residual) {
    relaxed_ = relative_residual > context_.settings.cg_tolerance ? relative_residual : 0.0;
    return tolerance();
  }
  double tolerance() const { return relaxed_ > 0 ? relaxed_ : context_.settings.cg_tolerance; }

  // Stops at |r| ≤ tolerance() |rhs| whatever the start. `start` (may be
  // null) is the warm start, replaced by the answer. Iterations and the
  // final residual go to `stats`, the solve's line to the context's log.
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose,
                        const Preconditioner& precondition, SolveStats& stats) const;

 private:
  // out = K v restricted to F for v given on F (zero elsewhere), through work
  // vectors reused by every iteration (no allocation per iteration).
  void applyFreeRows(const Eigen::VectorXd& v_free, Eigen::VectorXd& out) const;
  void log(const std::string& line) const {
    if (context_.log) context_.log(line);
  }

  const PathContext& context_;
  const StiffnessOperator& stiffness_;
  double relaxed_ = 0;  // 0: pd.cg_tolerance
  mutable Eigen::VectorXd full_work_, product_work_;  // 3N
};

}  // namespace obm::pd
