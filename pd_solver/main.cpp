// pd_solver: the peridynamic (linearized LPS, paper eq. 2–5, docs/design.md §2) side of
// the optimization-based PD–FEM coupling. It solves
//   −L_LPS[u](x) = b(x) in ω,   u = g in η_D,   u = ν_n in η_c      (paper eq. 8)
// on material points of a regular lattice (or a mesh's centroids), with
// families within the horizon δ, bonds crossing prenotch rectangles omitted,
// and K_FF solved by the path of [pd] solver ("auto" by default: solver_path.hpp).
//
// Usage:
//   pd_solver standalone SCENE [--run-dir D] [--constraints FILE]
//                              [--constraint-mode displacement|force] [--resume D]
//       Pure PD run: η_D from the scene's dirichlet regions; η_c from FILE (a
//       pd_constraints.csv of a coupled run: displacements as Dirichlet data,
//       or force densities applied as body force there) or from [exact] u.
//       With [pd.failure], quasi-static crack growth along [pd.load_path]
//       (obm/pd/crack_growth.hpp); --resume D continues such a run in D from
//       its last completed step.
//   pd_solver check SCENE [--role R] [--write-overlap-cloud FILE]
//       validate the scene and set up what a run sets up short of the matrix:
//       points, η_c's width, families, bond filters (no factorization, no bus)
//   pd_solver --help                 every command and its options
//   pd_solver serve SCENE [...]      take part in a coupled run (participant SDK)
// With pd.solver = "petsc_matrix_free" or "mumps" (a PETSc build) standalone
// is an MPI program: scripts/mpirun-private -n N pd_solver standalone SCENE;
// every rank reads the scene, rank 0 logs and writes (docs/parallel.md).
// Outputs (run dir): pd_solution.h5 + pd_solution.xdmf (ParaView), pd_constraints.csv.
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#ifdef OBM_HAVE_PETSC
#include "obm/numbers.hpp"
#include "obm/pd/distributed_operator.hpp"
#endif

#include "obm/cli.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"
#include "obm/participant.hpp"
#ifdef OBM_HAVE_PETSC
#include "obm/mpi_ranks.hpp"
#endif
#include "obm/pd/crack_growth.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/output.hpp"
#include "obm/pd/solver_path.hpp"
#include "obm/support/blas_threads.hpp"
#include "pd_participant.hpp"

