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
//            (docs/design.md §2.8.1);
//   refinement of a forward (on by default): ccx prints 7 significant digits,
//            so the printed field u1 is off by up to 5e-7 of itself. One run
//            with every dof held at u1 prints the nodal forces K u1, whose
//            free part is small where nothing is loaded and printed to 7
//            digits of itself; the residual f_F − (K u1)_F loaded on the free
//            dofs, every held dof at zero, gives the correction e (a third
//            run), and u1 + e carries about 13 digits where no load acts.
// Scene section [calculix]: executable (default "ccx"), timeout (s, default
// 600), refine (default true).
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
  size_t ccxRuns() const { return forward_runs_ + refinement_runs_ + adjoint_runs_; }
  double ccxSeconds() const { return ccx_seconds_; }
  const fe::ElasticProblem& problem() const { return *problem_; }
  // The full nodal field (3 per node) of the last forward.
  const Eigen::VectorXd& lastField() const { return last_u_; }
  const std::filesystem::path& workFolder() const { return work_folder_; }

 private:
  void requireCloud(const char* call) const;
  // One ccx run: writes <job>.inp with `steps`, runs it, counts it.
  void runJob(const std::string& job, const std::vector<Step>& steps, Printed printed, const std::string& what);
  // The nodal fields (3 per node) for the control vectors: one ccx run,
  // and two more that refine it (refine_).
  std::vector<Eigen::VectorXd> solveFields(const std::vector<std::vector<double>>& controls);
  // u1 + e for each printed field u1 (3 per node, held dofs exact): the
  // residual run and the correction run of the header.
  void refine(std::vector<Eigen::VectorXd>& fields);
  // The .dat blocks of `what` at every node, one 3-per-node vector per step.
  std::vector<Eigen::VectorXd> readAllNodes(const std::string& job, const std::string& what, size_t steps) const;
  sdk::Diagnostics runDiagnostics() const;

  std::unique_ptr<fe::ElasticProblem> problem_;  // built to be checked only: it never factorizes
  DeckModel model_;
  CcxSettings ccx_;
  std::filesystem::path work_folder_;  // RUN_DIR/calculix: the decks and ccx's files
  std::filesystem::path run_dir_;
  std::vector<DofValue> loads_;        // f on the free dofs (tractions, body force), by fe_core
  Eigen::VectorXd f_;                  // the same, 3 per node
  bool refine_ = true;
  std::vector<double> volumes_;
  std::unique_ptr<fe::PointLocator> locator_;
  Eigen::SparseMatrix<double> s3_;     // overlap values = s3_ · u
  bool has_cloud_ = false;
  Eigen::VectorXd last_u_;
  std::vector<double> evaluated_points_;
  Eigen::SparseMatrix<double> evaluation_;
  size_t forward_runs_ = 0, refinement_runs_ = 0, adjoint_runs_ = 0, forward_vectors_ = 0, adjoint_seeds_ = 0;
  double last_correction_ = 0;  // max |e| / max |u1| of the last refined batch
  double ccx_seconds_ = 0;
};

}  // namespace obm::calculix
