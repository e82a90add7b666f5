// pd_solver: the peridynamic (linearized LPS, paper eq. 2–5, docs/design.md §2) side of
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
#include <filesystem>
#include <iostream>
#include <string>

#include "obm/cli.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"
#include "obm/participant.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/output.hpp"
#include "pd_participant.hpp"

namespace {

obm::cli::Parser standaloneCommandLine() {
  obm::cli::Parser parser("pd_solver",
                          "pd_solver standalone SCENE [--run-dir DIR] [--constraints FILE] "
                          "[--constraint-mode displacement|force]");
  parser.command("standalone", {"SCENE"});
  parser.text("--run-dir", "DIR", ".", "where the outputs go");
  parser.text("--constraints", "FILE", "", "volume constraints of η_c (a pd_constraints.csv); default pd.constraints_file");
  obm::cli::Option mode;  // optional, without a default: the scene's pd.constraint_mode then
  mode.name = "--constraint-mode";
  mode.placeholder = "displacement|force";
  mode.choices = {"displacement", "force"};
  mode.help = "how FILE is applied; default pd.constraint_mode";
  parser.option(mode);
  obm::cli::addLogLevelOption(parser);
  return parser;
}

int standalone(int argc, char** argv) {
  // 1. Options.
  const obm::cli::Parser parser = standaloneCommandLine();
  const obm::cli::Parsed options = parser.parse(argc, argv);
  if (options.helpRequested()) {
    std::cout << parser.usage() << std::endl;
    return 0;
  }
  obm::cli::applyLogLevel(options);
  const std::filesystem::path scene_file = options.positional(0);
  const std::filesystem::path run_dir = options.text("--run-dir");
  std::string constraints_file = options.text("--constraints");
  const std::string constraint_mode = options.given("--constraint-mode") ? options.text("--constraint-mode") : "";
  const obm::Stopwatch wall;
  // 2. Scene and discretization.
  auto scene = obm::scene::Scene::load(scene_file);
  scene.checkTopLevel();
  auto discretization = obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone);
  if (constraints_file.empty()) constraints_file = discretization.settings.constraints_file;
  auto mode = discretization.settings.constraint_mode;
  if (!constraint_mode.empty()) {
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
    obm::log::info() << "loaded " << constraints.x.size() << " volume constraints from "
              << constraints_file << ": " << nu.size() / 3 << " points as displacements"
              << (force ? ", the others of η_c as force densities (pd.force_where = " +
                              discretization.settings.force_where + ")"
                        : std::string());
  }
  // Fail before the expensive part when η_c has no values at all.
  if (!nu_from_file && !discretization.points.has_exact &&
      discretization.points.count(obm::pd::Region::kControl) > 0)
    throw obm::ConfigError(scene_file.string() +
                           ": pd.regions: the control region η_c needs values in a standalone run: "
                           "give --constraints FILE (or pd.constraints_file) or an [exact] u");
  // 4. Families, assembly, factorization.
  obm::pd::NonlocalProblem problem(std::move(discretization), &obm::log::stream(obm::log::Level::kInfo));
  problem.run();
  if (!nu_from_file && problem.controlCount() > 0) nu = problem.exactControls();
  // 5. Solve and write.
  const Eigen::VectorXd u = problem.solve(nu);
  std::filesystem::create_directories(run_dir);
  scene.writeResolved(run_dir / "resolved_pd_solver_nonlocal.toml");  // the SDK's name in a coupled run
  obm::pd::writeOutputs(run_dir, problem, u);
  obm::log::info() << "standalone run done in " << wall.seconds() << " s";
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
  auto problem = std::make_unique<obm::pd::NonlocalProblem>(std::move(discretization),
                                                            &obm::log::stream(obm::log::Level::kInfo));
  problem->run();
  return std::make_unique<obm::pd::PdParticipant>(std::move(problem), context.run_dir);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "standalone") {
    obm::log::setProgram("pd_solver");
    try {
      return standalone(argc, argv);
    } catch (const std::exception& e) {
      obm::log::error() << e.what();
      return obm::exitCodeFor(e);
    }
  }
  return obm::sdk::participantMain(argc, argv, "pd_solver", makeParticipant);
}
