#pragma once
// The local problem of the coupling (paper eq. 8, right): Navier–Cauchy (eq. 7)
// on Ω_l with Dirichlet data on Γ_D, tractions on Neumann faces, body force,
// and the controls ν_l on the nodes of Γ_c. Dofs split into free F, data D
// and controls C (docs/design.md §2):
//     K_FF u_F = f_F − K_FD g − K_FC ν_l
// K_FF is factorized (or preconditioned) once and reused by every solve and
// adjoint, by the path [fe] solver names (linear_solver.hpp): serially with
// CHOLMOD (the default), or distributed over the MPI ranks with PETSc
// ("cg_amg" or "mumps", docs/parallel.md).
#include <Eigen/Sparse>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "obm/expression.hpp"
#include "obm/fe/linear_solver.hpp"
#include "obm/fe/mesh.hpp"
#include "obm/material.hpp"
#include "obm/scene.hpp"

namespace obm::fe {

// Which side of the coupling this FE model plays. The local side reads [fe];
// the nonlocal side (an FE model standing in for the PD solver, "swap the
// binary", docs/design.md §1) reads [participant] (the section of a swapped-in
// program, accepted by the coordinator in place of [pd]): the same keys as
// [fe] plus [participant.overlap] where = {...}, the nodes of its mesh in Ω_o,
// announced as the overlap cloud.
enum class FeRole { kLocal, kNonlocal };

class ElasticProblem {
 public:
  // Reads [material], [fe] and [exact] (u, body_force) of the scene, meshes
  // and validates everything a solve needs (keys, expressions, mesh, regions,
  // rigid motions). With check_only that is all it is for: assemble() and
  // factorize() refuse to run. The [fe] solver is one of `solvers`.
  ElasticProblem(scene::Scene& scene, const std::filesystem::path& scene_dir, bool check_only = false,
                 FeRole role = FeRole::kLocal,
                 const LinearSolverRegistry& solvers = LinearSolverRegistry::global());
  ~ElasticProblem();

  void assemble();
  void factorize();
  const std::string& linearSolverName() const { return solver_.kind->name; }
  // Whether this rank assembles (and evaluates in) element e: every element
  // in a serial run, this rank's share in a distributed one.
  bool ownsElement(size_t element) const { return !system_ || system_->ownsElement(element); }
  bool isDistributed() const { return system_ && system_->distributed(); }
  // What the solver path reports of its last solve (after factorize()).
  SolverDiagnostics solverDiagnostics() const { return system_ ? system_->diagnostics() : SolverDiagnostics(); }
  // Full nodal displacement (3 per node, node-major) for the controls ν_l.
  Eigen::VectorXd solve(const Eigen::VectorXd& controls) const;
  // solve() for the columns of `controls`, as one block of right-hand sides.
  std::vector<Eigen::VectorXd> solveMany(const Eigen::MatrixXd& controls) const;
  // For d = S u(ν): (∂d/∂ν)ᵀ s = S_Cᵀ s − K_CF K_FF⁻¹ S_Fᵀ s, given w = Sᵀ s (3 per node).
  Eigen::VectorXd adjoint(const Eigen::VectorXd& w) const;

  const Mesh& mesh() const { return mesh_; }
  const Material& material() const { return material_; }
  size_t controlCount() const { return 3 * control_nodes_.size(); }
  size_t freeDofCount() const { return free_dofs_.size(); }
  const std::vector<int>& controlNodes() const { return control_nodes_; }
  // Nonlocal role only: the nodes selected by [participant.overlap] where (sorted).
  const std::vector<int>& overlapNodes() const { return overlap_nodes_; }
  FeRole role() const { return role_; }
  // Controls given by the scene for a standalone run: [fe.control].value, else
  // [exact].u, else zero.
  Eigen::VectorXd sceneControls() const;
  bool hasExact() const { return exact_u_.has_value(); }
  Eigen::VectorXd exactNodal() const;
  double locateTolerance() const { return locate_tolerance_; }
  // Per node: bit k set when component k is Dirichlet data; 8 when a control node.
  std::vector<int> nodeTags() const;

  // The dof split, for the distributed assembly: per dof its kind (0 free,
  // 1 Dirichlet, 2 control) and its index in its block; the Dirichlet data g.
  enum DofKind : char { kFree = 0, kData = 1, kControl = 2 };
  const std::vector<char>& dofKinds() const { return kind_; }
  const std::vector<int>& blockIndex() const { return block_index_; }
  const std::vector<int>& freeDofs() const { return free_dofs_; }
  const std::vector<int>& dataDofs() const { return data_dofs_; }
  const Eigen::VectorXd& dataValues() const { return data_values_; }

  // The element loop of every assembly, serial or distributed. For each
  // element e with owns_element(e): its global dofs (3 per node, node-major),
  // its stiffness Ke (n × n, symmetric) and its body-force load (nullptr when
  // there is no body force); then for each traction face of an owned element,
  // its dofs and load.
  using ElementVisitor = std::function<void(const int* dofs, int n, const double* Ke, const double* load)>;
  using LoadVisitor = std::function<void(const int* dofs, int n, const double* load)>;
  void forEachElementSystem(const std::function<bool(size_t)>& owns_element, const ElementVisitor& element,
                            const LoadVisitor& traction) const;

 private:
  void checkRigidModes() const;
  // u_F (columns) for the controls (columns), by the solver path.
  Eigen::MatrixXd freeSolution(const Eigen::MatrixXd& controls) const;
  Eigen::VectorXd fullField(const Eigen::MatrixXd& u_free, const Eigen::MatrixXd& controls, Eigen::Index column) const;

  Mesh mesh_;
  Material material_;
  std::optional<VectorExpression> exact_u_, body_force_, control_value_;
  struct Traction {
    std::vector<int> faces;
    VectorExpression value;
  };
  std::vector<Traction> tractions_;
  // Per dof: 0 free, 1 Dirichlet, 2 control; block index of the dof.
  std::vector<char> kind_;
  std::vector<int> block_index_;
  std::vector<int> free_dofs_, data_dofs_, control_dofs_;
  std::vector<int> control_nodes_;
  std::vector<int> overlap_nodes_;
  FeRole role_ = FeRole::kLocal;
  bool check_only_ = false;
  Eigen::VectorXd data_values_;
  double locate_tolerance_ = 1e-6;

  LinearSolverChoice solver_;              // [fe] solver and its options
  std::unique_ptr<LinearSystem> system_;  // from assemble()
};

}  // namespace obm::fe
