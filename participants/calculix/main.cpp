// ccx_participant: the local (FE) role of the coupling played by CalculiX's
// unmodified ccx (Debian's calculix-ccx). It reads the scene's [fe] problem
// as fe_solver does (fe_core), writes one CalculiX input deck per forward
// batch and per adjoint batch, runs ccx on it in RUN_DIR/calculix and reads
// the displacements and forces back from ccx's .dat file.
//
//   ccx_participant check SCENE [--overlap-cloud FILE]   validate the scene
//   ccx_participant serve SCENE --role local ...         take part in a coupled run
//   ccx_participant --help                               every option
//
// Scene keys of its own, [calculix]: executable (default "ccx": a program on
// PATH, or a path relative to the scene) and timeout (seconds per ccx run,
// default 600). Run it with scripts/obm run SCENE --local-bin ccx_participant,
// or name it in the scene's [launcher] local.
#include <iostream>
#include <memory>
#include <string>

#include "obm/log.hpp"
#include "obm/participant.hpp"
#include "src/participant.hpp"

int main(int argc, char** argv) {
  obm::log::setProgram("ccx_participant");
  const obm::sdk::ParticipantFactory factory =
      [](obm::scene::Scene& scene, const obm::sdk::RunContext& context) -> std::unique_ptr<obm::sdk::Participant> {
    return std::make_unique<obm::calculix::CalculixParticipant>(scene, context);
  };
  return obm::sdk::participantMain(argc, argv, "ccx_participant", factory);
}
