#pragma once
// The PD solver as a coupling participant (role kNonlocal, docs/design.md §2–3): it
// owns η_c's controls ν_n and announces the overlap cloud with Ṽ_i = V_i.
#include <filesystem>
#include <memory>

#include "obm/participant.hpp"
#include "obm/pd/field_evaluation.hpp"
#include "obm/pd/nonlocal_problem.hpp"

namespace obm::pd {

class PdParticipant : public sdk::Participant {
 public:
  PdParticipant(std::unique_ptr<NonlocalProblem> problem, std::filesystem::path run_dir);

  sdk::Description describe() override;
  sdk::ForwardResult forward(const std::vector<double>& controls) override;
  // One block solve with the factor for all vectors.
  std::vector<sdk::ForwardResult> forwardBatch(const std::vector<std::vector<double>>& controls) override;
  std::vector<double> adjoint(const std::vector<double>& seed) override;
  // The field of the last forward() at `points`, by a linear moving-least-squares fit.
  std::vector<double> evaluate(const std::vector<double>& points) override;
  // Solves for ν*, writes pd_solution.h5/.xdmf and pd_constraints.csv.
  void finalize(const std::vector<double>& optimal_controls) override;
  double setSolveTolerance(double solve_tolerance) override;

 private:
  sdk::ForwardResult resultFor(const Eigen::VectorXd& u);  // overlap values and diagnostics of u
  std::unique_ptr<NonlocalProblem> problem_;
  std::filesystem::path run_dir_;
  Eigen::VectorXd last_u_;                    // of the last forward()
  std::unique_ptr<FieldEvaluator> evaluator_;  // built at the first evaluate()
};

// What `pd_solver standalone` and finalize() write; prints a short summary.
void writeOutputs(const std::filesystem::path& run_dir, const NonlocalProblem& problem,
                  const Eigen::VectorXd& u);

}  // namespace obm::pd
