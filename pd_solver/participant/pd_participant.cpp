#include "pd_participant.hpp"

#include <cmath>

#include "obm/numbers.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/pd/output.hpp"
#include "obm/timing.hpp"

namespace obm::pd {

PdParticipant::PdParticipant(std::unique_ptr<NonlocalProblem> problem, std::filesystem::path run_dir)
    : problem_(std::move(problem)), run_dir_(std::move(run_dir)) {}

sdk::Description PdParticipant::describe() {
  sdk::Description d;
  d.role = sdk::Role::kNonlocal;
  d.name = "pd_solver";
  d.version = OBM_VERSION;  // the project's (CMakeLists.txt)
  d.control_count = problem_->controlCount();
  d.has_adjoint = true;
  for (size_t i : problem_->overlapPoints()) {
    for (int c = 0; c < 3; ++c) d.cloud.coordinates.push_back(problem_->points().x[i][c]);
    d.cloud.weights.push_back(problem_->points().volume[i]);  // Ṽ_i = V_i (paper eq. 12)
  }
  for (size_t i : problem_->controlPoints()) {
    for (int c = 0; c < 3; ++c) d.control_sites.coordinates.push_back(problem_->points().x[i][c]);
    d.control_sites.weights.push_back(problem_->points().volume[i]);
  }
  d.can_evaluate = true;
  return d;
}

sdk::ForwardResult PdParticipant::forward(const std::vector<double>& controls) {
  last_u_ = problem_->solve(controls);
  return resultFor(last_u_);
}

std::vector<sdk::ForwardResult> PdParticipant::forwardBatch(const std::vector<std::vector<double>>& controls) {
  std::vector<sdk::ForwardResult> results;
  for (const Eigen::VectorXd& u : problem_->solveMany(controls)) {
    results.push_back(resultFor(u));
    last_u_ = u;
  }
  return results;
}

sdk::ForwardResult PdParticipant::resultFor(const Eigen::VectorXd& u) {
  sdk::ForwardResult result;
  result.overlap_values = problem_->overlapValues(u);
  for (auto& [name, value] : problem_->errors(u)) result.diagnostics.emplace_back(name, value);
  if (problem_->lastIterations() > 0)
    result.diagnostics.emplace_back("cg_iterations", double(problem_->lastIterations()));
  if (problem_->rcondEstimate() > 0)
    result.diagnostics.emplace_back("rcond_estimate", problem_->rcondEstimate());
  if (problem_->conditionEstimate() > 0)
    result.diagnostics.emplace_back("condition_estimate", problem_->conditionEstimate());
  return result;
}

std::vector<double> PdParticipant::adjoint(const std::vector<double>& seed) {
  return problem_->adjoint(seed);
}

std::vector<double> PdParticipant::evaluate(const std::vector<double>& points) {
  if (last_u_.size() == 0) throw ProtocolError("evaluate() before any forward(): there is no field yet");
  if (!evaluator_) {
    const auto& settings = problem_->discretization().settings;
    // Mesh points have no lattice spacing: the typical distance from the volumes.
    double spacing = settings.spacing;
    if (!(spacing > 0)) {
      double volume = 0;
      for (double v : problem_->points().volume) volume += v;
      spacing = std::cbrt(volume / static_cast<double>(problem_->points().size()));
    }
    evaluator_ = std::make_unique<FieldEvaluator>(problem_->points(), spacing, settings.bond_filters);
  }
  return evaluator_->evaluate(last_u_, points);
}

void PdParticipant::finalize(const std::vector<double>& optimal_controls) {
  problem_->relaxTolerance(0);  // the outputs are solved to pd.cg_tolerance, whatever the run asked before
  writeOutputs(run_dir_, *problem_, problem_->solve(optimal_controls));
}

double PdParticipant::setSolveTolerance(double solve_tolerance) {
  const double applied = problem_->relaxTolerance(solve_tolerance);
  obm::log::debug() << "solves now stop at relative residual "
                    << (applied > 0 ? std::to_string(applied) : "pd.cg_tolerance");
  return applied;
}

void writeOutputs(const std::filesystem::path& run_dir, const NonlocalProblem& problem,
                  const Eigen::VectorXd& u) {
  writeSolution(run_dir, "pd_solution", problem, u);
  if (!problem.controlPoints().empty()) writeConstraints(run_dir / "pd_constraints.csv", problem, u);
  if (!problem.writesFiles()) return;  // under MPI rank 0 reports for all
  obm::log::info() << "wrote " << (run_dir / "pd_solution.h5").string() << ", pd_solution.xdmf"
                   << (problem.controlPoints().empty() ? "" : ", pd_constraints.csv");
  for (auto& [name, value] : problem.errors(u)) obm::log::info() << name << " = " << value;
  double max_u = 0;
  for (size_t i = 0; i < problem.points().size(); ++i) max_u = std::max(max_u, u.segment<3>(3 * i).norm());
  obm::log::info() << "max |u| = " << max_u << ", peak memory " << peakMemoryBytes() / kBytesPerMiB << " MiB";
}

}  // namespace obm::pd
