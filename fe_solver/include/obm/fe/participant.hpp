#pragma once
// The FE solver as a coupling participant. Role kLocal (default, reads [fe]):
// controls ν_l are the three displacement components at the nodes of Γ_c;
// d_l = S_l u_l(ν_l) at the overlap cloud it receives (paper eq. 12).
// Role kNonlocal (reads [participant], `fe_solver serve SCENE --role nonlocal`):
// an FE model in the place of the PD solver ("swap the binary", docs/design.md §1). It
// announces the overlap cloud = the nodes of its mesh selected by
// [participant.overlap] where, weights = lumped nodal volumes; forward returns
// its nodal displacements there (S_n is a node selection), the controls are its
// Γ_c nodes, and the adjoint is the same formula as the local side's.
//
// Collective under MPI (a PETSc solver in [fe] solver): every rank constructs
// it and calls every method in the same order with the same arguments (as
// obm/ranks.hpp's participantMain does). Every rank returns the same values;
// only rank 0 writes files.
#include <filesystem>
#include <memory>

#include "obm/fe/locator.hpp"
#include "obm/fe/problem.hpp"
#include "obm/participant.hpp"

namespace obm::fe {

class FeParticipant : public sdk::Participant {
 public:
  // Set-up: reads the scene, meshes, assembles and factorizes (once). With
  // context.check_only it stops before assembling: describe() and
  // receiveOverlapCloud() work (the check of a scene), forward() does not.
  FeParticipant(scene::Scene& scene, const sdk::RunContext& context, FeRole role = FeRole::kLocal);

  sdk::Description describe() override;
  void receiveOverlapCloud(const sdk::OverlapCloud& cloud) override;
  sdk::ForwardResult forward(const std::vector<double>& controls) override;
  // One block solve with the factor for all vectors.
  std::vector<sdk::ForwardResult> forwardBatch(const std::vector<std::vector<double>>& controls) override;
  std::vector<double> adjoint(const std::vector<double>& seed) override;
  // The field of the last forward() at `points`, by the elements' shape functions.
  std::vector<double> evaluate(const std::vector<double>& points) override;
  void finalize(const std::vector<double>& optimal_controls) override;

  ElasticProblem& problem() { return *problem_; }
  // Errors against [exact] u (paper eq. 13 and the volume-weighted norm, docs/design.md §2).
  sdk::Diagnostics errorDiagnostics(const Eigen::VectorXd& u) const;

 private:
  void requireCloud(const char* call) const;
  sdk::ForwardResult resultFor(const Eigen::VectorXd& u);  // overlap values and diagnostics of u
  void buildSelection(const SparseMatrix& S);  // s3_ = S ⊗ I_3
  std::string outputPrefix() const;             // "fe" or "fe_nonlocal"

  std::unique_ptr<ElasticProblem> problem_;
  std::filesystem::path run_dir_;
  std::unique_ptr<PointLocator> locator_;
  SparseMatrix s3_;  // S_l ⊗ I_3: 3 N_o × 3 N_l
  Eigen::VectorXd last_u_;  // nodal field of the last forward()
  std::vector<double> evaluated_points_;  // the points of the last evaluate(), and their operator
  SparseMatrix evaluation_;
  bool has_cloud_ = false;
  std::vector<double> volumes_;
  Eigen::VectorXd exact_nodal_;  // [exact] u at the nodes, when given
  FeRole role_ = FeRole::kLocal;
  sdk::OverlapCloud own_cloud_;  // nonlocal role: the cloud it announces
};

// "local" or "nonlocal", as in the run folder's resolved_fe_solver_<role>.toml.
const char* roleName(FeRole role);

// `fe_solver standalone`: solves with the controls the scene gives, writes
// outputs and the resolved scene.
void runStandalone(const std::filesystem::path& scene_file, const std::filesystem::path& run_dir,
                   FeRole role = FeRole::kLocal);

}  // namespace obm::fe
