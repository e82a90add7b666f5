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
// Scene keys: [material], [exact] (u, body_force) and [fe] (see configs/fe_*.toml).
#include <cstring>
#include <iostream>
#include <string>

#include "obm/errors.hpp"
#include "obm/fe/participant.hpp"
#include "obm/participant.hpp"

namespace {

int standalone(int argc, char** argv) {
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
    obm::fe::runStandalone(scene_file, run_dir);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "fe_solver: error: " << e.what() << "\n";
    return obm::exitCodeFor(e);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "standalone") return standalone(argc, argv);
  return obm::sdk::participantMain(
      argc, argv, "fe_solver",
      [](obm::scene::Scene& scene, const obm::sdk::RunContext& context)
          -> std::unique_ptr<obm::sdk::Participant> {
        auto participant = std::make_unique<obm::fe::FeParticipant>(scene, context);
        if (context.check_only) return nullptr;
        return participant;
      });
}
