#pragma once
// The FE solver as a coupling participant (role kLocal): controls ν_l are the
// three displacement components at the nodes of Γ_c; d_l = S_l u_l(ν_l) at the
// overlap cloud (paper eq. 12).
#include <filesystem>
#include <memory>

#include "obm/fe/locator.hpp"
#include "obm/fe/problem.hpp"
#include "obm/participant.hpp"

namespace obm::fe {

class FeParticipant : public sdk::Participant {
 public:
  // Set-up: reads the scene, meshes, assembles and factorizes (once).
  FeParticipant(scene::Scene& scene, const sdk::RunContext& context);

  sdk::Description describe() override;
  void receiveOverlapCloud(const sdk::OverlapCloud& cloud) override;
  sdk::ForwardResult forward(const std::vector<double>& controls) override;
  std::vector<double> adjoint(const std::vector<double>& seed) override;
  void finalize(const std::vector<double>& optimal_controls) override;

  ElasticProblem& problem() { return *problem_; }
  // Errors against [exact] u (paper eq. 13 and the volume-weighted norm, DESIGN §2).
  sdk::Diagnostics errorDiagnostics(const Eigen::VectorXd& u) const;

 private:
  void requireCloud(const char* call) const;

  std::unique_ptr<ElasticProblem> problem_;
  std::filesystem::path run_dir_;
  std::unique_ptr<PointLocator> locator_;
  SparseMatrix s3_;  // S_l ⊗ I_3: 3 N_o × 3 N_l
  bool has_cloud_ = false;
  std::vector<double> volumes_;
  Eigen::VectorXd exact_nodal_;  // [exact] u at the nodes, when given
  std::string resolved_scene_;  // written next to the results (reproducible runs)
};

// `fe_solver standalone`: solves with the controls the scene gives, writes outputs.
void runStandalone(const std::filesystem::path& scene_file, const std::filesystem::path& run_dir);

}  // namespace obm::fe
