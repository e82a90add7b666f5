#pragma once
// What the coordinator and the launcher read from a scene: [scene],
// [coordinator], [bus] and [launcher]. The solvers read their own sections.
#include <string>
#include <vector>

#include "obm/scene.hpp"
#include "obm/transport.hpp"

namespace obm::coordinator {

enum class Mode { kCoupled, kNonlocalOnly, kLocalOnly };

// How the gradient of J is obtained.
enum class GradientSource { kAdjoint, kFiniteDifference, kNone /* derivative-free */ };

struct Settings {
  std::string scene_name;
  Mode mode = Mode::kCoupled;
  // [coordinator]
  std::string method = "lbfgs";  // lbfgs | least_squares
  double least_squares_memory_gib = 8;  // refuse a dense ∂d/∂ν larger than this
  double least_squares_rcond = 1e-13;   // directions of the column-scaled A weaker than this · σ_max are dropped
  std::string gradient = "auto";  // auto | adjoint | finite_difference | none
  std::string without_adjoint = "finite_difference";  // what "auto" falls back to
  double gradient_tolerance = 1e-10;  // |g| / |g0|
  double objective_tolerance = 1e-18;  // J / J0
  double step_tolerance = 1e-15;       // relative change of the scaled controls (NLopt xtol_rel)
  long max_evaluations = 2000;
  long lbfgs_memory = 20;
  bool check_gradient = false;
  bool write_checkpoint = true;
  // [bus]
  protocol::TransportOptions transport;
  // [launcher]
  std::string nonlocal_program = "pd_solver";
  std::string local_program = "fe_solver";
  std::vector<std::string> nonlocal_args, local_args;  // extra command-line arguments

  // Reads and validates the sections; unknown keys are errors. `check_solvers`
  // also requires the solver sections that the mode needs to be present.
  static Settings read(scene::Scene& scene);
};

const char* modeName(Mode mode);

}  // namespace obm::coordinator
