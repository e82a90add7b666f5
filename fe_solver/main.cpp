// fe_solver: the local (FE) participant of the optimization-based PD–FEM
// coupling. Solves the Navier–Cauchy equation (paper eq. 7) on the gmsh mesh
// of Ω_l with P1 tetrahedra or Q1 hexahedra: Dirichlet data on Γ_D, tractions
// on Neumann faces, body force, and the coupling controls ν_l (displacements
// of the nodes of Γ_c). K_FF is factorized once (CHOLMOD) and reused.
//
//   fe_solver standalone SCENE [--run-dir DIR]   FE problem alone (Γ_c given by
//                                                the scene, or absent); writes
//                                                fe_solution.h5/.xdmf in DIR
//   fe_solver check SCENE [--overlap-cloud FILE] validate the scene: mesh, regions,
//                                                and (FILE, from pd_solver check)
//                                                the overlap points located
//   fe_solver --help                             every command and its options
//   fe_solver serve SCENE [--run-dir DIR] ...    take part in a coupled run
//
// --role local|nonlocal (required for serve; default local for check and
// standalone). With --role nonlocal, fe_solver reads [participant] instead of
// [fe] and plays the nonlocal side (it announces the overlap cloud: the nodes
// selected by [participant.overlap] where): an FE model swapped in for
// pd_solver. The launcher passes --role to each participant.
//
// Scene keys: [material], [exact] (u, body_force) and [fe] (see configs/fe_*.toml).
//
// Under mpirun (scripts/mpirun-private -n N fe_solver standalone SCENE ...)
// every rank reads the scene and meshes; K_FF is distributed over the ranks
// and solved by PETSc ([fe] solver = "cg_amg" or "mumps"); rank 0 writes the
// outputs (docs/parallel.md). Started without mpirun, fe_solver initializes
// MPI only when the scene chooses a PETSc solver. serve under mpirun
// (the launcher's --np-local N / --np-nonlocal N) is one participant spread
// over the ranks: rank 0 is on the bus, every rank takes part in each solve
// (obm/ranks.hpp).
#include <iostream>
#include <string>
#include <vector>

#include "obm/cli.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/support/blas_threads.hpp"
#include "obm/fe/parallel.hpp"
#include "obm/fe/participant.hpp"
#include "obm/participant.hpp"
#ifdef OBM_HAVE_PETSC
#include "obm/mpi_ranks.hpp"
#endif

namespace {

obm::cli::Parser standaloneCommandLine() {
  obm::cli::Parser parser("fe_solver", "fe_solver standalone SCENE [--run-dir DIR] [--role local|nonlocal]\n"
                                       "  standalone  the FE problem alone (a scene of mode \"local\", no bus): Γ_c "
                                       "given by the scene, or absent; outputs in DIR");
  parser.command("standalone", {"SCENE"});
  parser.text("--run-dir", "DIR", "fe_run", "where the outputs go");
  parser.choice("--role", {"local", "nonlocal"}, "local", "which section of the scene to solve: [fe] or [participant]");
  obm::cli::addLogLevelOption(parser);
  return parser;
}

int standalone(int argc, char** argv) {
  try {
    const obm::cli::Parser parser = standaloneCommandLine();
    const obm::cli::Parsed options = parser.parse(argc, argv);
    if (obm::cli::printedUsage(parser, options)) return 0;
    obm::cli::applyLogLevel(options);
    // Several ranks need MPI from the start; one rank only for a PETSc solver
    // (ElasticProblem initializes it then).
    if (obm::fe::parallel::launchedRanks() > 1) obm::fe::parallel::initialize();
    // One rank speaks for the job; the others report warnings and errors only.
    if (obm::fe::parallel::rank() > 0 && obm::log::enabled(obm::log::Level::kInfo))
      obm::log::setLevel(obm::log::Level::kWarning);
    const auto role = options.text("--role") == "nonlocal" ? obm::fe::FeRole::kNonlocal : obm::fe::FeRole::kLocal;
    obm::fe::runStandalone(options.positional(0), options.text("--run-dir"), role);
    return 0;
  } catch (const std::exception& e) {
    obm::log::error() << e.what();
    return obm::exitCodeFor(e);
  }
}

// Every command: standalone (here) and participantMain's check and serve.
std::string programUsage() {
  return standaloneCommandLine().usage() + "\n" + obm::sdk::participantUsage("fe_solver");
}

}  // namespace

int main(int argc, char** argv) {
  obm::log::setProgram("fe_solver");
  const std::string command = argc >= 2 ? argv[1] : "";
  if (command == "--help" || command == "-h") {
    std::cout << programUsage() << std::endl;
    return 0;
  }
  if (command != "standalone" && command != "check" && command != "serve") {
    obm::log::error() << (command.empty() ? "missing command" : "unknown command '" + command + "'")
                      << " (commands: standalone, check, serve)\n" << programUsage();
    return obm::exitCodeFor(obm::ConfigError(command));
  }
  if (command == "standalone") {
    const int status = standalone(argc, argv);
    obm::fe::parallel::finalize();
    return status;
  }
  if (command == "serve") obm::log::info() << obm::support::useOneBlasThreadWhenServing();
  const obm::sdk::ParticipantFactory factory =
      [](obm::scene::Scene& scene, const obm::sdk::RunContext& context) -> std::unique_ptr<obm::sdk::Participant> {
    // check without --role validates the local side.
    const bool nonlocal = context.role && *context.role == obm::sdk::Role::kNonlocal;
    const auto role = nonlocal ? obm::fe::FeRole::kNonlocal : obm::fe::FeRole::kLocal;
    // check: built short of assembly and factorization (mesh, regions, the
    // point locator), so that the SDK can hand it the PD side's overlap cloud.
    return std::make_unique<obm::fe::FeParticipant>(scene, context, role);
  };
  int status = 0;
#ifdef OBM_HAVE_PETSC
  if (obm::fe::parallel::launchedRanks() > 1) {
    obm::fe::parallel::initialize();
    obm::sdk::MpiRanks ranks(MPI_COMM_WORLD);
    status = obm::sdk::participantMain(argc, argv, "fe_solver", factory, ranks);
  } else
#endif
    status = obm::sdk::participantMain(argc, argv, "fe_solver", factory);
  obm::fe::parallel::finalize();
  return status;
}
