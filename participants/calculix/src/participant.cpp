#include "participant.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/fe/output.hpp"
#include "obm/log.hpp"
#include "results.hpp"

namespace obm::calculix {
namespace {

std::filesystem::path sceneDir(const std::filesystem::path& scene_file) {
  std::filesystem::path dir = scene_file.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

std::string seconds(double s) {
  std::ostringstream out;
  out.precision(3);
  out << s << " s";
  return out.str();
}

}  // namespace

CalculixParticipant::CalculixParticipant(scene::Scene& scene, const sdk::RunContext& context)
    : run_dir_(context.run_dir) {
  if (context.role && *context.role != sdk::Role::kLocal)
    throw ConfigError("ccx_participant plays the local role only (run it with --role local)");
  // [calculix] first: a missing ccx is refused before the mesh is built.
  scene::Table section = scene.sectionOrEmpty("calculix");
  const std::string executable_key = section.location("executable");
  ccx_.executable = resolveExecutable(section.text("executable", "ccx"), sceneDir(context.scene_file),
                                      executable_key);
  ccx_.timeout_seconds = section.positiveNumber("timeout", 600);
  refine_ = section.flag("refine", true);
  section.finish();

  // fe_core reads [material] and [fe] as fe_solver does; built to be checked
  // only, it never assembles or factorizes: the solves are ccx's.
  problem_ = std::make_unique<fe::ElasticProblem>(scene, sceneDir(context.scene_file), /*check_only=*/true,
                                                  fe::FeRole::kLocal);
  const fe::Mesh& mesh = problem_->mesh();
  ccxElementFor(mesh.type);  // refuses an element CalculiX has not, before anything runs
  model_.mesh = &mesh;
  model_.material = problem_->material();
  model_.control_nodes = problem_->controlNodes();
  volumes_ = mesh.lumpedVolumes();
  locator_ = std::make_unique<fe::PointLocator>(mesh);
  work_folder_ = run_dir_ / "calculix";
  obm::log::info() << "CalculiX: " + ccx_.executable.string() + ", decks and results in " + work_folder_.string() +
                          ", time limit per run " + seconds(ccx_.timeout_seconds);
  if (context.check_only) return;

  // The loads of the scene (tractions, body force) as nodal forces on the
  // free dofs, integrated by fe_core with fe_solver's rules. Loads at held
  // dofs would do nothing to the solution: none are applied there.
  Eigen::VectorXd f = Eigen::VectorXd::Zero(3 * static_cast<Eigen::Index>(mesh.nodeCount()));
  problem_->forEachElementSystem(
      [](size_t) { return true; },
      [&f](const int* dofs, int n, const double*, const double* load) {
        if (load)
          for (int i = 0; i < n; ++i) f(dofs[i]) += load[i];
      },
      [&f](const int* dofs, int n, const double* load) {
        for (int i = 0; i < n; ++i) f(dofs[i]) += load[i];
      });
  for (int d : problem_->freeDofs())
    if (f(d) != 0) loads_.push_back({d, f(d)});
  f_ = Eigen::VectorXd::Zero(f.size());
  for (const DofValue& load : loads_) f_(load.dof) = load.value;
  std::filesystem::create_directories(work_folder_);
  obm::log::info() << "CalculiX element " + ccxElementFor(mesh.type).type + "; " + std::to_string(loads_.size()) +
                          " loaded free dofs; forward solves " +
                          (refine_ ? "refined (3 ccx runs per batch)" : "as printed (7 digits, 1 ccx run per batch)");
}

sdk::Description CalculixParticipant::describe() {
  sdk::Description d;
  d.role = sdk::Role::kLocal;
  d.name = "ccx_participant (CalculiX " + ccx_.executable.string() + ")";
  d.version = OBM_VERSION;
  d.control_count = problem_->controlCount();
  d.has_adjoint = true;
  // The control sites and their measures as fe_solver announces them (the
  // lumped volumes of the Γ_c nodes), so that both runs weigh them alike.
  for (int node : problem_->controlNodes()) {
    const auto& p = problem_->mesh().nodes[node];
    d.control_sites.coordinates.insert(d.control_sites.coordinates.end(), {p[0], p[1], p[2]});
    d.control_sites.weights.push_back(volumes_[node]);
  }
  d.can_evaluate = true;
  return d;
}

void CalculixParticipant::receiveOverlapCloud(const sdk::OverlapCloud& cloud) {
  if (cloud.coordinates.size() != 3 * cloud.size())
    throw ProtocolError("overlap cloud: " + std::to_string(cloud.coordinates.size()) + " coordinates for " +
                        std::to_string(cloud.size()) + " points");
  // d = S u with S(i, a) = φ_a(x_i), the element's own shape functions
  // (fe_core's locator), once per component.
  const Eigen::SparseMatrix<double> S = locator_->evaluationOperator(cloud.coordinates, problem_->locateTolerance());
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < S.outerSize(); ++i)
    for (Eigen::SparseMatrix<double>::InnerIterator it(S, i); it; ++it)
      for (int k = 0; k < 3; ++k) t.emplace_back(3 * it.row() + k, 3 * it.col() + k, it.value());
  s3_.resize(3 * S.rows(), 3 * S.cols());
  s3_.setFromTriplets(t.begin(), t.end());
  has_cloud_ = true;
  obm::log::info() << "overlap cloud: " + std::to_string(cloud.size()) + " points located in the mesh";
}

void CalculixParticipant::requireCloud(const char* call) const {
  if (!has_cloud_)
    throw ProtocolError(std::string(call) + "() needs the overlap cloud: receiveOverlapCloud() has to be called first");
}

void CalculixParticipant::runJob(const std::string& job, const std::vector<Step>& steps, Printed printed,
                                 const std::string& what) {
  const std::filesystem::path deck = work_folder_ / (job + ".inp");
  {
    std::ofstream out(deck);
    if (!out) throw Error("cannot write the CalculiX deck " + deck.string());
    writeDeck(out, model_, steps, printed, "ccx_participant: " + what);
    if (!out) throw Error("cannot write the CalculiX deck " + deck.string());
  }
  // The .dat of an earlier run must not pass for this one's.
  std::filesystem::remove(work_folder_ / (job + ".dat"));
  const CcxRun run = runCcx(ccx_, work_folder_, job);
  ccx_seconds_ += run.seconds;
  (job == "forward" ? forward_runs_ : job == "adjoint" ? adjoint_runs_ : refinement_runs_) += 1;
  for (const std::string& warning : run.warnings) {
    // The residual run holds every dof on purpose: it asks for K u1 only.
    if (job == "residual" && warning.find("no degrees of freedom") != std::string::npos) continue;
    obm::log::warning() << "ccx (" + job + ".inp): " + warning;
  }
  obm::log::info() << "ccx run " + std::to_string(ccxRuns()) + " (" + what + ", " + std::to_string(steps.size()) +
                          " step" + (steps.size() == 1 ? "" : "s") + "): " + seconds(run.seconds);
}

std::vector<Eigen::VectorXd> CalculixParticipant::solveFields(const std::vector<std::vector<double>>& controls) {
  const std::vector<int>& kinds_index = problem_->blockIndex();
  const auto& kinds = problem_->dofKinds();
  const std::vector<int>& data = problem_->dataDofs();
  const Eigen::VectorXd& g = problem_->dataValues();
  std::vector<Step> steps;
  for (const std::vector<double>& nu : controls) {
    if (nu.size() != problem_->controlCount())
      throw ProtocolError("expected " + std::to_string(problem_->controlCount()) + " local controls, got " +
                          std::to_string(nu.size()));
    Step step;
    for (size_t j = 0; j < data.size(); ++j) step.held.push_back({data[j], g(static_cast<Eigen::Index>(j))});
    for (size_t d = 0; d < kinds.size(); ++d)
      if (kinds[d] == fe::ElasticProblem::kControl) step.held.push_back({static_cast<int>(d), nu[kinds_index[d]]});
    step.loads = loads_;
    steps.push_back(std::move(step));
  }
  runJob("forward", steps, Printed::kDisplacements, "forward");
  forward_vectors_ += controls.size();
  std::vector<Eigen::VectorXd> fields = readAllNodes("forward", "displacements", steps.size());
  for (size_t v = 0; v < fields.size(); ++v)
    // The held dofs are known to every digit; ccx prints them to 7.
    for (const DofValue& held : steps[v].held) fields[v](held.dof) = held.value;
  if (refine_) refine(fields);
  return fields;
}

std::vector<Eigen::VectorXd> CalculixParticipant::readAllNodes(const std::string& job, const std::string& what,
                                                               size_t steps) const {
  std::vector<int> all(problem_->mesh().nodeCount());
  for (size_t a = 0; a < all.size(); ++a) all[a] = static_cast<int>(a);
  std::vector<Eigen::VectorXd> fields;
  for (const std::vector<double>& block : readNodeBlocks(work_folder_ / (job + ".dat"), what, kAllNodes, all, steps))
    fields.push_back(Eigen::Map<const Eigen::VectorXd>(block.data(), static_cast<Eigen::Index>(block.size())));
  return fields;
}

void CalculixParticipant::refine(std::vector<Eigen::VectorXd>& fields) {
  const auto& kinds = problem_->dofKinds();
  // The nodal forces of the printed fields: every dof held at u1.
  std::vector<Step> held_at_u1(fields.size());
  for (size_t v = 0; v < fields.size(); ++v)
    for (size_t d = 0; d < kinds.size(); ++d)
      held_at_u1[v].held.push_back({static_cast<int>(d), fields[v](static_cast<Eigen::Index>(d))});
  runJob("residual", held_at_u1, Printed::kNodalForces, "refinement: K u1 of the printed fields");
  const std::vector<Eigen::VectorXd> forces = readAllNodes("residual", "forces", fields.size());
  // The correction: K_FF e_F = f_F − (K u1)_F with every held dof at zero.
  std::vector<Step> corrections(fields.size());
  for (size_t v = 0; v < fields.size(); ++v)
    for (size_t d = 0; d < kinds.size(); ++d) {
      const auto i = static_cast<Eigen::Index>(d);
      if (kinds[d] != fe::ElasticProblem::kFree) {
        corrections[v].held.push_back({static_cast<int>(d), 0.0});
      } else if (const double residual = f_(i) - forces[v](i); residual != 0) {
        corrections[v].loads.push_back({static_cast<int>(d), residual});
      }
    }
  runJob("correction", corrections, Printed::kDisplacements, "refinement: the correction for the residuals");
  const std::vector<Eigen::VectorXd> e = readAllNodes("correction", "displacements", fields.size());
  last_correction_ = 0;
  for (size_t v = 0; v < fields.size(); ++v) {
    double size = fields[v].cwiseAbs().maxCoeff(), change = 0;
    for (int d : problem_->freeDofs()) {
      fields[v](d) += e[v](d);
      change = std::max(change, std::abs(e[v](d)));
    }
    if (size > 0) last_correction_ = std::max(last_correction_, change / size);
  }
}

sdk::Diagnostics CalculixParticipant::runDiagnostics() const {
  sdk::Diagnostics diagnostics = {{"ccx_runs", static_cast<double>(ccxRuns())}, {"ccx_seconds", ccx_seconds_}};
  if (refine_) diagnostics.emplace_back("ccx_correction_relative", last_correction_);
  return diagnostics;
}

sdk::ForwardResult CalculixParticipant::forward(const std::vector<double>& controls) {
  return forwardBatch({controls}).front();
}

std::vector<sdk::ForwardResult> CalculixParticipant::forwardBatch(const std::vector<std::vector<double>>& controls) {
  requireCloud("forward");
  std::vector<sdk::ForwardResult> results;
  if (controls.empty()) return results;
  for (Eigen::VectorXd& u : solveFields(controls)) {
    const Eigen::VectorXd d = s3_ * u;
    sdk::ForwardResult result;
    result.overlap_values.assign(d.data(), d.data() + d.size());
    result.diagnostics = runDiagnostics();
    results.push_back(std::move(result));
    last_u_ = std::move(u);
  }
  return results;
}

std::vector<double> CalculixParticipant::adjoint(const std::vector<double>& seed) {
  return adjointBatch({seed}).front();
}

std::vector<std::vector<double>> CalculixParticipant::adjointBatch(const std::vector<std::vector<double>>& seeds) {
  requireCloud("adjoint");
  const auto& kinds = problem_->dofKinds();
  const std::vector<int>& index = problem_->blockIndex();
  // (∂d/∂ν)ᵀ s = w_C − K_CF K_FF⁻¹ w_F with w = Sᵀ s (docs/design.md §2.8.1):
  // λ_F = K_FF⁻¹ w_F is ccx's solution for the loads w_F with every
  // Dirichlet dof held at zero, and K_CF λ_F the force it reports at Γ_c.
  std::vector<Eigen::VectorXd> w;
  std::vector<Step> steps;
  for (const std::vector<double>& seed : seeds) {
    if (seed.size() != static_cast<size_t>(s3_.rows()))
      throw ProtocolError("adjoint seed has " + std::to_string(seed.size()) + " entries, expected " +
                          std::to_string(s3_.rows()));
    w.push_back(s3_.transpose() * Eigen::Map<const Eigen::VectorXd>(seed.data(), static_cast<Eigen::Index>(seed.size())));
    Step step;
    for (size_t d = 0; d < kinds.size(); ++d) {
      if (kinds[d] == fe::ElasticProblem::kFree) {
        if (w.back()(static_cast<Eigen::Index>(d)) != 0) step.loads.push_back({static_cast<int>(d), w.back()(static_cast<Eigen::Index>(d))});
      } else {
        step.held.push_back({static_cast<int>(d), 0.0});
      }
    }
    steps.push_back(std::move(step));
  }
  std::vector<std::vector<double>> gradients(seeds.size(), std::vector<double>(problem_->controlCount(), 0.0));
  if (seeds.empty() || problem_->controlCount() == 0) return gradients;
  runJob("adjoint", steps, Printed::kControlForces, "adjoint");
  adjoint_seeds_ += seeds.size();
  const std::vector<int>& nodes = problem_->controlNodes();
  const auto forces = readNodeBlocks(work_folder_ / "adjoint.dat", "forces", kControlNodes, nodes, steps.size());
  for (size_t v = 0; v < seeds.size(); ++v)
    for (size_t j = 0; j < nodes.size(); ++j)
      for (int k = 0; k < 3; ++k) {
        const int dof = 3 * nodes[j] + k;
        gradients[v][index[dof]] = w[v](dof) - forces[v][3 * j + k];
      }
  return gradients;
}

std::vector<double> CalculixParticipant::evaluate(const std::vector<double>& points) {
  if (last_u_.size() == 0) throw ProtocolError("evaluate() before any forward(): there is no field yet");
  // A coupled run asks at the same points (the other side's control sites)
  // again and again: their operator is built once.
  if (points != evaluated_points_) {
    evaluation_ = locator_->evaluationOperator(points, problem_->locateTolerance());
    evaluated_points_ = points;
  }
  std::vector<double> values(points.size(), 0.0);
  for (int i = 0; i < evaluation_.outerSize(); ++i)
    for (Eigen::SparseMatrix<double>::InnerIterator it(evaluation_, i); it; ++it)
      for (int k = 0; k < 3; ++k) values[3 * it.row() + k] += it.value() * last_u_(3 * it.col() + k);
  return values;
}

void CalculixParticipant::finalize(const std::vector<double>& optimal_controls) {
  const Eigen::VectorXd u = solveFields({optimal_controls}).front();
  // The local side's outputs, under the names fe_solver gives them, so that
  // the run's plots and studies read them alike.
  fe::writeSolution(*problem_, u, run_dir_, "fe_solution");
  const std::filesystem::path controls_file = run_dir_ / "fe_controls.csv";
  std::ofstream out(controls_file);
  if (!out) throw Error("cannot write " + controls_file.string());
  out.precision(17);
  out << "node,x,y,z,nu_x,nu_y,nu_z\n";
  const std::vector<int>& index = problem_->blockIndex();
  for (int node : problem_->controlNodes()) {
    const auto& p = problem_->mesh().nodes[node];
    out << node << "," << p[0] << "," << p[1] << "," << p[2];
    for (int k = 0; k < 3; ++k) out << "," << optimal_controls[index[3 * node + k]];
    out << "\n";
  }
  obm::log::info() << "ccx runs: " + std::to_string(ccxRuns()) + " in all: " + std::to_string(forward_runs_) +
                          " forward (" + std::to_string(forward_vectors_) + " control vectors, the final solve included), " +
                          std::to_string(refinement_runs_) + " refining them, " + std::to_string(adjoint_runs_) +
                          " adjoint (" + std::to_string(adjoint_seeds_) + " seeds); " + seconds(ccx_seconds_) +
                          " in ccx";
  obm::log::info() << "wrote " + (run_dir_ / "fe_solution.xdmf").string();
}

}  // namespace obm::calculix