namespace {

obm::cli::Parser standaloneCommandLine() {
  obm::cli::Parser parser("pd_solver",
                          "pd_solver standalone SCENE [--run-dir DIR] [--constraints FILE] "
                          "[--constraint-mode displacement|force] [--resume DIR]\n"
                          "  standalone  the PD problem alone (a scene of mode \"nonlocal\", no bus): η_D from the "
                          "scene, η_c from FILE or [exact] u; outputs in DIR");
  parser.command("standalone", {"SCENE"});
  parser.text("--run-dir", "DIR", ".", "where the outputs go");
  parser.text("--constraints", "FILE", "", "volume constraints of η_c (a pd_constraints.csv); default pd.constraints_file");
  obm::cli::Option mode;  // optional, without a default: the scene's pd.constraint_mode then
  mode.name = "--constraint-mode";
  mode.placeholder = "displacement|force";
  mode.choices = {"displacement", "force"};
  mode.help = "how FILE is applied; default pd.constraint_mode";
  parser.option(mode);
  parser.text("--resume", "DIR", "",
              "continue the crack growth run in DIR ([pd.failure]) from its last completed step; DIR is the run dir");
  obm::cli::addLogLevelOption(parser);
  return parser;
}

void standaloneRun(obm::scene::Scene& scene, const std::filesystem::path& scene_file,
                   obm::pd::Discretization discretization, const std::filesystem::path& run_dir,
                   std::string constraints_file, const std::string& constraint_mode, bool resume, bool root);
void growthRun(obm::scene::Scene& scene, obm::pd::NonlocalProblem& problem, const std::vector<double>& nu,
               const std::filesystem::path& run_dir, bool resume);

// Ranks started by mpirun (Open MPI sets OMPI_COMM_WORLD_SIZE in each).
int launchedRanks() {
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  return size ? std::atoi(size) : 0;
}

// PETSc (and MPI) for the distributed solvers only; a serial scene never
// initializes MPI. Without mpirun (a singleton), MPI is kept off the host's
// interfaces first. Finalizes on destruction.
class DistributedSession {
 public:
  DistributedSession(const obm::pd::SolverOptions& solver, const std::filesystem::path& scene_file) {
    if (!solver.distributed()) {
      if (launchedRanks() > 1)
        throw obm::ConfigError(scene_file.string() +
                               ": pd.solver: the serial solvers (direct, matrix_free, lattice_fft) run on one "
                               "process; under mpirun use \"petsc_matrix_free\" or \"mumps\"");
      return;
    }
#ifdef OBM_HAVE_PETSC
    if (launchedRanks() == 0) {
      setenv("OMPI_MCA_btl", "self,vader", 1);
      setenv("OMPI_MCA_oob_tcp_if_include", "lo", 1);
    }
    if (PetscInitializeNoArguments() != 0) throw obm::NumericalError("PetscInitialize failed");
    active_ = true;
    obm::pd::shareCoresAmongRanks(PETSC_COMM_WORLD);
    int rank = 0;
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    MPI_Comm_size(PETSC_COMM_WORLD, &size_);
    // Rank 0 reports for all; the others only warn and fail.
    if (rank != 0 && obm::log::enabled(obm::log::Level::kInfo)) obm::log::setLevel(obm::log::Level::kWarning);
    root_ = rank == 0;
#endif
  }
  ~DistributedSession() {
#ifdef OBM_HAVE_PETSC
    if (active_) PetscFinalize();
#endif
  }
  bool root() const { return root_; }
  // An error on some ranks only would leave the others waiting in a
  // collective: with several ranks an error ends them all.
  [[noreturn]] void abortAll(int status) const {
#ifdef OBM_HAVE_PETSC
    MPI_Abort(PETSC_COMM_WORLD, status);
#endif
    std::_Exit(status);
  }
  bool several() const { return size_ > 1; }
  // After a distributed run: the peak memory of every rank (collective).
  void logPeakMemory() const {
#ifdef OBM_HAVE_PETSC
    if (!active_) return;
    const std::vector<double> peaks = obm::pd::peakMemoryPerRank(PETSC_COMM_WORLD);
    std::ostringstream line;
    line << "peak memory per rank (MiB):";
    for (double bytes : peaks) line << " " << bytes / obm::kBytesPerMiB;
    obm::log::info() << line.str();
#endif
  }

 private:
  bool active_ = false, root_ = true;
  int size_ = 1;
};

int standalone(int argc, char** argv) {
  // 1. Options.
  const obm::cli::Parser parser = standaloneCommandLine();
  const obm::cli::Parsed options = parser.parse(argc, argv);
  if (obm::cli::printedUsage(parser, options)) return 0;
  obm::cli::applyLogLevel(options);
  const std::filesystem::path scene_file = options.positional(0);
  const std::filesystem::path resume_dir = options.text("--resume");
  if (!resume_dir.empty() && options.given("--run-dir") &&
      std::filesystem::weakly_canonical(options.text("--run-dir")) != std::filesystem::weakly_canonical(resume_dir))
    throw obm::ConfigError("--resume " + resume_dir.string() + " continues the run in that folder: --run-dir " +
                           options.text("--run-dir") + " names another");
  const std::filesystem::path run_dir = resume_dir.empty() ? std::filesystem::path(options.text("--run-dir")) : resume_dir;
  std::string constraints_file = options.text("--constraints");
  const std::string constraint_mode = options.given("--constraint-mode") ? options.text("--constraint-mode") : "";
  const obm::Stopwatch wall;
  // 2. Scene and discretization.
  auto scene = obm::scene::Scene::load(scene_file);
  scene.checkTopLevel();
  auto discretization = obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone);
  const DistributedSession session(*discretization.settings.solver, scene_file);
  try {
    standaloneRun(scene, scene_file, std::move(discretization), run_dir, constraints_file, constraint_mode,
                  !resume_dir.empty(), session.root());
    session.logPeakMemory();
    obm::log::info() << "standalone run done in " << wall.seconds() << " s";
    return 0;
  } catch (const std::exception& e) {
    if (!session.several()) throw;
    obm::log::error() << e.what();
    session.abortAll(obm::exitCodeFor(e));
  }
}

