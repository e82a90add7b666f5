#pragma once
// The LPS stiffness spread over MPI ranks on PETSc (docs/parallel.md).
//
// Every rank holds the whole point cloud (coordinates, volumes, regions:
// replicated, read from the scene on every rank). The points are renumbered
// along a Morton (Z-order) curve and cut into contiguous blocks, one per rank.
// A rank builds families and operator coefficients only for its owned points
// and a ghost layer around them (the points within 2δ: their families are
// complete, so their weighted volumes and the assembled rows are exact);
// ghost values of width δ (u, then θ) come from PETSc's ghosted vectors.
//
// Solvers, set up once and reused for every forward and adjoint solve (K_FF is
// symmetric, so an adjoint is the same solve):
//   petsc_matrix_free  CG (KSPCG) on a shell matrix (MATOP_MULT = this product),
//                      3×3 block-Jacobi (PCSHELL) as in the serial matrix_free path,
//                      stopped at |r| ≤ pd.cg_tolerance |b| (unpreconditioned norm).
//   mumps              K_FF assembled as MPIAIJ, Cholesky by MUMPS.
// Constrained points (η_D, η_c) take identity rows in the distributed system
// (zero right-hand side there), which leaves the free block K_FF unchanged.
#include <mpi.h>
#include <petscksp.h>

#include <Eigen/Core>
#include <iosfwd>
#include <memory>
#include <vector>

#include "obm/pd/discretization.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/lps_operator.hpp"

namespace obm::pd {

// Morton order of the points, cut into `ranks` contiguous blocks of (nearly)
// equal size.
struct Partition {
  std::vector<size_t> point_at;      // Morton position → point
  std::vector<long long> position;   // point → Morton position
  std::vector<long long> first;      // first position of each rank; ranks + 1 entries
};
Partition partitionPoints(const std::vector<Vec3>& x, int ranks);

// OpenMP threads per rank: the node's cores shared among the ranks on it,
// unless OMP_NUM_THREADS says otherwise (threads outnumbering cores spin
// against each other at every parallel loop of the product).
void shareCoresAmongRanks(MPI_Comm communicator);

// Peak resident memory (VmHWM, obm::peakMemoryBytes) of every rank, on every rank.
std::vector<double> peakMemoryPerRank(MPI_Comm communicator);

class DistributedLpsOperator : public StiffnessOperator {
 public:
  // Collective over `communicator`. `free_mask[i]` != 0 for the points of F.
  // Throws (on every rank alike) ConfigError/NumericalError as the serial
  // family building and load-carrying check do.
  DistributedLpsOperator(const PointCloud& points, const Settings& settings, const std::vector<char>& free_mask,
                         MPI_Comm communicator);
  // Alike in shape to LatticeLpsOperator's: both declare the StiffnessOperator interface they implement.
  ~DistributedLpsOperator() override;
  DistributedLpsOperator(const DistributedLpsOperator&) = delete;
  DistributedLpsOperator& operator=(const DistributedLpsOperator&) = delete;

  // Collective; u and y hold all points (replicated, in the point order of
  // the scene). y = K u through the ghost exchanges.
  void applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const override;
  Eigen::VectorXd dilatation(const Eigen::VectorXd& u) const override;
  std::vector<Eigen::Matrix3d> diagonalBlocks() const override;

  // How K_FF x = rhs is solved: CG with block-Jacobi on the shell matrix
  // (petsc_matrix_free), or the assembled K_FF factorized by MUMPS (mumps).
  enum class Method { kShellCg, kMumpsCholesky };
  // Collective: sets up `method` once.
  void setUpSolver(Method method);
  // Collective: K_FF x = rhs, both on all dofs of all points (zero outside F).
  Eigen::VectorXd solveFree(const Eigen::VectorXd& rhs);
  size_t lastIterations() const { return last_iterations_; }
  double lastRelativeResidual() const { return last_relative_residual_; }

  size_t bondCount(size_t i) const { return size_t(bond_count_[i]); }
  size_t bondTotal() const { return bond_total_; }
  const std::vector<size_t>& bondsCutByFilter() const { return cut_by_filter_; }
  int rank() const { return rank_; }
  int ranks() const { return size_; }
  size_t ownedCount() const { return owned_; }
  size_t ghostCount() const { return ghosts_.size(); }
  size_t pieceCount() const { return piece_.size(); }  // owned + the 2δ layer
  size_t ownedBondCount() const { return size_t(family_.offsets[owned_]); }

  // y = K x on PETSc vectors of the Morton numbering (3 dofs per point):
  // the two ghost exchanges and the owned rows. `free_rows_only`: the system
  // matrix (constrained dofs zeroed on input, identity rows there).
  void multiply(Vec x, Vec y, bool free_rows_only) const;
  // z = block-Jacobi r (the PCSHELL's apply).
  void applyPreconditioner(Vec r, Vec z) const;

 private:
  void precondition(Vec r, Vec z) const;
  void assembleFreeMatrix();
  // A vector of all points (scene order) to the owned part of a PETSc vector, and back (gathered on every rank).
  void scatterIn(const Eigen::VectorXd& full, Vec v, int components) const;
  Eigen::VectorXd gatherOut(Vec v, int components) const;

  MPI_Comm communicator_;
  int rank_ = 0, size_ = 1;
  const Settings& settings_;
  Partition partition_;
  size_t owned_ = 0;
  std::vector<size_t> piece_;      // local index → point (owned first, in Morton order, then the layer)
  PointCloud piece_points_;        // coordinates and volumes of the piece
  Family family_;
  std::unique_ptr<LpsOperator> local_;
  std::vector<int> ghosts_;                // local indices of the δ ghosts
  std::vector<long long> slot_;            // local index → slot in the ghosted local form, −1 if not there
  std::vector<char> piece_free_;           // per piece point: in F
  std::vector<Eigen::Matrix3d> inverse_blocks_;  // per owned point (identity where constrained)
  std::vector<int> bond_count_;            // per point (scene order), gathered
  size_t bond_total_ = 0;
  std::vector<size_t> cut_by_filter_;      // summed over the ranks
  Vec u_ghosted_ = nullptr, theta_ghosted_ = nullptr;
  Vec rhs_ = nullptr, solution_ = nullptr;
  Mat system_ = nullptr;
  KSP ksp_ = nullptr;
  Method method_ = Method::kShellCg;
  mutable Eigen::VectorXd u_piece_, theta_piece_, y_piece_;
  size_t last_iterations_ = 0;
  double last_relative_residual_ = 0;
};

}  // namespace obm::pd
