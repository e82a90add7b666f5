#pragma once
// The local role of the coupling played by CalculiX's unmodified ccx. The
// scene's FE problem is read by fe_core (mesh, regions, Dirichlet data, Γ_c,
// loads, the point locator); every solve is a ccx run on an input deck this
// participant writes, and the field is read back from ccx's .dat file:
//   forward: one run, one *STEP per control vector, the controls on Γ_c as
//            prescribed displacements;
//   adjoint: one run, one *STEP per seed, the seed as nodal loads on the free
//            dofs and every Dirichlet dof held at zero; the gradient is the
//            seed on Γ_c minus the forces ccx reports there
//            (docs/design.md §2.8.1).
// Scene section [calculix]: executable (default "ccx"), timeout (s, default 600).
#include <Eigen/Sparse>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ccx_process.hpp"
#include "deck.hpp"
#include "obm/fe/locator.hpp"
#include "obm/fe/problem.hpp"
#include "obm/participant.hpp"

namespace obm::calculix {

class CalculixParticipant : public sdk::Participant {
 public:
  CalculixParticipant(scene::Scene& scene, const sdk::RunContext& context);

  sdk::Description describe() override;
  void receiveOverlapCloud(const sdk::OverlapCloud& cloud) override;
  sdk::ForwardResult forward(const std::vector<double>& controls) override;
  std::vector<sdk::ForwardResult> forwardBatch(const std::vector<std::vector<double>>& controls) override;
  std::vector<double> adjoint(const std::vector<double>& seed) override;
  std::vector<std::vector<double>> adjointBatch(const std::vector<std::vector<double>>& seeds) override;
  std::vector<double> evaluate(const std::vector<double>& points) override;
  void finalize(const std::vector<double>& optimal_controls) override;

  // For tests and the log: how many ccx runs so far, and their wall time.
  size_t ccxRuns() const { return forward_runs_ + adjoint_runs_; }
  double ccxSeconds() const { return ccx_seconds_; }
  const fe::ElasticProblem& problem() const { return *problem_; }
  // The full nodal field (3 per node) of the last forward.
  const Eigen::VectorXd& lastField() const { return last_u_; }
  const std::filesystem::path& workFolder() const { return work_folder_; }

 private:
  void requireCloud(const char* call) const;
  // One ccx run: writes <job>.inp with `steps`, runs it, counts it.
  void runJob(const std::string& job, const std::vector<Step>& steps, Printed printed, const std::string& what);
  // The nodal fields (3 per node) for the control vectors, by one ccx run.
  std::vector<Eigen::VectorXd> solveFields(const std::vector<std::vector<double>>& controls);
  sdk::Diagnostics runDiagnostics() const;

  std::unique_ptr<fe::ElasticProblem> problem_;  // built to be checked only: it never factorizes
  DeckModel model_;
  CcxSettings ccx_;
  std::filesystem::path work_folder_;  // RUN_DIR/calculix: the decks and ccx's files
  std::filesystem::path run_dir_;
  std::vector<DofValue> loads_;        // f on the free dofs (tractions, body force), by fe_core
  std::vector<double> volumes_;
  std::unique_ptr<fe::PointLocator> locator_;
  Eigen::SparseMatrix<double> s3_;     // overlap values = s3_ · u
  bool has_cloud_ = false;
  Eigen::VectorXd last_u_;
  std::vector<double> evaluated_points_;
  Eigen::SparseMatrix<double> evaluation_;
  size_t forward_runs_ = 0, adjoint_runs_ = 0, forward_vectors_ = 0, adjoint_seeds_ = 0;
  double ccx_seconds_ = 0;
};

}  // namespace obm::calculix