void standaloneRun(obm::scene::Scene& scene, const std::filesystem::path& scene_file,
                   obm::pd::Discretization discretization, const std::filesystem::path& run_dir,
                   std::string constraints_file, const std::string& constraint_mode, bool resume, bool root) {
  if (resume && !discretization.settings.growth)
    throw obm::ConfigError(scene_file.string() + ": --resume continues a crack growth run, and the scene has no "
                           "[pd.failure]");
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
  const bool growth_scene = discretization.settings.growth != nullptr;
  // 4. Families, assembly, factorization.
  obm::pd::NonlocalProblem problem(std::move(discretization), &obm::log::stream(obm::log::Level::kInfo));
  problem.run();
  if (!nu_from_file && problem.controlCount() > 0) nu = problem.exactControls();
  if (growth_scene) {
    growthRun(scene, problem, nu, run_dir, resume);
    return;
  }
  // 5. Solve and write.
  const obm::Stopwatch solve_time;
  const Eigen::VectorXd u = problem.solve(nu);
  obm::log::info() << "solved in " << solve_time.seconds() << " s";
  if (root) {
    std::filesystem::create_directories(run_dir);
    scene.writeResolved(run_dir / "resolved_pd_solver_nonlocal.toml");  // the SDK's name in a coupled run
  }
  obm::pd::writeOutputs(run_dir, problem, u);
}

// 5'. Crack growth: the load path's steps, each written as it completes
// (a body that comes apart stops the run, its completed steps kept), then
// the last step's solution as a plain run writes it.
void growthRun(obm::scene::Scene& scene, obm::pd::NonlocalProblem& problem, const std::vector<double>& nu,
               const std::filesystem::path& run_dir, bool resume) {
  std::filesystem::create_directories(run_dir);
  scene.writeResolved(run_dir / "resolved_pd_solver_nonlocal.toml");
  obm::pd::GrowthRun growth(problem, nu, run_dir);
  if (resume) growth.resume();
  const obm::Stopwatch growth_time;
  growth.run();
  obm::log::info() << "crack growth: " << growth.steps().size() << " steps in " << run_dir.string()
                   << " (growth.csv, growth_fields.xdmf), " << growth_time.seconds() << " s";
  if (growth.displacement().size() > 0) obm::pd::writeOutputs(run_dir, problem, growth.displacement());
}

// check: what a run sets up before it assembles (points, regions, η_c's
// width, families and bond filters), by the same code. A distributed path is
// checked with the serial bond loop (matrix_free): it builds the same
// families, and check runs on one process without PETSc.
std::unique_ptr<obm::pd::NonlocalProblem> checkedProblem(obm::pd::Discretization discretization) {
  if (discretization.settings.solver->distributed()) {
    obm::log::info() << "check: families on one process (pd.solver's ranks build the same, at run time)";
    for (const obm::pd::SolverPathEntry& entry : obm::pd::solverPaths())
      if (entry.name == "matrix_free") {
        obm::scene::Table defaults("check", "pd", nullptr, nullptr);
        discretization.settings.solver = entry.read(defaults);
      }
  }
  auto problem = std::make_unique<obm::pd::NonlocalProblem>(std::move(discretization),
                                                            &obm::log::stream(obm::log::Level::kInfo));
  problem->setup();
  return problem;
}

