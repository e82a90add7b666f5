#include "obm/fe/participant.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/support/norms.hpp"
#include "obm/fe/output.hpp"
#include "obm/fe/parallel.hpp"
#include "obm/log.hpp"

namespace obm::fe {
namespace {

std::filesystem::path sceneDir(const std::filesystem::path& scene_file) {
  std::filesystem::path dir = scene_file.parent_path();
  return dir.empty() ? std::filesystem::path(".") : dir;
}

void writeControls(const ElasticProblem& problem, const Eigen::VectorXd& controls,
                   const std::filesystem::path& file) {
  std::ofstream out(file);
  if (!out) throw Error("cannot write " + file.string());
  out.precision(17);
  out << "node,x,y,z,nu_x,nu_y,nu_z\n";
  for (size_t j = 0; j < problem.controlNodes().size(); ++j) {
    const auto& p = problem.mesh().nodes[problem.controlNodes()[j]];
    out << problem.controlNodes()[j] << "," << p[0] << "," << p[1] << "," << p[2] << ","
        << controls(3 * j) << "," << controls(3 * j + 1) << "," << controls(3 * j + 2) << "\n";
  }
}

}  // namespace

FeParticipant::FeParticipant(scene::Scene& scene, const sdk::RunContext& context, FeRole role)
    : problem_(std::make_unique<ElasticProblem>(scene, sceneDir(context.scene_file), context.check_only, role)),
      run_dir_(context.run_dir),
      role_(role) {
  // check stops short of the matrix: the description (volumes, the nonlocal
  // role's cloud) and the locator, which receiveOverlapCloud() needs, are cheap.
  if (!context.check_only) {
    problem_->assemble();
    problem_->factorize();
    if (problem_->hasExact()) exact_nodal_ = problem_->exactNodal();
  }
  volumes_ = problem_->mesh().lumpedVolumes();
  if (role_ == FeRole::kNonlocal) {
    // S_n selects the overlap nodes; the cloud is their coordinates with the
    // lumped nodal volumes as the weights Ṽ_i of J (docs/design.md §2).
    const std::vector<int>& nodes = problem_->overlapNodes();
    std::vector<Eigen::Triplet<double>> t;
    for (size_t i = 0; i < nodes.size(); ++i) {
      t.emplace_back(static_cast<int>(i), nodes[i], 1.0);
      const auto& p = problem_->mesh().nodes[nodes[i]];
      own_cloud_.coordinates.insert(own_cloud_.coordinates.end(), {p[0], p[1], p[2]});
      own_cloud_.weights.push_back(volumes_[nodes[i]]);
    }
    SparseMatrix S(static_cast<int>(nodes.size()), static_cast<int>(problem_->mesh().nodeCount()));
    S.setFromTriplets(t.begin(), t.end());
    buildSelection(S);
  }
  locator_ = std::make_unique<PointLocator>(problem_->mesh());
}

void FeParticipant::buildSelection(const SparseMatrix& S) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(3 * S.nonZeros());
  for (int i = 0; i < S.outerSize(); ++i)
    for (SparseMatrix::InnerIterator it(S, i); it; ++it)
      for (int k = 0; k < 3; ++k) t.emplace_back(3 * it.row() + k, 3 * it.col() + k, it.value());
  s3_.resize(3 * S.rows(), 3 * S.cols());
  s3_.setFromTriplets(t.begin(), t.end());
  has_cloud_ = true;
}

const char* roleName(FeRole role) { return role == FeRole::kNonlocal ? "nonlocal" : "local"; }

std::string FeParticipant::outputPrefix() const { return role_ == FeRole::kNonlocal ? "fe_nonlocal" : "fe"; }

sdk::Description FeParticipant::describe() {
  sdk::Description d;
  d.role = role_ == FeRole::kNonlocal ? sdk::Role::kNonlocal : sdk::Role::kLocal;
  d.name = role_ == FeRole::kNonlocal ? "fe_solver (nonlocal role)" : "fe_solver";
  if (role_ == FeRole::kNonlocal) d.cloud = own_cloud_;
  d.version = OBM_VERSION;  // the project's (CMakeLists.txt)
  d.control_count = problem_->controlCount();
  d.has_adjoint = true;
  // Control sites: the Γ_c nodes; their lumped volume stands for the area
  // they carry (it is area × the local element size, proportional on a mesh
  // that is uniform along Γ_c). Only the relative measures are used.
  for (int node : problem_->controlNodes()) {
    const auto& p = problem_->mesh().nodes[node];
    d.control_sites.coordinates.insert(d.control_sites.coordinates.end(), {p[0], p[1], p[2]});
    d.control_sites.weights.push_back(volumes_[node]);
  }
  d.can_evaluate = true;
  return d;
}

void FeParticipant::receiveOverlapCloud(const sdk::OverlapCloud& cloud) {
  if (role_ == FeRole::kNonlocal)
    throw ProtocolError("fe_solver in the nonlocal role announces the overlap cloud; it cannot receive one");
  if (cloud.coordinates.size() != 3 * cloud.size())
    throw ProtocolError("overlap cloud: " + std::to_string(cloud.coordinates.size()) +
                        " coordinates for " + std::to_string(cloud.size()) + " points");
  buildSelection(locator_->evaluationOperator(cloud.coordinates, problem_->locateTolerance()));
  obm::log::info() << "overlap cloud: " + std::to_string(cloud.size()) + " points located in the mesh";
}

void FeParticipant::requireCloud(const char* call) const {
  if (!has_cloud_)
    throw ProtocolError(std::string(call) + "() needs the overlap cloud: receiveOverlapCloud() has to be called first");
}

