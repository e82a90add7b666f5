// pd_solver: the peridynamic (linearized LPS, paper eq. 2–5, DESIGN §2) side of
// the optimization-based PD–FEM coupling. It solves
//   −L_LPS[u](x) = b(x) in ω,   u = g in η_D,   u = ν_n in η_c      (paper eq. 8)
// on material points of a regular lattice, with families within the horizon δ,
// bonds crossing prenotch rectangles omitted, and K_FF factorized once.
//
// Usage:
//   pd_solver standalone SCENE [--run-dir D] [--constraints FILE]
//                              [--constraint-mode displacement|force]
//       Pure PD run: η_D from the scene's dirichlet regions; η_c from FILE (a
//       pd_constraints.csv of a coupled run: displacements as Dirichlet data,
//       or force densities applied as body force there) or from [exact] u.
//   pd_solver check SCENE            validate the scene, allocate nothing big
//   pd_solver serve SCENE [...]      take part in a coupled run (participant SDK)
// Outputs (run dir): pd_solution.h5 + pd_solution.xdmf (ParaView), pd_constraints.csv.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>

#include "obm/errors.hpp"
#include "obm/participant.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/output.hpp"
#include "pd_participant.hpp"

namespace {

int standalone(int argc, char** argv) {
  // 1. Options.
  if (argc < 3) throw obm::ConfigError("usage: pd_solver standalone SCENE [--run-dir D] "
                                       "[--constraints FILE] [--constraint-mode displacement|force]");
  const std::filesystem::path scene_file = argv[2];
  std::filesystem::path run_dir = ".";
  std::string constraints_file, constraint_mode;
  for (int k = 3; k < argc; ++k) {
    const std::string flag = argv[k];
    if (k + 1 >= argc) throw obm::ConfigError("option " + flag + " needs a value");
    const std::string value = argv[++k];
    if (flag == "--run-dir") run_dir = value;
    else if (flag == "--constraints") constraints_file = value;
    else if (flag == "--constraint-mode") constraint_mode = value;
    else throw obm::ConfigError("unknown option " + flag);
  }
  const auto start = std::chrono::steady_clock::now();
  // 2. Scene and discretization.
  auto scene = obm::scene::Scene::load(scene_file);
  scene.checkTopLevel();
  auto discretization = obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone);
  if (constraints_file.empty()) constraints_file = discretization.settings.constraints_file;
  auto mode = discretization.settings.constraint_mode;
  if (!constraint_mode.empty()) {
    if (constraint_mode != "displacement" && constraint_mode != "force")
      throw obm::ConfigError("--constraint-mode must be displacement or force, not " + constraint_mode);
    mode = constraint_mode == "force" ? obm::pd::ConstraintMode::kForce
                                      : obm::pd::ConstraintMode::kDisplacement;
  }
  // 3. Volume constraints in η_c.
  std::vector<double> nu;
  bool nu_from_file = false;
  if (!constraints_file.empty()) {
    const auto constraints = obm::pd::readConstraints(constraints_file);
    nu = obm::pd::applyConstraints(discretization, constraints, mode, constraints_file);
    // Force mode keeps displacements where pd.force_where does not hold.
    nu_from_file = true;
    const bool force = mode == obm::pd::ConstraintMode::kForce;
    std::cout << "pd_solver: loaded " << constraints.x.size() << " volume constraints from "
              << constraints_file << ": " << nu.size() / 3 << " points as displacements"
              << (force ? ", the others of η_c as force densities (pd.force_where = " +
                              discretization.settings.force_where + ")"
                        : std::string())
              << "\n";
  }
  // Fail before the expensive part when η_c has no values at all.
  if (!nu_from_file && !discretization.points.has_exact &&
      discretization.points.count(obm::pd::Region::kControl) > 0)
    throw obm::ConfigError(scene_file.string() +
                           ": pd.regions: the control region η_c needs values in a standalone run: "
                           "give --constraints FILE (or pd.constraints_file) or an [exact] u");
  // 4. Families, assembly, factorization.
  obm::pd::NonlocalProblem problem(std::move(discretization), &std::cout);
  problem.run();
  if (!nu_from_file && problem.controlCount() > 0) nu = problem.exactControls();
  // 5. Solve and write.
  const Eigen::VectorXd u = problem.solve(nu);
  std::filesystem::create_directories(run_dir);
  scene.writeResolved(run_dir / "resolved_pd_solver.toml");
  obm::pd::writeOutputs(run_dir, problem, u);
  std::cout << "pd_solver: standalone run done in "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
            << " s" << std::endl;
  return 0;
}

std::unique_ptr<obm::sdk::Participant> makeParticipant(obm::scene::Scene& scene,
                                                       const obm::sdk::RunContext& context) {
  // check: points and regions are validated (cheap), families are not built.
  // A scene of mode "nonlocal" is a standalone run: checked as one, since it
  // has no overlap to couple (scripts/obm check of configs/pd_whole_bar.toml).
  if (context.check_only && scene.hasSection("scene")) {
    auto head = scene.requireSection("scene");
    if (head.has("mode") && head.text("mode") == "nonlocal") {
      obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone);
      return nullptr;
    }
  }
  auto discretization = obm::pd::readDiscretization(scene, obm::pd::RunMode::kCoupled);
  if (context.check_only) return nullptr;
  auto problem = std::make_unique<obm::pd::NonlocalProblem>(std::move(discretization), &std::cout);
  problem->run();
  return std::make_unique<obm::pd::PdParticipant>(std::move(problem), context.run_dir);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "standalone") {
    try {
      return standalone(argc, argv);
    } catch (const std::exception& e) {
      std::cerr << "pd_solver: " << e.what() << std::endl;
      return obm::exitCodeFor(e);
    }
  }
  return obm::sdk::participantMain(argc, argv, "pd_solver", makeParticipant);
}
