// fe_solver: the local (FE) participant of the optimization-based PD–FEM
// coupling. Solves the Navier–Cauchy equation (paper eq. 7) on the gmsh mesh
// of Ω_l with P1 tetrahedra or Q1 hexahedra: Dirichlet data on Γ_D, tractions
// on Neumann faces, body force, and the coupling controls ν_l (displacements
// of the nodes of Γ_c). K_FF is factorized once (CHOLMOD) and reused.
//
//   fe_solver standalone SCENE [--run-dir DIR]   FE problem alone (Γ_c given by
//                                                the scene, or absent); writes
//                                                fe_solution.h5/.xdmf in DIR
//   fe_solver check SCENE                        validate the scene only
//   fe_solver serve SCENE [--run-dir DIR] ...    take part in a coupled run
//
// Any command takes --role local|nonlocal (default local). With --role
// nonlocal, fe_solver reads [participant] instead of [fe] and plays the
// nonlocal side (it announces the overlap cloud: the nodes selected by
// [participant.overlap] where): an FE model swapped in for pd_solver. A swap
// scene sets [launcher] nonlocal = "fe_solver", nonlocal_args = ["--role", "nonlocal"].
//
// Scene keys: [material], [exact] (u, body_force) and [fe] (see configs/fe_*.toml).
#include <cstring>
#include <iostream>
#include <string>

#include "obm/errors.hpp"
#include "obm/fe/participant.hpp"
#include "obm/participant.hpp"

namespace {

// Removes "--role R" from argv (participantMain refuses options it does not know).
obm::fe::FeRole takeRole(int& argc, char** argv) {
  obm::fe::FeRole role = obm::fe::FeRole::kLocal;
  int out = 0;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--role") == 0 && i + 1 < argc) {
      std::string value = argv[++i];
      if (value == "nonlocal") role = obm::fe::FeRole::kNonlocal;
      else if (value == "local") role = obm::fe::FeRole::kLocal;
      else throw obm::ConfigError("--role expects local or nonlocal, got '" + value + "'");
      continue;
    }
    argv[out++] = argv[i];
  }
  argc = out;
  return role;
}

int standalone(int argc, char** argv, obm::fe::FeRole role) {
  if (argc < 3) {
    std::cerr << "usage: fe_solver standalone SCENE [--run-dir DIR]\n";
    return static_cast<int>(obm::ExitCode::kConfig);
  }
  std::filesystem::path scene_file = argv[2];
  std::filesystem::path run_dir = "fe_run";
  for (int i = 3; i < argc; ++i) {
    if (std::strcmp(argv[i], "--run-dir") == 0 && i + 1 < argc) {
      run_dir = argv[++i];
    } else {
      std::cerr << "fe_solver: unknown argument '" << argv[i] << "'\n";
      return static_cast<int>(obm::ExitCode::kConfig);
    }
  }
  try {
    obm::fe::runStandalone(scene_file, run_dir, role);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "fe_solver: error: " << e.what() << "\n";
    return obm::exitCodeFor(e);
  }
}

}  // namespace

int main(int argc, char** argv) {
  obm::fe::FeRole role = obm::fe::FeRole::kLocal;
  try {
    role = takeRole(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "fe_solver: " << e.what() << "\n";
    return static_cast<int>(obm::ExitCode::kConfig);
  }
  if (argc >= 2 && std::string(argv[1]) == "standalone") return standalone(argc, argv, role);
  // The SDK writes the resolved scene as resolved_<program>.toml.
  return obm::sdk::participantMain(
      argc, argv, obm::fe::programName(role),
      [role](obm::scene::Scene& scene, const obm::sdk::RunContext& context)
          -> std::unique_ptr<obm::sdk::Participant> {
        auto participant = std::make_unique<obm::fe::FeParticipant>(scene, context, role);
        if (context.check_only) return nullptr;
        return participant;
      });
}