sdk::Diagnostics FeParticipant::errorDiagnostics(const Eigen::VectorXd& u) const {
  if (!problem_->hasExact()) return {};
  // Nodal errors against [exact] u, weighted by the lumped nodal volumes.
  return support::errorNorms(u.data(), exact_nodal_.data(), volumes_.data(), volumes_.size());
}

sdk::ForwardResult FeParticipant::forward(const std::vector<double>& controls) {
  requireCloud("forward");
  last_u_ = problem_->solve(Eigen::Map<const Eigen::VectorXd>(controls.data(), controls.size()));
  return resultFor(last_u_);
}

std::vector<sdk::ForwardResult> FeParticipant::forwardBatch(const std::vector<std::vector<double>>& controls) {
  requireCloud("forward");
  Eigen::MatrixXd block(static_cast<Eigen::Index>(problem_->controlCount()), static_cast<Eigen::Index>(controls.size()));
  for (size_t v = 0; v < controls.size(); ++v)
    block.col(static_cast<Eigen::Index>(v)) = Eigen::Map<const Eigen::VectorXd>(controls[v].data(), controls[v].size());
  std::vector<sdk::ForwardResult> results;
  for (Eigen::VectorXd& u : problem_->solveMany(block)) {
    results.push_back(resultFor(u));
    last_u_ = std::move(u);
  }
  return results;
}

sdk::ForwardResult FeParticipant::resultFor(const Eigen::VectorXd& u) {
  Eigen::VectorXd d = s3_ * u;
  sdk::ForwardResult result;
  result.overlap_values.assign(d.data(), d.data() + d.size());
  result.diagnostics = errorDiagnostics(u);
  for (auto& diagnostic : problem_->solverDiagnostics()) result.diagnostics.push_back(std::move(diagnostic));
  return result;
}

std::vector<double> FeParticipant::adjoint(const std::vector<double>& seed) {
  requireCloud("adjoint");
  if (seed.size() != static_cast<size_t>(s3_.rows()))
    throw ProtocolError("adjoint seed has " + std::to_string(seed.size()) + " entries, expected " +
                        std::to_string(s3_.rows()));
  Eigen::VectorXd w = s3_.transpose() * Eigen::Map<const Eigen::VectorXd>(seed.data(), seed.size());
  Eigen::VectorXd g = problem_->adjoint(w);
  return std::vector<double>(g.data(), g.data() + g.size());
}

std::vector<double> FeParticipant::evaluate(const std::vector<double>& points) {
  if (last_u_.size() == 0) throw ProtocolError("evaluate() before any forward(): there is no field yet");
  // Each rank evaluates the points in its own elements; every point lies in
  // exactly one element, so the sum over the ranks adds one value and zeros:
  // the same on every rank, and the same as a serial run.
  // A coupled run asks at the same points (the other side's control sites)
  // again and again: their operator is built once.
  if (points != evaluated_points_) {
    evaluation_ = locator_->evaluationOperator(points, problem_->locateTolerance(),
                                               [this](size_t e) { return problem_->ownsElement(e); });
    evaluated_points_ = points;
  }
  const SparseMatrix& S = evaluation_;
  std::vector<double> values(points.size(), 0.0);
  for (int i = 0; i < S.outerSize(); ++i)
    for (SparseMatrix::InnerIterator it(S, i); it; ++it)
      for (int k = 0; k < 3; ++k) values[3 * it.row() + k] += it.value() * last_u_(3 * it.col() + k);
  if (problem_->isDistributed()) parallel::sumOverRanks(values.data(), static_cast<long long>(values.size()));
  return values;
}

void FeParticipant::finalize(const std::vector<double>& optimal_controls) {
  Eigen::VectorXd nu = Eigen::Map<const Eigen::VectorXd>(optimal_controls.data(), optimal_controls.size());
  Eigen::VectorXd u = problem_->solve(nu);  // collective; then only rank 0 writes
  if (parallel::rank() != 0) return;
  // Both sides of a swap scene (fe_solver twice) write into one run folder.
  const std::string prefix = outputPrefix();
  writeSolution(*problem_, u, run_dir_, prefix + "_solution");
  // A body without Γ_c (a pure-FE scene) has no controls to list.
  if (problem_->controlCount() > 0) writeControls(*problem_, nu, run_dir_ / (prefix + "_controls.csv"));
  for (auto& [name, value] : errorDiagnostics(u)) {
    std::ostringstream out;
    out << name << " = " << value;
    obm::log::info() << out.str();
  }
  obm::log::info() << "wrote " + (run_dir_ / (prefix + "_solution.xdmf")).string();
}

void runStandalone(const std::filesystem::path& scene_file, const std::filesystem::path& run_dir,
                   FeRole role) {
  scene::Scene scene = scene::Scene::load(scene_file);
  scene.checkTopLevel();
  sdk::RunContext context;
  context.scene_file = scene_file;
  context.run_dir = run_dir;
  FeParticipant participant(scene, context, role);
  if (parallel::rank() == 0) {
    std::filesystem::create_directories(run_dir);
    // The name the participant SDK gives it in a coupled run: resolved_<program>_<role>.toml.
    scene.writeResolved(run_dir / ("resolved_fe_solver_" + std::string(roleName(role)) + ".toml"));
  }
  Eigen::VectorXd nu = participant.problem().sceneControls();
  participant.finalize(std::vector<double>(nu.data(), nu.data() + nu.size()));
}

}  // namespace obm::fe
