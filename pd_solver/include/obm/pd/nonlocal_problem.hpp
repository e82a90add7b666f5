#pragma once
// The nonlocal problem of paper eq. (8), PD side:
//   K_FF u_F = f_F − K_FD g − K_FC ν_n   (f_i = V_i b_i, docs/design.md §2)
// with F = ω_n, D = η_D, C = η_c. K_FF is factorized once (CHOLMOD), or
// applied without a matrix in CG: by the bond loop with block-Jacobi, or on a
// lattice by FFT convolution with a transform preconditioner (reflected or
// circulant). CG starts each forward from the previous forward's answer and
// each adjoint from the previous adjoint's, scaled (a coupled run's solves are
// close to each other).
#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "obm/timing.hpp"
#include "obm/pd/discretization.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/pd/lps_operator.hpp"

namespace obm::pd {

using NamedValues = std::vector<std::pair<std::string, double>>;

class NonlocalProblem {
 public:
  // Progress lines go to `log`: null is silent; std::cout or
  // obm::log::stream(obm::log::Level::kInfo) is the program's log.
  NonlocalProblem(Discretization discretization, std::ostream* log);
  ~NonlocalProblem();

  // Families, filters and the load-carrying check (before any factorization).
  void setup();
  // Direct: rows of K for F and K_FF; matrix-free: diagonal blocks.
  void assemble();
  // CHOLMOD factorization of K_FF (direct path only).
  void factorize();
  // setup(); assemble(); factorize().
  void run();

  // Full displacement (3N, interleaved) for the controls ν_n (3|η_c|).
  Eigen::VectorXd solve(const std::vector<double>& controls);
  // solve() for several control vectors; the direct path solves them as one
  // block of right-hand sides with the factor (BLAS 3), CG one after another.
  std::vector<Eigen::VectorXd> solveMany(const std::vector<std::vector<double>>& controls);
  // S_n u: overlap values, interleaved.
  std::vector<double> overlapValues(const Eigen::VectorXd& u) const;
  // (∂d/∂ν)ᵀ s = S_Cᵀ s − K_CF K_FF⁻¹ S_Fᵀ s (docs/design.md §2), same factor.
  std::vector<double> adjoint(const std::vector<double>& seed);

  // Force density −L_i = (K u)_i / V_i: equals b_i in ω, holds η_c and η_D.
  Eigen::VectorXd forceDensity(const Eigen::VectorXd& u) const;
  Eigen::VectorXd dilatation(const Eigen::VectorXd& u) const;
  // error_l2 (paper eq. 13), error_weighted = sqrt Σ V_i |e_i|², and relative ones.
  // With [pd] reference also error_reference_l2_relative and
  // error_reference_weighted_relative (against that pure-PD run).
  NamedValues errors(const Eigen::VectorXd& u) const;
  // ν taken from [exact] u at the control points (standalone without a file).
  std::vector<double> exactControls() const;

  // K_FF x = rhs with the factor (or CG); K_FF itself, lower triangle only
  // (direct path only).
  Eigen::VectorXd solveFreeSystem(const Eigen::VectorXd& rhs) { return solveFree(rhs, nullptr, "solve"); }
  const Eigen::SparseMatrix<double>& stiffnessFF() const { return k_ff_; }

  const Discretization& discretization() const { return discretization_; }
  const PointCloud& points() const { return discretization_.points; }
  // The stiffness as applied (bond loop or lattice FFT), after setup().
  const StiffnessOperator& stiffness() const { return *operator_; }
  // Bonds of point i, and all directed bonds (the FFT path stores only the
  // bonds of points whose family is not the full stencil).
  size_t bondCount(size_t i) const;
  size_t bondTotal() const;
  // Directed bonds cut by each bond filter.
  const std::vector<size_t>& bondsCutByFilter() const;
  const std::vector<size_t>& controlPoints() const { return control_points_; }
  const std::vector<size_t>& overlapPoints() const { return overlap_points_; }
  size_t controlCount() const { return 3 * control_points_.size(); }
  // CG of the last solve (0 on the direct path): iterations, and the final
  // |r|/|rhs| of its recurrence. Each CG solve also logs both in one line.
  size_t lastIterations() const { return last_iterations_; }
  double lastRelativeResidual() const { return last_relative_residual_; }
  double rcondEstimate() const { return rcond_estimate_; }
  double conditionEstimate() const { return condition_estimate_; }
  double factorizationSeconds() const { return factorization_seconds_; }
  // With a distributed solver (pd.solver = "petsc_matrix_free", "mumps") every
  // rank holds a NonlocalProblem and calls its methods in the same order
  // (they are collective); rank 0 logs and writes files. True on the serial paths.
  bool writesFiles() const { return rank_ == 0; }

 private:
  // `start`: the CG starting guess (ignored by the direct path); the answer
  // replaces it. `purpose` ("forward", "adjoint") heads CG's log line.
  Eigen::VectorXd solveFree(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose);
  // "<purpose> CG: N iterations, relative residual r[ (true t)]"; t < 0: not computed.
  void logCg(const char* purpose, double relative_residual, double true_relative_residual) const;
  void precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z) const;
  // out = K v restricted to F for v given on F (zero elsewhere), through work
  // vectors that CG reuses (no allocation per iteration).
  void applyFreeRows(const Eigen::VectorXd& v_free, Eigen::VectorXd& out) const;
  // Free points not reached through bonds from a constrained point.
  void checkNoFloatingPiece() const;
  // The prescribed values (η_D data and the controls ν_n in η_c), zero elsewhere.
  Eigen::VectorXd knownValues(const std::vector<double>& controls) const;
  // K v restricted to the rows of F (direct: assembled rows; else matrix-free).
  Eigen::VectorXd applyRowsF(const Eigen::VectorXd& v) const;
  Eigen::VectorXd extendFree(const Eigen::VectorXd& u_free) const;
  NamedValues exactErrors(const Eigen::VectorXd& u) const;
  void log(const std::string& line) const;

  Discretization discretization_;
  std::ostream* log_;
  Family family_;  // every bond (bond-loop and direct paths); empty for lattice_fft
  std::unique_ptr<LpsOperator> bond_loop_;
  std::unique_ptr<LatticeLpsOperator> lattice_;
  std::unique_ptr<StiffnessOperator> distributed_;  // a DistributedLpsOperator (PETSc builds)
  StiffnessOperator* operator_ = nullptr;  // bond_loop_, lattice_ or distributed_
  int rank_ = 0;
  std::vector<size_t> free_points_, control_points_, dirichlet_points_, overlap_points_;
  std::vector<long long> free_index_;  // point → index in F, −1 if not free
  LpsOperator::RowMatrix k_rows_;  // rows of F, all columns (direct)
  Eigen::SparseMatrix<double> k_ff_;
  std::unique_ptr<Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower>> cholesky_;
  double rcond_estimate_ = 0;      // CHOLMOD's, after factorize(); 0 on the matrix-free path
  double condition_estimate_ = 0;  // power-iteration estimate of κ(K_FF), likewise
  std::vector<Eigen::Matrix3d> preconditioner_;  // inverse diagonal blocks of K_FF (matrix_free)
  std::vector<char> free_mask_;                  // per point: in F
  Eigen::VectorXd forward_start_, adjoint_start_;  // CG warm starts
  mutable Eigen::VectorXd full_work_, product_work_;  // 3N work vectors of CG
  Eigen::VectorXd f_free_;
  size_t last_iterations_ = 0;
  double last_relative_residual_ = 0;
  double factorization_seconds_ = 0;
  bool set_up_ = false, assembled_ = false;
};

}  // namespace obm::pd
