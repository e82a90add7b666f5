#pragma once
// K_FF u_F = f_F − K_FD g − K_FC ν on the MPI ranks with PETSc
// (docs/parallel.md). The mesh, the dof split and the nodal fields are
// replicated (every rank builds the same ElasticProblem from the scene);
// the matrices K_FF and K_FC, the load f_F − K_FD g and the solver
// (AMG hierarchy or MUMPS factor) are distributed: each rank owns a
// contiguous block of free dofs, in the order of a space-filling curve
// through the nodes, and assembles only the elements it owns.
#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "obm/fe/linear_solver.hpp"
#include "obm/fe/mesh.hpp"

namespace obm::fe {

class ElasticProblem;

// Who owns what. Nodes are walked along a Morton (Z-order) curve through the
// mesh's bounding box; the walk is cut into `ranks` pieces of (nearly) equal
// numbers of free dofs, and the free dofs are numbered in walk order, so rank
// r owns the distributed indices [offsets[r], offsets[r + 1]). An element
// belongs to the owner of its first node.
struct DofPartition {
  std::vector<long long> offsets;         // ranks + 1 entries
  std::vector<long long> free_to_global;  // per free dof (ElasticProblem block index)
  std::vector<int> node_owner;            // per mesh node
  std::vector<int> element_owner;         // per element
};
DofPartition partitionDofs(const Mesh& mesh, const std::vector<char>& dof_kinds,
                           const std::vector<int>& block_index, int ranks);

// The two PETSc paths ([fe] solver = "cg_amg" and "mumps", registered in
// distributed_problem.cpp) share the distributed system and differ in its KSP.
enum class PetscSolve { kCgAmg, kMumps };

class DistributedSystem : public LinearSystem {
 public:
  // Partitions the dofs of `problem` over PETSC_COMM_WORLD (collective).
  // cg_tolerance: [fe] cg_tolerance, for kCgAmg.
  DistributedSystem(const ElasticProblem& problem, PetscSolve solve, double cg_tolerance);
  ~DistributedSystem() override;
  // K_FF, K_FC and f_F − K_FD g from this rank's elements (collective).
  void assemble() override;
  // The preconditioner or factorization, once for every later solve (collective).
  void setUp() override;
  bool isSetUp() const override;
  // u_F, in the problem's free-dof order and on every rank, for each column
  // of `controls` (the same on every rank). Collective.
  Eigen::MatrixXd solveFree(const Eigen::MatrixXd& controls) const override;
  // K_CF K_FF⁻¹ w_F on every rank, for w_F the same on every rank. Collective.
  Eigen::VectorXd controlAdjoint(const Eigen::VectorXd& w_free) const override;
  bool distributed() const override { return true; }
  bool ownsElement(size_t element) const override;
  // cg_iterations of the last solve (CG only).
  SolverDiagnostics diagnostics() const override;

  const DofPartition& partition() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace obm::fe