std::unique_ptr<obm::sdk::Participant> makeParticipant(obm::scene::Scene& scene,
                                                       const obm::sdk::RunContext& context) {
  // A scene of mode "nonlocal" is a standalone run: checked as one, since it
  // has no overlap to couple (scripts/obm check of configs/pd_whole_bar.toml).
  if (context.check_only && scene.hasSection("scene")) {
    auto head = scene.requireSection("scene");
    if (head.has("mode") && head.text("mode") == "nonlocal") {
      checkedProblem(obm::pd::readDiscretization(scene, obm::pd::RunMode::kStandalone));
      return nullptr;
    }
  }
  auto discretization = obm::pd::readDiscretization(scene, obm::pd::RunMode::kCoupled);
  // A serial solver on several ranks (serve under mpirun) would solve the
  // whole problem on every rank and write the same files from each.
  if (launchedRanks() > 1 && !discretization.settings.solver->distributed())
    throw obm::ConfigError(context.scene_file.string() + ": pd.solver: the serial solvers (direct, matrix_free, "
                           "lattice_fft) run on one process, not on " + std::to_string(launchedRanks()) +
                           " MPI ranks; use \"petsc_matrix_free\" or \"mumps\", or start pd_solver without "
                           "--np-nonlocal");
  // check: the participant set up short of its matrix, for the SDK to check
  // its description (role, overlap cloud) as serve would.
  if (context.check_only)
    return std::make_unique<obm::pd::PdParticipant>(checkedProblem(std::move(discretization)), context.run_dir);
  auto problem = std::make_unique<obm::pd::NonlocalProblem>(std::move(discretization),
                                                            &obm::log::stream(obm::log::Level::kInfo));
  problem->run();
  return std::make_unique<obm::pd::PdParticipant>(std::move(problem), context.run_dir);
}

// Every command: standalone (here) and participantMain's check and serve.
std::string programUsage() {
  return standaloneCommandLine().usage() + "\n" + obm::sdk::participantUsage("pd_solver");
}

}  // namespace

int main(int argc, char** argv) {
  const std::string command = argc >= 2 ? argv[1] : "";
  if (command == "--help" || command == "-h") {
    std::cout << programUsage() << std::endl;
    return 0;
  }
  if (command != "standalone" && command != "check" && command != "serve") {
    obm::log::setProgram("pd_solver");
    obm::log::error() << (command.empty() ? "missing command" : "unknown command '" + command + "'")
                      << " (commands: standalone, check, serve)\n" << programUsage();
    return obm::exitCodeFor(obm::ConfigError(command));
  }
  if (command == "standalone") {
    obm::log::setProgram("pd_solver");
    try {
      return standalone(argc, argv);
    } catch (const std::exception& e) {
      obm::log::error() << e.what();
      return obm::exitCodeFor(e);
    }
  }
  if (command == "serve") {
    obm::log::setProgram("pd_solver");
    obm::log::info() << obm::support::useOneBlasThreadWhenServing();
  }
#ifdef OBM_HAVE_PETSC
  if (launchedRanks() >= 1) {
    // serve under mpirun (the launcher's --np-nonlocal N): one participant
    // over the ranks, rank 0 on the bus, every rank in each solve (obm/ranks.hpp).
    obm::log::setProgram("pd_solver");
    if (PetscInitializeNoArguments() != 0) {
      obm::log::error() << "PetscInitialize failed";
      return obm::exitCodeFor(obm::NumericalError("PetscInitialize failed"));
    }
    obm::pd::shareCoresAmongRanks(PETSC_COMM_WORLD);
    int status = 0;
    {
      obm::sdk::MpiRanks ranks(PETSC_COMM_WORLD);
      status = obm::sdk::participantMain(argc, argv, "pd_solver", makeParticipant, ranks);
    }
    PetscFinalize();
    return status;
  }
#endif
  return obm::sdk::participantMain(argc, argv, "pd_solver", makeParticipant);
}
