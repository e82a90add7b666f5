#pragma once
// The nonlocal problem of paper eq. (8), PD side:
//   K_FF u_F = f_F − K_FD g − K_FC ν_n   (f_i = V_i b_i, docs/design.md §2)
// with F = ω_n, D = η_D, C = η_c. How K_FF is held and solved is the scene's
// solver path (solver_path.hpp): factorized once, or applied without a matrix
// in CG. The problem passes each forward solve the previous forward's answer
// and each adjoint the previous adjoint's as warm starts (a coupled run's
// solves are close to each other).
#include <Eigen/SparseCore>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "obm/timing.hpp"
#include "obm/pd/bond_failure.hpp"
#include "obm/pd/discretization.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/pd/solver_path.hpp"

namespace obm::pd {

using NamedValues = std::vector<std::pair<std::string, double>>;

class NonlocalProblem {
 public:
  // Progress lines go to `log`: null is silent; std::cout or
  // obm::log::stream(obm::log::Level::kInfo) is the program's log.
  NonlocalProblem(Discretization discretization, std::ostream* log);
  ~NonlocalProblem();

  // η_c's width (obm/pd/control_width.hpp), families, filters and the
  // load-carrying check (before any factorization): all that `pd_solver check`
  // builds.
  void setup();
  // What the path's first solve needs: the direct path's rows of K for F
  // and K_FF, a CG path's preconditioner.
  void assemble();
  // The path's factorization of K_FF, if it has one.
  void factorize();
  // setup(); assemble(); factorize().
  void run();

  // Full displacement (3N, interleaved) for the controls ν_n (3|η_c|).
  Eigen::VectorXd solve(const std::vector<double>& controls);
  // solve() for several control vectors; a path with a factor solves them
  // as one block of right-hand sides (BLAS 3), CG one after another.
  std::vector<Eigen::VectorXd> solveMany(const std::vector<std::vector<double>>& controls);
  // Displacement control (docs/design.md §2.13): the following solves take
  // η_D's values and the controls ν_n times `factor` (1 by default).
  void setLoadFactor(double factor) { load_factor_ = factor; }
  double loadFactor() const { return load_factor_; }
  // Bond failure: the path's families lose `broken` (pairs i < j, m kept),
  // a free piece cut loose is a NumericalError (checkConnected), and the
  // path is prepared again (assembly and factor, or preconditioner).
  void removeBonds(const BondList& broken);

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

  // K_FF x = rhs with the path's factor (or CG); K_FF itself, lower
  // triangle only (empty for a path that assembles none).
  Eigen::VectorXd solveFreeSystem(const Eigen::VectorXd& rhs) { return solveFree(rhs, nullptr, "solve"); }
  const Eigen::SparseMatrix<double>& stiffnessFF() const;

  const Discretization& discretization() const { return discretization_; }
  const PointCloud& points() const { return discretization_.points; }
  // The stiffness as applied (bond loop or lattice FFT), after setup().
  const StiffnessOperator& stiffness() const { return path_->stiffness(); }
  // Bonds of point i, and all directed bonds (the FFT path stores only the
  // bonds of points whose family is not the full stencil).
  size_t bondCount(size_t i) const;
  size_t bondTotal() const;
  // Directed bonds cut by each bond filter.
  const std::vector<size_t>& bondsCutByFilter() const;
  const std::vector<size_t>& controlPoints() const { return control_points_; }
  const std::vector<size_t>& overlapPoints() const { return overlap_points_; }
  size_t controlCount() const { return 3 * control_points_.size(); }
  // CG of the last solve (0 with a factor): iterations, and the final
  // |r|/|rhs| of its recurrence. Each CG solve also logs both in one line.
  size_t lastIterations() const { return path_->stats().iterations; }
  // Inexact solves (the coordinator's accuracy request): SolverPath::relaxTolerance.
  double relaxTolerance(double relative_residual) { return path_->relaxTolerance(relative_residual); }
  double lastRelativeResidual() const { return path_->stats().relative_residual; }
  // A factor's rcond, and κ(K_FF) when asked (0 on the paths without them).
  double rcondEstimate() const { return path_->stats().rcond; }
  double conditionEstimate() const { return path_->stats().condition; }
  // With a distributed solver (pd.solver = "petsc_matrix_free", "mumps") every
  // rank holds a NonlocalProblem and calls its methods in the same order
  // (they are collective); rank 0 logs and writes files. True on the serial paths.
  bool writesFiles() const { return path_->rank() == 0; }

 private:
  // `start`: the CG starting guess (ignored by a factor); the answer
  // replaces it. `purpose` ("forward", "adjoint") heads CG's log line.
  Eigen::VectorXd solveFree(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose);
  // Points of F, C, D and the overlap, from the regions.
  void sortPoints();
  void logFamilies(double seconds) const;
  // The prescribed values (η_D data and the controls ν_n in η_c), zero elsewhere.
  Eigen::VectorXd knownValues(const std::vector<double>& controls) const;
  // K v restricted to the rows of F (as the path holds K).
  Eigen::VectorXd applyRowsF(const Eigen::VectorXd& v) const;
  Eigen::VectorXd extendFree(const Eigen::VectorXd& u_free) const;
  NamedValues exactErrors(const Eigen::VectorXd& u) const;
  void log(const std::string& line) const;

  Discretization discretization_;
  std::ostream* log_;
  std::vector<size_t> free_points_, control_points_, dirichlet_points_, overlap_points_;
  std::vector<long long> free_index_;  // point → index in F, −1 if not free
  std::vector<char> free_mask_;        // per point: in F
  std::unique_ptr<SolverPath> path_;   // the scene's solver path, over the vectors above
  Eigen::VectorXd forward_start_, adjoint_start_;  // CG warm starts
  Eigen::VectorXd f_free_;
  bool set_up_ = false, assembled_ = false;
  double load_factor_ = 1;
};

}  // namespace obm::pd
